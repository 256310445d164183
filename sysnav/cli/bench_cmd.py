"""``sysnav bench [--json] [--against REV]``: per-module timings on a fixed scenario (DESIGN.md
section 8), alone or against another revision in one sitting."""

from __future__ import annotations

import argparse
import json

from sysnav.errors import SysNavInputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="per-module timings on a fixed scenario")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--seconds", type=float, default=60.0,
                   help="simulated seconds per scenario (default: %(default)s)")
    p.add_argument("--against", metavar="REV", default=None,
                   help="also bench git revision REV, in turn with this tree, and print ratios")
    p.add_argument("--rounds", type=int, default=2,
                   help="with --against: runs of each side, taken in turn (default: %(default)s)")
    p.set_defaults(handler=_bench)


def _bench(args: argparse.Namespace) -> int:
    from sysnav.eval.bench import compare_bench, format_comparison, format_table, run_bench

    if not args.seconds > 0:
        raise SysNavInputError(f"--seconds must be positive, got {args.seconds}")
    if args.rounds < 1:
        raise SysNavInputError(f"--rounds must be at least 1, got {args.rounds}")
    if args.against is not None:
        res = compare_bench(args.against, args.seconds, args.rounds)
        print(json.dumps(res, indent=1) if args.json else format_comparison(res))
        return 0
    res = run_bench(args.seconds)
    print(json.dumps(res, indent=1) if args.json else format_table(res))
    return 0
