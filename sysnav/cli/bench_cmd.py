"""``sysnav bench [--json]``: per-module timings on a fixed scenario (DESIGN.md section 8)."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="per-module timings on a fixed scenario")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=_bench)


def _bench(args: argparse.Namespace) -> int:
    from sysnav.eval.bench import format_table, run_bench

    res = run_bench()
    print(json.dumps(res, indent=1) if args.json else format_table(res))
    return 0
