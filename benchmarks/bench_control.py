"""Base autonomy timings on one core in a generated apartment: the local planner plus follower
per 10 Hz step (budget 5 ms), and the whole ``BaseAutonomy.step`` including the 1 Hz global
replans; also the map update per scan.

Run: ``python -m benchmarks.bench_control``. Prints figures; asserts nothing.
"""

from __future__ import annotations

import os
import time

import numpy as np

from sysnav.control.base_autonomy import BaseAutonomy
from sysnav.control.motion import speed_scale
from sysnav.embodiments import get_embodiment
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.sim.generator import generate_world
from sysnav.sim.simulator import SimConfig, Simulator
from sysnav.sim.truth import body_traversability
from sysnav.types import Pose


def main() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    world = generate_world("apartment", 3, 8)
    body = get_embodiment("wheeled")
    sim = Simulator(world, body, SimConfig(panorama=None))
    trav = body_traversability(world, body)
    rows, cols = np.nonzero(trav.free & (trav.clearance > 0.6))
    rng = np.random.default_rng(0)
    pts = trav.grid.to_world(rows, cols)[rng.choice(len(rows), 6, replace=False)]
    occ = OccupancyMap(MapConfig.for_body(body))
    nav = BaseAutonomy(body)
    obs = sim.reset(Pose(float(pts[0, 0]), float(pts[0, 1]), 0.0, 0.0))
    local_ms, step_ms, map_ms = [], [], []
    for goal in pts[1:]:
        nav.set_waypoint(goal)
        t0 = sim.t
        while sim.t - t0 < 60 and nav.status == "moving":
            t = time.perf_counter()
            occ.update(obs.lidar, np.array([obs.pose.x, obs.pose.y, body.lidar_height]), 0.0,
                       body.radius)
            map_ms.append((time.perf_counter() - t) * 1000)
            t = time.perf_counter()
            cmd = nav.step(obs.pose, occ, obs.t, obs.bumped, obs.lidar)
            step_ms.append((time.perf_counter() - t) * 1000)
            here = np.array([obs.pose.x, obs.pose.y])
            obstacles = nav._obstacles(occ, obs.pose)
            t = time.perf_counter()
            plan = nav.local.plan(obstacles, here, obs.pose.yaw, nav._carrot(obs.pose),
                                  nav._guide(obs.pose))
            if plan is not None:
                nav.motion.command(nav.local.safe_target(plan.path, 0.5, plan.squeeze),
                                   speed_scale(plan.clearance, body), False)
            local_ms.append((time.perf_counter() - t) * 1000)
            obs = sim.step(cmd)
    for name, xs in (("local planner + follower", local_ms), ("BaseAutonomy.step", step_ms),
                     ("map update per scan", map_ms)):
        print(f"{name}: mean {np.mean(xs):.2f} ms, p95 {np.percentile(xs, 95):.2f} ms "
              f"(n={len(xs)})")


if __name__ == "__main__":
    main()
