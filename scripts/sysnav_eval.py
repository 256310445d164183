"""SysNav on generated hard apartment episodes (realistic detector, PriorReasoner by default):
SR, SPL, SPT and AT, optionally beside the --no-early-stop and oracle-reasoner ablations.

Run: ``python scripts/sysnav_eval.py [--episodes 50] [--workers 2] [--ablations]
[--variants default,no-early-stop,oracle] [--out DIR]``. One hard episode per generated apartment (seeds from ``--seed``); each runs as
an ``EvalJob`` through the evaluation layer's local executor, the same path as
``sysnav eval``, so a worker that dies costs only its episode. With ``--out``, every result
line is appended to ``DIR/VARIANT.jsonl`` the moment it arrives.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from sysnav.agents.config import SysNavConfig
from sysnav.eval.assemble import EvalSettings
from sysnav.eval.episodes import EpisodeMaker
from sysnav.eval.executors import LocalExecutor
from sysnav.eval.job import EvalJob
from sysnav.sim.generator import generate_world
from sysnav.sim.world_io import world_to_dict

VARIANTS = {"default": {},
            "no-early-stop": {"config": SysNavConfig().with_overrides(
                ["room_policy.early_stop=false"])},
            "oracle": {"reasoner": "oracle"}}


def hard_jobs(n: int, seed: int, settings: EvalSettings) -> list[EvalJob]:
    """One hard episode in each of ``n`` apartments; job ``k`` runs with seed ``seed + k``."""
    jobs = []
    for k in range(n):
        world = generate_world("apartment", seed + k)
        ep = EpisodeMaker("wheeled").make([(f"apartment-{seed + k}", world)], 1, seed + k,
                                          difficulties=("hard",), kinds=("plain",))[0]
        jobs.append(EvalJob(k, ep, json.dumps(world_to_dict(world)), settings))
    return jobs


def report(variant: str, rs: list[dict]) -> str:
    ok = [r for r in rs if r["success"]]
    reasons: dict[str, int] = {}
    for r in rs:
        reasons[r["stop_reason"]] = reasons.get(r["stop_reason"], 0) + 1
    at = np.mean([r["time_s"] for r in ok]) if ok else float("nan")
    return (f"{variant:14s} SR {len(ok) / len(rs):.3f}  SPL {np.mean([r['spl'] for r in rs]):.3f}"
            f"  SPT {np.mean([r['spt'] for r in rs]):.3f}  AT {at:.1f} s  reasoner calls/ep "
            f"{np.mean([r['reasoner_calls'] for r in rs]):.1f}  collisions "
            f"{sum(r['collisions'] for r in rs)}  stops {reasons}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=2000)
    ap.add_argument("--ablations", action="store_true")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--variants", default=None,
                    help=f"comma-separated subset of {', '.join(VARIANTS)}")
    args = ap.parse_args()
    variants = ["default"] + (["no-early-stop", "oracle"] if args.ablations else [])
    if args.variants:
        variants = args.variants.split(",")
        unknown = [v for v in variants if v not in VARIANTS]
        if unknown:
            ap.error(f"unknown variant {unknown[0]!r}; choose from {', '.join(VARIANTS)}")
    t0 = time.perf_counter()
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
    lines = []
    for v in variants:
        settings = EvalSettings(room_vocabulary="home", seed=args.seed, pictures=False,
                                **VARIANTS[v])
        rs: list[dict] = []

        def keep(result: dict, v: str = v, rs: list[dict] = rs) -> None:
            rs.append(result)
            if args.out:
                with open(args.out / f"{v}.jsonl", "a") as f:
                    f.write(json.dumps(result) + "\n")

        LocalExecutor(args.workers).run(hard_jobs(args.episodes, args.seed, settings), keep)
        lines.append(report(v, rs))
        print(lines[-1], flush=True)
    print(f"{args.episodes} hard apartment episodes per variant, realistic detector "
          f"({time.perf_counter() - t0:.0f} s wall)")
    for line in lines:
        print(line)


if __name__ == "__main__":
    main()
