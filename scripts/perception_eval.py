"""Perception on scripted tours through generated apartments (realistic detector by default):
instance precision and recall against truth for objects larger than 0.3 m (match: same
category and 3D IoU >= 0.25 or centres within 0.5 m), and occupancy agreement with the truth
grid over the observed cells.

Run: ``python scripts/perception_eval.py [--worlds 10] [--preset realistic]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import ndimage

from sysnav.embodiments import get_embodiment
from sysnav.eval.tour import room_tour
from sysnav.perception.pipeline import Perception
from sysnav.vocabulary import OBJECTS
from sysnav.sim.generator import generate_world
from sysnav.sim.sim_detector import SimDetector
from sysnav.sim.simulator import Simulator, WorldScene
from sysnav.sim.truth import obstacle_mask, visible_from
from sysnav.types import Pose


def iou3d(lo1, hi1, lo2, hi2) -> float:
    inter = np.prod(np.clip(np.minimum(hi1, hi2) - np.maximum(lo1, lo2), 0, None))
    union = np.prod(hi1 - lo1) + np.prod(hi2 - lo2) - inter
    return float(inter / union) if union > 0 else 0.0


def truth_box(o) -> tuple[np.ndarray, np.ndarray]:
    c = o.corners_xy()
    lo = np.array([c[:, 0].min(), c[:, 1].min(), o.bottom])
    hi = np.array([c[:, 0].max(), c[:, 1].max(), o.top])
    return lo, hi


def evaluate(world, preset: str, seed: int) -> dict:
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    sim = Simulator(scene, body, seed=seed)
    det = SimDetector(world, scene.mesh, preset, seed=seed)
    perc = Perception(body, det, [], seed=seed)
    tour = room_tour(world, body, np.random.default_rng(seed))
    obs = sim.reset(Pose(tour[0][0], tour[0][1], 0.0, tour[0][2]))
    eyes = []
    for x, y, yaw in tour[1:]:
        perc.update(obs)
        if obs.panorama is not None:
            eyes.append([obs.panorama.pose.x, obs.panorama.pose.y, obs.panorama.pose.z])
        if not sim.kin.collision.free(np.array([[x, y]]), body.radius)[0]:
            continue
        obs = sim.place(Pose(x, y, 0.0, yaw))
    eyes = np.asarray(eyes)
    big = [o for o in world.objects if max(o.size) > 0.3 and o.category in OBJECTS]
    seen = []
    for o in big:
        c = np.asarray(o.center)
        near = eyes[np.linalg.norm(eyes[:, :2] - c[:2], axis=1) <= 5.0]
        if len(near) and visible_from(scene.caster, o, near[:: max(1, len(near) // 20)]).any():
            seen.append(o)
    insts = [i for i in perc.fusion.confirmed() if max(i.size) > 0.3]
    used: set[str] = set()
    tp = 0
    for inst in sorted(insts, key=lambda i: -i.confidence):
        best = None
        for o in seen:
            if o.id in used or o.category != inst.category:
                continue
            lo, hi = truth_box(o)
            if iou3d(inst.lo, inst.hi, lo, hi) >= 0.25 or \
                    np.linalg.norm(inst.center - np.asarray(o.center)) <= 0.5:
                best = o
                break
        if best is not None:
            used.add(best.id)
            tp += 1
    known = perc.map.known()
    truth = obstacle_mask(world, perc.map.grid, obstacle_top=body.height, touching=True)
    strict = float((perc.map.occupied() == truth)[known].mean())
    near_truth = ndimage.binary_dilation(truth)
    occ = perc.map.occupied()
    agree = np.where(occ, near_truth, ~truth)
    return {"tp": tp, "instances": len(insts), "truth": len(seen),
            "occ_strict": strict, "occ_cell": float(agree[known].mean()),
            "map_ms": perc.timings.map_ms, "fusion_ms": perc.timings.fusion_ms}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", type=int, default=10)
    ap.add_argument("--preset", default="realistic")
    ap.add_argument("--seed", type=int, default=300)
    args = ap.parse_args()
    tp = n_inst = n_truth = 0
    strict, cell, map_ms, fus_ms = [], [], [], []
    t0 = time.perf_counter()
    for k in range(args.worlds):
        r = evaluate(generate_world("apartment", args.seed + k), args.preset, args.seed + k)
        tp += r["tp"]
        n_inst += r["instances"]
        n_truth += r["truth"]
        strict.append(r["occ_strict"])
        cell.append(r["occ_cell"])
        map_ms += r["map_ms"]
        fus_ms += r["fusion_ms"]
        print(f"world {k}: precision {r['tp'] / max(r['instances'], 1):.2f}, "
              f"recall {r['tp'] / max(r['truth'], 1):.2f}, occupancy {r['occ_cell']:.3f}")
    print(f"{args.worlds} apartments, {args.preset} detector ({time.perf_counter() - t0:.0f} s):")
    print(f"instances > 0.3 m: precision {tp / max(n_inst, 1):.3f} ({tp}/{n_inst}), "
          f"recall {tp / max(n_truth, 1):.3f} ({tp}/{n_truth})")
    print(f"occupancy agreement over observed cells: {np.mean(cell):.3f} counting an occupied "
          f"cell right when truth has an obstacle within one cell; {np.mean(strict):.3f} "
          f"cell for cell")
    print(f"map update per scan: mean {np.mean(map_ms):.1f} ms, p95 "
          f"{np.percentile(map_ms, 95):.1f} ms; fusion per panorama: mean {np.mean(fus_ms):.1f} "
          f"ms, p95 {np.percentile(fus_ms, 95):.1f} ms")


if __name__ == "__main__":
    main()
