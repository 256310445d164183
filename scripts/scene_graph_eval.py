"""Scene-graph rooms on full-coverage tours: room precision and recall against the truth
(matched by IoU >= 0.5 of the room masks) and doorway recall (a truth door whose two rooms are
matched and joined by a room-room edge), apartments and buildings, with open-plan spaces
reported apart.

Run: ``python scripts/scene_graph_eval.py [--apartments 100] [--buildings 10]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sysnav.embodiments import get_embodiment
from sysnav.eval.tour import map_tour
from sysnav.scene.builder import SceneGraphBuilder
from sysnav.sim.generator import generate_world
from sysnav.sim.raster import draw


def evaluate(world, seed: int) -> dict:
    builder = SceneGraphBuilder()
    update_ms = []
    for k, occ, obs in map_tour(world, get_embodiment("wheeled"), seed):
        if k % 20 == 0:
            t = time.perf_counter()
            builder.update_rooms(occ, obs.t)
            update_ms.append((time.perf_counter() - t) * 1000)
    builder.update_rooms(occ, obs.t)
    g = occ.grid
    truth = {}
    for r in world.rooms:
        m = np.zeros(g.shape, dtype=bool)
        draw(m, g, r.shape)
        truth[r.id] = m & occ.free()
    open_plan = {rid for d in world.doors if d.extra.get("kind") == "opening" for rid in d.rooms}
    pred = {rid: builder.dense_mask(node.mask) for rid, node in builder.graph.rooms.items()}
    match = {}
    for tid, tm in truth.items():
        for pid, pm in pred.items():
            inter = (tm & pm).sum()
            union = (tm | pm).sum()
            if union and inter / union >= 0.5:
                match[tid] = pid
    doors = [d for d in world.doors if d.extra.get("kind") != "opening"]
    found = 0
    for d in doors:
        a, b = (match.get(r) for r in d.rooms)
        if a and b and (min(a, b), max(a, b)) in builder.graph.room_edges:
            found += 1
    return {"truth": len(truth), "pred": len(pred), "tp": len(match),
            "tp_closed": sum(1 for t in match if t not in open_plan),
            "truth_closed": sum(1 for t in truth if t not in open_plan),
            "open_truth": len(open_plan), "open_tp": sum(1 for t in match if t in open_plan),
            "doors": len(doors), "doors_found": found, "update_ms": update_ms}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--apartments", type=int, default=100)
    ap.add_argument("--buildings", type=int, default=10)
    ap.add_argument("--seed", type=int, default=900)
    args = ap.parse_args()
    for kind, n in (("apartment", args.apartments), ("building", args.buildings)):
        if n == 0:
            continue
        tot: dict[str, float] = {}
        ms: list[float] = []
        t0 = time.perf_counter()
        for k in range(n):
            world = generate_world(kind, args.seed + k, 40 if kind == "building" else None)
            r = evaluate(world, args.seed + k)
            ms += r.pop("update_ms")
            for key, v in r.items():
                tot[key] = tot.get(key, 0) + v
        print(f"{n} {kind}s ({time.perf_counter() - t0:.0f} s): room precision "
              f"{tot['tp'] / max(tot['pred'], 1):.3f}, recall {tot['tp'] / max(tot['truth'], 1):.3f}"
              f" ({tot['tp']:.0f} matched of {tot['truth']:.0f} truth, {tot['pred']:.0f} found); "
              f"rooms not in open plan: recall {tot['tp_closed'] / max(tot['truth_closed'], 1):.3f};"
              f" open-plan rooms: recall {tot['open_tp'] / max(tot['open_truth'], 1):.3f} of "
              f"{tot['open_truth']:.0f}; doorway recall {tot['doors_found'] / max(tot['doors'], 1):.3f}")
        print(f"  room segmentation update: mean {np.mean(ms):.0f} ms, p95 "
              f"{np.percentile(ms, 95):.0f} ms")


if __name__ == "__main__":
    main()
