"""PriorReasoner on generated worlds: room-type accuracy from objects (with the confusion
matrix) and how often room queries pick a room that holds the target, against random choice.

Run: ``python scripts/reasoner_eval.py [--kind apartment|building] [--worlds 100] [--rooms
home|building|any] [--queries 3]`` (buildings: 40 rooms each, the building vocabulary unless
``--rooms`` says otherwise). The script reads the world truth to build contexts and to score;
the reasoner itself sees only categories.
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

from sysnav.reasoning.prior import PriorReasoner
from sysnav.reasoning.protocol import ObjectInfo, RoomInfo
from sysnav.sim.generator import generate_world
from sysnav.types import Goal


def _info(room, objects, rng: np.random.Generator | None = None, share: float = 1.0,
          exclude: str | None = None) -> RoomInfo:
    objs = [o for o in objects if o.room == room.id and o.category != exclude]
    if rng is not None and share < 1.0:
        objs = [o for o in objs if rng.random() < share]
    infos = [ObjectInfo(o.id, o.category, 0.8, o.center, o.size) for o in objs]
    c = room.shape.centroid
    return RoomInfo(room.id, objects=infos, area=room.shape.area, centroid=(c.x, c.y))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", type=int, default=100)
    ap.add_argument("--kind", choices=("apartment", "building"), default="apartment")
    ap.add_argument("--rooms", default=None)
    ap.add_argument("--seed", type=int, default=500)
    ap.add_argument("--queries", type=int, default=3, help="room queries per world")
    args = ap.parse_args()
    rooms = args.rooms or ("home" if args.kind == "apartment" else "building")
    size = None if args.kind == "apartment" else 40
    t = time.perf_counter()
    reasoner = PriorReasoner(rooms=rooms)
    print(f"reasoner ready in {time.perf_counter() - t:.1f} s (vocabulary {rooms})")
    rng = np.random.default_rng(args.seed)
    confusion: dict[tuple[str, str], int] = collections.Counter()
    hits = random_hits = queries = 0
    latencies = []
    for k in range(args.worlds):
        world = generate_world(args.kind, args.seed + k, size)
        for room in world.rooms:
            info = _info(room, world.objects)
            if not info.objects:
                continue
            guess = reasoner.room_category(info)
            confusion[(room.type, guess.type)] += 1
        cats = sorted({o.category for o in world.objects})
        for _ in range(args.queries):
            target = str(rng.choice(cats))
            holders = {o.room for o in world.objects if o.category == target}
            start = world.rooms[int(rng.integers(len(world.rooms)))]
            if start.id in holders:
                continue
            cands = []
            for room in world.rooms:
                if room.id == start.id:
                    continue
                info = _info(room, world.objects, rng, share=0.3, exclude=target)
                if info.objects:
                    info.type = reasoner.room_category(info).type
                    info.type_confidence = 0.6
                c0, c1 = start.shape.centroid, room.shape.centroid
                info.distance = float(np.hypot(c0.x - c1.x, c0.y - c1.y))
                cands.append(info)
            t = time.perf_counter()
            choice = reasoner.room_query(cands, Goal(target, [], target))
            latencies.append((time.perf_counter() - t) * 1000)
            queries += 1
            hits += choice.room_id in holders
            random_hits += sum(c.id in holders for c in cands) / len(cands)
    types = sorted({a for a, _ in confusion} | {b for _, b in confusion})
    total = sum(confusion.values())
    correct = sum(v for (a, b), v in confusion.items() if a == b)
    print(f"room type from objects: accuracy {correct / total:.3f} over {total} rooms "
          f"({args.worlds} {args.kind}s)")
    width = max(len(t) for t in types)
    print("truth \\ guess".ljust(width + 2) + " ".join(t[:7].rjust(7) for t in types))
    for a in types:
        print(a.ljust(width + 2) + " ".join(str(confusion.get((a, b), 0)).rjust(7)
                                            for b in types))
    print(f"room query: picks a room holding the target in {hits / queries:.3f} of {queries} "
          f"queries; random choice {random_hits / queries:.3f} "
          f"(ratio {hits / max(random_hits, 1e-9):.2f}x)")
    print(f"room query latency (warm cache): mean {np.mean(latencies):.1f} ms, "
          f"p95 {np.percentile(latencies, 95):.1f} ms")


if __name__ == "__main__":
    main()
