"""Room sizes, furniture floor coverage and doors per room of generated apartments, by room
type, for a generator style: what to hold against real homes' statistics.

Coverage is ``World.floor_coverage``: the share of a room's floor under furniture standing
on it (objects below 1 m from the floor, not on a support), as a robot's map sees it.

Run: ``python scripts/world_stats.py [--style realistic] [--worlds 50] [--seed 5000]``.
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from sysnav.sim.generator import generate_world


def _span(v: list[float], fmt: str) -> str:
    return (f"{np.median(v):{fmt}} ({np.percentile(v, 10):{fmt}}-"
            f"{np.percentile(v, 90):{fmt}})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--style", default="procedural", choices=["procedural", "realistic"])
    ap.add_argument("--worlds", type=int, default=50)
    ap.add_argument("--seed", type=int, default=5000)
    args = ap.parse_args()
    area: dict[str, list[float]] = defaultdict(list)
    cover: dict[str, list[float]] = defaultdict(list)
    doors: dict[str, list[int]] = defaultdict(list)
    homes = []
    for k in range(args.worlds):
        world = generate_world("apartment", args.seed + k, style=args.style)
        homes.append(world.floor_coverage())
        for r in world.rooms:
            area[r.type].append(r.shape.area)
            cover[r.type].append(world.floor_coverage(r))
            doors[r.type].append(sum(r.id in d.rooms for d in world.doors))
    print(f"{args.worlds} {args.style} apartments: floor under furniture {_span(homes, '.2f')} "
          f"(median, 10th-90th percentile)")
    print("| room | rooms | area m2 | floor under furniture | doors and openings |")
    print("| --- | --- | --- | --- | --- |")
    for t in sorted(area):
        print(f"| {t} | {len(area[t])} | {_span(area[t], '.1f')} | {_span(cover[t], '.2f')} | "
              f"{np.mean(doors[t]):.1f} (max {max(doors[t])}) |")


if __name__ == "__main__":
    main()
