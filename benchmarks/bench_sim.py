"""Simulator timings on one core: LiDAR scan and panorama in a 40-room building, simulator
steps per second, and the real-time factor of an apartment episode (LiDAR at 10 Hz, panorama
at 1 Hz). Budget: at least 10x faster than real time.

Run: ``python -m benchmarks.bench_sim``. Prints figures; asserts nothing.
"""

from __future__ import annotations

import os
import time

import numpy as np

from sysnav.sim.generator import generate_world
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.truth import body_traversability
from sysnav.types import Command, Pose


def _pin_one_core() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})


def _start(world, sim) -> Pose:
    trav = body_traversability(world, sim.body)
    rows, cols = np.nonzero(trav.free & (trav.clearance > 0.8))
    xy = trav.grid.to_world(rows[len(rows) // 2], cols[len(rows) // 2])
    return Pose(float(xy[0]), float(xy[1]), 0.0, 0.0)


def _ms(samples: list[float]) -> str:
    arr = np.asarray(samples) * 1000
    return f"mean {arr.mean():.1f} ms, p95 {np.percentile(arr, 95):.1f} ms"


def main() -> None:
    _pin_one_core()
    building = generate_world("building", 5, 40)
    t = time.perf_counter()
    scene = WorldScene(building)
    print(f"40-room building scene (mesh + Embree): {(time.perf_counter() - t) * 1000:.0f} ms, "
          f"{scene.mesh.n_triangles} triangles")
    sim = Simulator(scene, "wheeled")
    start = _start(building, sim)
    sim.reset(start)
    rng = np.random.default_rng(0)
    lid, pano = [], []
    pos = np.array([start.x, start.y, 1.0])
    for _ in range(50):
        t = time.perf_counter()
        sim.lidar.scan(pos, 0.0, rng)
        lid.append(time.perf_counter() - t)
    for _ in range(10):
        t = time.perf_counter()
        sim.panorama_camera.capture(pos, 0.0)
        pano.append(time.perf_counter() - t)
    print(f"building LiDAR scan (20k rays): {_ms(lid)}")
    print(f"building panorama 1024x512: {_ms(pano)}")
    for label, world in (("apartment", generate_world("apartment", 5, 8)),
                         ("40-room building", building)):
        for name in ("wheeled", "habitat"):
            sim = Simulator(world, name)
            sim.reset(_start(world, sim))
            n = 300 if name == "wheeled" else 100
            steps = []
            for i in range(n):
                cmd = (Command(vx=0.8, wz=0.6 if (i // 30) % 2 else -0.6) if name == "wheeled"
                       else Command(action=["forward", "left", "forward", "right"][i % 4]))
                t = time.perf_counter()
                sim.step(cmd)
                steps.append(time.perf_counter() - t)
            wall = sum(steps)
            if name == "habitat":
                print(f"{label}, habitat profile (RGB-D every action): {n / wall:.1f} "
                      f"actions/s")
            else:
                print(f"{label}, {name}: {n / wall:.1f} steps/s, real-time factor "
                      f"{sim.t / wall:.1f}x (simulated {sim.t:.0f} s in {wall:.2f} s; "
                      f"budget 10x)")


if __name__ == "__main__":
    main()
