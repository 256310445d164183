"""The reasoner's options, shared by ``run``, ``demo`` and ``eval``."""

from __future__ import annotations

import argparse
from typing import Any


def _reasoner(text: str) -> str:
    from sysnav.errors import SysNavInputError
    from sysnav.eval.assemble import check_reasoner

    try:
        return check_reasoner(text)
    except SysNavInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"expected a number of at least 0, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return value


def add_reasoner_options(p: argparse.ArgumentParser, default: str | None,
                         evaluation: bool = False) -> None:
    p.add_argument("--reasoner", default=default, type=_reasoner,
                   help="prior, vlm, oracle, or replay:PATH (answers from a transcript, or a "
                        "folder of them; default: prior)")
    p.add_argument("--replay-missing", choices=["error", "prior"], default=None,
                   help="a question the replayed transcript lacks: the episode fails naming "
                        "it (error, the default), or the prior answers it")
    p.add_argument("--vlm-base-url", default=None)
    p.add_argument("--vlm-model", default=None)
    p.add_argument("--vlm-max-tokens", type=_positive_int, default=None,
                   help="tokens per episode, after which the prior decides")
    p.add_argument("--vlm-max-cost", type=_non_negative, default=None,
                   help="money per episode (at the prices below), after which the prior decides")
    if evaluation:
        p.add_argument("--vlm-eval-max-cost", type=_non_negative, default=None,
                       help="money for the whole evaluation: once the finished episodes have "
                            "spent it, the episodes not yet started run on the prior (those "
                            "under way finish on the VLM)")
    p.add_argument("--vlm-price-in", type=_non_negative, default=None,
                   help="price per million prompt tokens")
    p.add_argument("--vlm-price-out", type=_non_negative, default=None,
                   help="price per million completion tokens")


def reasoner_settings(args: argparse.Namespace, base: Any) -> dict[str, Any]:
    """The settings' reasoner fields: what the options give, else ``base``'s."""
    def pick(given, default):
        return default if given is None else given

    return {"reasoner": pick(args.reasoner, base.reasoner),
            "replay_missing": pick(args.replay_missing, base.replay_missing),
            "vlm_base_url": pick(args.vlm_base_url, base.vlm_base_url),
            "vlm_model": pick(args.vlm_model, base.vlm_model),
            "vlm_max_tokens": pick(args.vlm_max_tokens, base.vlm_max_tokens),
            "vlm_max_cost": pick(args.vlm_max_cost, base.vlm_max_cost),
            "vlm_eval_max_cost": pick(getattr(args, "vlm_eval_max_cost", None),
                                      base.vlm_eval_max_cost),
            "vlm_price_in": pick(args.vlm_price_in, base.vlm_price_in),
            "vlm_price_out": pick(args.vlm_price_out, base.vlm_price_out)}
