"""``sysnav episodes make``: draw start poses and goals over world files."""

from __future__ import annotations

import argparse
from collections import Counter

from sysnav.errors import SysNavInputError


def _csv(allowed: tuple[str, ...], what: str):
    def parse(text: str) -> tuple[str, ...]:
        items = tuple(t.strip() for t in text.split(",") if t.strip())
        bad = [t for t in items if t not in allowed]
        if bad or not items:
            raise argparse.ArgumentTypeError(f"unknown {what} {', '.join(bad) or text!r}; "
                                             f"choose from {', '.join(allowed)}")
        return items
    return parse


def register(sub: argparse._SubParsersAction) -> None:
    from sysnav.embodiments import EMBODIMENTS
    from sysnav.eval.episodes import DIFFICULTIES, GOAL_KINDS

    eps = sub.add_parser("episodes", help="make episode files")
    esub = eps.add_subparsers(dest="episodes_command", required=True, parser_class=type(eps))
    make = esub.add_parser("make", help="draw episodes over worlds")
    make.add_argument("--world", nargs="+", required=True, metavar="FILE",
                      help="one or more sysnav-world/1 files")
    make.add_argument("--n", type=int, required=True, help="how many episodes")
    make.add_argument("--seed", type=int, default=0)
    make.add_argument("--embodiment", default="wheeled", choices=sorted(EMBODIMENTS))
    make.add_argument("--difficulty", type=_csv(DIFFICULTIES, "difficulty"),
                      default=DIFFICULTIES, help="comma-separated subset of easy,medium,hard")
    make.add_argument("--kinds", type=_csv(GOAL_KINDS, "goal kind"), default=GOAL_KINDS,
                      help="comma-separated subset of plain,attribute,relation,room")
    make.add_argument("--out", required=True)
    make.set_defaults(handler=_make)


def _make(args: argparse.Namespace) -> int:
    from sysnav.eval.episodes import make_episodes_file

    if args.n <= 0:
        raise SysNavInputError(f"--n must be positive, got {args.n}")
    try:
        eps = make_episodes_file(args.world, args.n, args.seed, args.out, args.embodiment,
                                 args.difficulty, args.kinds)
    except RuntimeError as exc:
        raise SysNavInputError(str(exc)) from None
    diff = Counter(e.difficulty for e in eps)
    kinds = Counter(e.extra.get("goal_kind") for e in eps)
    print(f"{args.out}: {len(eps)} episodes; " +
          ", ".join(f"{k} {v}" for k, v in sorted(diff.items())) + "; " +
          ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    return 0
