"""Base autonomy over generated apartments: drive to random reachable waypoints with each
embodiment, on the robot's own LiDAR map; print the share reached, collisions and mean speed.

Run: ``python scripts/autonomy_eval.py [--worlds 50] [--waypoints 10] [--workers 2]``.
The waypoints are drawn from the truth traversability grid (the script is the examiner); the
robot sees only its LiDAR. Each drive also records how much room its widest route leaves a
side (``spare``: on the simulator's 2.5 cm collision grid, beyond the clearance at which a
collision is counted), so a share reached can be read for routes a robot with a 2 cm-noise
LiDAR can be asked to thread.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from scipy import ndimage

from sysnav.control.base_autonomy import BaseAutonomy
from sysnav.embodiments import get_embodiment
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.sim.generator import generate_world
from sysnav.sim.kinematics import CollisionMap
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.truth import body_traversability
from sysnav.types import Pose

EMBODIMENTS = ("wheeled", "quadruped", "humanoid")
ROOMY_MARGIN = 0.05


def route_spare(cm: CollisionMap, a: np.ndarray, b: np.ndarray, radius: float) -> float:
    """Room a side left by the widest route from ``a`` to ``b``: the largest clearance
    level whose free region joins the two (bisection, 1 mm), less the collision clearance.

    Measured on the collision grid itself: the 10 cm truth grid the waypoints come from read
    a corridor 0.325 m from its walls as 0.40 (autonomy apartment 728)."""
    g = cm.grid
    ia, ib = g.to_index(np.asarray(a, dtype=float)), g.to_index(np.asarray(b, dtype=float))
    lo, hi = 0.0, float(min(cm.clearance[ia], cm.clearance[ib]))
    while hi - lo > 1e-3:
        mid = (lo + hi) / 2
        labels, _ = ndimage.label(cm.clearance > mid)
        if labels[ia] > 0 and labels[ia] == labels[ib]:
            lo = mid
        else:
            hi = mid
    return lo - radius - cm.margin


def run_world(args: tuple[int, int, float, tuple[str, ...]]) -> list[dict]:
    seed, n_wp, limit, embodiments = args
    world = generate_world("apartment", seed)
    scene = WorldScene(world)
    out = []
    for name in embodiments:
        body = get_embodiment(name)
        rng = np.random.default_rng(seed)
        trav = body_traversability(world, body)
        ok = trav.largest_component() & (trav.clearance > body.radius + 0.2)
        rows, cols = np.nonzero(ok)
        picks = rng.choice(len(rows), size=n_wp + 1, replace=False)
        pts = trav.grid.to_world(rows[picks], cols[picks])
        sim = Simulator(scene, body, SimConfig(panorama=None), seed=seed)
        occ = OccupancyMap(MapConfig.for_body(body), seed=seed)
        nav = BaseAutonomy(body)
        obs = sim.reset(Pose(float(pts[0, 0]), float(pts[0, 1]), 0.0, 0.0))
        cm = scene.collision(body)
        ctl_ms = []
        for goal in pts[1:]:
            nav.set_waypoint(goal)
            spare = route_spare(cm, np.array([obs.pose.x, obs.pose.y]), goal, body.radius)
            t0, p0, c0 = sim.t, sim.path_length, sim.collisions
            start = (obs.pose.x, obs.pose.y)
            while sim.t - t0 < limit:
                origin = np.array([obs.pose.x, obs.pose.y, obs.pose.z + body.lidar_height])
                occ.update(obs.lidar, origin, obs.pose.z, body.radius)
                tc = time.perf_counter()
                cmd = nav.step(obs.pose, occ, obs.t, obs.bumped, obs.lidar)
                ctl_ms.append((time.perf_counter() - tc) * 1000)
                if nav.status != "moving":
                    break
                obs = sim.step(cmd)
            out.append({"world": seed, "embodiment": name, "reached": nav.status == "reached",
                        "spare": round(spare, 3),
                        "status": nav.status, "collisions": sim.collisions - c0,
                        "time": sim.t - t0, "distance": sim.path_length - p0,
                        "start": [round(float(p), 2) for p in start],
                        "goal": [round(float(g), 2) for g in goal],
                        "end": [round(obs.pose.x, 2), round(obs.pose.y, 2)],
                        "ctl_ms": float(np.mean(ctl_ms)) if ctl_ms else 0.0})
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", type=int, default=50)
    ap.add_argument("--waypoints", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--limit", type=float, default=120.0, help="seconds per waypoint")
    ap.add_argument("--seed", type=int, default=700)
    ap.add_argument("--embodiments", default=",".join(EMBODIMENTS),
                    help="comma-separated subset of " + ", ".join(EMBODIMENTS))
    ap.add_argument("--out", help="write one JSON line per drive here (for tracing failures)")
    args = ap.parse_args()
    names = tuple(n for n in args.embodiments.split(",") if n)
    unknown = [n for n in names if n not in EMBODIMENTS]
    if unknown or not names:
        what = f"unknown embodiment {unknown[0]!r}" if unknown else "no embodiment given"
        ap.error(f"{what}; choose from {', '.join(EMBODIMENTS)}")
    jobs = [(args.seed + k, args.waypoints, args.limit, names) for k in range(args.worlds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        results = [r for rs in pool.map(run_world, jobs) for r in rs]
    if args.out:
        with open(args.out, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in results)
    print(f"{args.worlds} apartments x {args.waypoints} waypoints "
          f"({time.perf_counter() - t0:.0f} s wall)")
    for name in names:
        rs = [r for r in results if r["embodiment"] == name]
        reached = [r for r in rs if r["reached"]]
        speed = sum(r["distance"] for r in reached) / max(sum(r["time"] for r in reached), 1e-9)
        fails = {}
        for r in rs:
            if not r["reached"]:
                fails[r["status"]] = fails.get(r["status"], 0) + 1
        roomy = [r for r in rs if r["spare"] >= ROOMY_MARGIN]
        roomy_ok = sum(r["reached"] for r in roomy)
        print(f"{name:9s}: reached {len(reached)}/{len(rs)} = {len(reached) / len(rs):.3f} "
              f"(where a route leaves {ROOMY_MARGIN * 100:.0f} cm a side: "
              f"{roomy_ok}/{len(roomy)} = {roomy_ok / max(len(roomy), 1):.3f}), "
              f"collisions {sum(r['collisions'] for r in rs)}, mean speed {speed:.2f} m/s, "
              f"control step {np.mean([r['ctl_ms'] for r in rs]):.2f} ms, failures {fails}")


if __name__ == "__main__":
    main()
