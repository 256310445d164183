"""``sysnav compare RUN_DIR... [--agent A] [--out FILE]``: agents over the same episodes,
losses first (``sysnav.eval.compare``)."""

from __future__ import annotations

import argparse
from pathlib import Path

from sysnav.errors import SysNavInputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="agents' evaluations over the same episodes, side by side")
    p.add_argument("runs", nargs="+", type=Path, help="output folders of `sysnav eval`")
    p.add_argument("--agent", default="sysnav", help="the agent held against the best other "
                                                      "(default: %(default)s)")
    p.add_argument("--rows", type=int, default=20,
                   help="episodes in the per-episode table (default: %(default)s)")
    p.add_argument("--out", type=Path, default=None,
                   help="write the markdown here (default: print it)")
    p.set_defaults(handler=_compare)


def _compare(args: argparse.Namespace) -> int:
    from sysnav.eval.compare import compare, load_runs

    if args.rows < 1:
        raise SysNavInputError(f"--rows must be at least 1, got {args.rows}")
    text = compare(load_runs(args.runs), args.agent, args.rows)
    if args.out is None:
        print(text, end="")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    print(f"-> {args.out}")
    return 0
