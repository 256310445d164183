"""Exploration alone: SysNav searches generated apartments for a category that is not there,
so it explores until it gives up or runs out of time; the script prints, for every room the
robot visited, the share of its free floor that was covered (within d_cover of a panorama
pose, in line of sight). Target: at least 95 % of each visited room.

Run: ``python scripts/exploration_eval.py [--worlds 8] [--time-limit 480] [--workers 1]``.
Truth is read here, by the examiner: free floor is every cell inside the room's polygon that
no wall or object covers; sight is blocked by walls and by objects taller than the camera.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import shapely

from sysnav.grid import GridSpec
from sysnav.scene.builder import coverage_cells
from sysnav.sim.raster import draw
from sysnav.sim.truth import obstacle_mask
from sysnav.sim.world import solid_wall_footprints

VISIT_STEPS = 10


def _absent_category(world) -> str:
    from sysnav.sim.generator.catalog import CATEGORIES
    present = {o.category for o in world.objects}
    return next(c for c in sorted(CATEGORIES) if c not in present)


def run_world(job: tuple[int, float]) -> dict:
    seed, limit = job
    import torch

    from sysnav.eval.assemble import EvalSettings, assemble
    from sysnav.eval.episodes import Episode, EpisodeMaker
    from sysnav.eval.runner import run_episode
    from sysnav.sim.generator import generate_world
    from sysnav.sim.simulator import WorldScene

    torch.set_num_threads(1)
    world = generate_world("apartment", seed)
    start = EpisodeMaker("wheeled").make([("w", world)], 1, seed, kinds=("plain",))[0].start
    goal_text = _absent_category(world).replace("_", " ")
    ep = Episode(f"explore-{seed}", "w", start, goal_text, [], limit)
    settings = EvalSettings(room_vocabulary="home")
    parts = assemble(WorldScene(world), ep, settings, seed)
    body = parts.body
    run = run_episode(parts, ep, seed=seed)
    traj = np.asarray(run.sim.trajectory)

    xmin, ymin, xmax, ymax = world.bounds()
    grid = GridSpec.covering(xmin, ymin, xmax, ymax, 0.05, margin=0.5)
    floor_free = ~obstacle_mask(world, grid)
    sight = np.zeros(grid.shape, dtype=bool)
    for foot in solid_wall_footprints(world, z=body.camera_height):
        draw(sight, grid, foot)
    for o in world.objects:
        if o.bottom < body.camera_height < o.top:
            draw(sight, grid, o.footprint())
    covered = np.zeros(grid.rows * grid.cols, dtype=bool)
    d_cover = settings.config.exploration.d_cover
    pano_rows = traj[np.r_[True, np.diff(np.floor(traj[:, 0])) > 0]]
    for _, x, y, _ in pano_rows:
        covered[coverage_cells(grid, sight, (x, y), d_cover, 360)] = True
    covered = covered.reshape(grid.shape)
    rooms = []
    for room in world.rooms:
        inside = shapely.contains_xy(room.shape, traj[:, 1], traj[:, 2]).sum()
        if inside < VISIT_STEPS:
            continue
        mask = np.zeros(grid.shape, dtype=bool)
        draw(mask, grid, room.shape)
        free = mask & floor_free
        if free.sum() == 0:
            continue
        rooms.append({"room": room.id, "type": room.type,
                      "coverage": float((covered & free).sum() / free.sum())})
    return {"seed": seed, "stop": run.result["stop_reason"], "time_s": run.result["time_s"],
            "rooms": rooms, "world_rooms": len(world.rooms)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--worlds", type=int, default=8)
    ap.add_argument("--time-limit", type=float, default=480.0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=3000)
    args = ap.parse_args()
    t0 = time.perf_counter()
    jobs = [(args.seed + k, args.time_limit) for k in range(args.worlds)]
    with ProcessPoolExecutor(args.workers) as pool:
        res = list(pool.map(run_world, jobs))
    cov = np.array([r["coverage"] for w in res for r in w["rooms"]])
    for w in res:
        worst = min((r["coverage"] for r in w["rooms"]), default=float("nan"))
        print(f"apartment {w['seed']}: {w['stop']} at {w['time_s']:.0f} s, visited "
              f"{len(w['rooms'])}/{w['world_rooms']} rooms, worst room coverage {worst:.3f}")
        for r in w["rooms"]:
            if r["coverage"] < 0.95:
                print(f"  below 0.95: {r['room']} ({r['type']}) {r['coverage']:.3f}")
    print(f"{len(cov)} visited rooms in {len(res)} apartments "
          f"({time.perf_counter() - t0:.0f} s wall): coverage mean {cov.mean():.3f}, "
          f"min {cov.min():.3f}, rooms >= 0.95: {(cov >= 0.95).mean():.3f}")


if __name__ == "__main__":
    main()
