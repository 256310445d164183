"""``sysnav bench [--json]``: per-module timings on a fixed scenario (DESIGN.md section 8)."""

from __future__ import annotations

import argparse
import json

from sysnav.errors import SysNavInputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="per-module timings on a fixed scenario")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--seconds", type=float, default=60.0,
                   help="simulated seconds per scenario (default: %(default)s)")
    p.set_defaults(handler=_bench)


def _bench(args: argparse.Namespace) -> int:
    from sysnav.eval.bench import format_table, run_bench

    if not args.seconds > 0:
        raise SysNavInputError(f"--seconds must be positive, got {args.seconds}")
    res = run_bench(args.seconds)
    print(json.dumps(res, indent=1) if args.json else format_table(res))
    return 0
