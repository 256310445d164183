"""``sysnav``: one entry point, subcommands registered by the modules that own them.

Bad input ends with exit status 2 and one line naming the problem, never a traceback.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from sysnav.errors import SysNavInputError


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    from sysnav.cli import (bench_cmd, compare_cmd, episodes_cmd, eval_cmd, ros2_cmd,
                            run_cmd, world_cmd)

    parser = _Parser(prog="sysnav", description="SysNav object navigation: worlds, simulation, "
                                                "agents and evaluation.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    world_cmd.register(sub)
    episodes_cmd.register(sub)
    run_cmd.register(sub)
    eval_cmd.register(sub)
    bench_cmd.register(sub)
    compare_cmd.register(sub)
    ros2_cmd.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.handler(args) or 0)
    except SysNavInputError as exc:
        sys.stderr.write(f"sysnav: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("sysnav: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
