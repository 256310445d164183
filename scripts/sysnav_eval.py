"""SysNav on generated hard apartment episodes (realistic detector, PriorReasoner by default):
SR, SPL, SPT and AT, optionally beside the --no-early-stop and oracle-reasoner ablations.

Run: ``python scripts/sysnav_eval.py [--episodes 50] [--workers 2] [--ablations]``.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from sysnav.eval.episodes import EpisodeMaker
from sysnav.sim.generator import generate_world


def _episode(job: tuple[int, str]) -> dict:
    seed, variant = job
    from sysnav.agents.sysnav_agent import AgentConfig, SysNavAgent
    from sysnav.embodiments import get_embodiment
    from sysnav.eval.oracle import OracleReasoner
    from sysnav.eval.runner import run_episode
    from sysnav.reasoning.goal import GoalParser
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.sim.sim_detector import SimDetector
    from sysnav.sim.simulator import WorldScene

    world = generate_world("apartment", seed)
    ep = EpisodeMaker("wheeled").make([("w", world)], 1, seed, difficulties=("hard",),
                                      kinds=("plain",))[0]
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    prior = PriorReasoner(rooms="home")
    reasoner = OracleReasoner(world, ep.target_ids) if variant == "oracle" else prior
    agent = SysNavAgent(body, SimDetector(world, scene.mesh, "realistic", seed=seed), reasoner,
                        AgentConfig(early_stop=variant != "no-early-stop", seed=seed))
    res = run_episode(scene, ep, GoalParser(prior.encoder).parse(ep.goal), agent, body,
                      seed=seed).result
    res["variant"] = variant
    return res


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=2000)
    ap.add_argument("--ablations", action="store_true")
    args = ap.parse_args()
    variants = ["default"] + (["no-early-stop", "oracle"] if args.ablations else [])
    jobs = [(args.seed + k, v) for v in variants for k in range(args.episodes)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_episode, jobs))
    print(f"{args.episodes} hard apartment episodes per variant, realistic detector "
          f"({time.perf_counter() - t0:.0f} s wall)")
    for v in variants:
        rs = [r for r in results if r["variant"] == v]
        ok = [r for r in rs if r["success"]]
        reasons: dict[str, int] = {}
        for r in rs:
            reasons[r["stop_reason"]] = reasons.get(r["stop_reason"], 0) + 1
        at = np.mean([r["time_s"] for r in ok]) if ok else float("nan")
        print(f"{v:14s} SR {len(ok) / len(rs):.3f}  SPL {np.mean([r['spl'] for r in rs]):.3f}  "
              f"SPT {np.mean([r['spt'] for r in rs]):.3f}  AT {at:.1f} s  "
              f"reasoner calls/ep {np.mean([r['reasoner_calls'] for r in rs]):.1f}  "
              f"collisions {sum(r['collisions'] for r in rs)}  stops {reasons}")


if __name__ == "__main__":
    main()
