"""Scripted tours for evaluating perception and mapping: truth shortest paths through every room.

These read the world's truth (they are evaluation tools, like the scorer) and produce poses for
``Simulator.place``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from sysnav.embodiments import Embodiment
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.perception.projection import panorama_points
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.truth import Traversability, geodesic_field, traversability
from sysnav.sim.world import World
from sysnav.sim.raster import draw
from sysnav.types import Observation, Pose

_NB = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]


def descend(field: np.ndarray, start: tuple[int, int], max_steps: int = 100000
            ) -> list[tuple[int, int]]:
    """Cells from ``start`` down the distance field to a source (field 0)."""
    path = [start]
    r, c = start
    rows, cols = field.shape
    for _ in range(max_steps):
        if field[r, c] <= 1e-9:
            break
        best = (field[r, c], r, c)
        for dr, dc in _NB:
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and field[rr, cc] < best[0]:
                best = (field[rr, cc], rr, cc)
        if (best[1], best[2]) == (r, c):
            break
        r, c = best[1], best[2]
        path.append((r, c))
    return path


def room_tour(world: World, body: Embodiment, rng: np.random.Generator, spacing: float = 0.08,
              trav: Traversability | None = None) -> list[tuple[float, float, float]]:
    """Poses (x, y, yaw) along truth shortest paths visiting the most open cell of each room,
    kept 10 cm further from obstacles than the robot needs; a room that cannot be reached
    so (a bathroom behind a narrow door and a cabinet) is visited as close as the robot
    fits, on the legs to and from it."""
    trav = trav or traversability(world, body.radius + 0.1, 0.1, body.height, body.step_height)
    main = trav.largest_component()
    tight: Traversability | None = None
    tight_main = main
    goals: list[tuple[tuple[int, int], bool]] = []
    for room in world.rooms:
        mask = np.zeros(trav.grid.shape, dtype=bool)
        draw(mask, trav.grid, room.shape)
        cand, src = mask & main, trav
        if not cand.any():
            if tight is None:
                tight = traversability(world, body.radius, trav.grid.resolution, body.height,
                                       body.step_height)
                tight_main = tight.largest_component()
            cand, src = mask & tight_main, tight
        if cand.any():
            clear = np.where(cand, src.clearance, -1)
            cell = np.unravel_index(int(np.argmax(clear)), clear.shape)
            goals.append(((int(cell[0]), int(cell[1])), src is tight))
    order = [goals.pop(int(rng.integers(len(goals))))]
    while goals:
        cur = np.array(order[-1][0])
        k = int(np.argmin([np.hypot(*(np.array(g) - cur)) for g, _ in goals]))
        order.append(goals.pop(k))
    cells: list[tuple[int, int]] = [order[0][0]]
    for (a, a_tight), (b, b_tight) in zip(order, order[1:]):
        src = np.zeros(trav.grid.shape, dtype=bool)
        src[b] = True
        leg = tight if tight is not None and (a_tight or b_tight) else trav
        field = geodesic_field(leg, src)
        if not np.isfinite(field[a]):
            continue
        cells += descend(field, tuple(a))[1:]
    xy = trav.grid.to_world(np.array([c[0] for c in cells]), np.array([c[1] for c in cells]))
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    samples = np.arange(0.0, s[-1], spacing)
    x = np.interp(samples, s, xy[:, 0])
    y = np.interp(samples, s, xy[:, 1])
    yaw = np.arctan2(np.gradient(y), np.gradient(x)) if len(x) > 1 else np.zeros(len(x))
    return [(float(a), float(b), float(math.remainder(c, 2 * math.pi)))
            for a, b, c in zip(x, y, yaw)]


def map_tour(world: World, body: Embodiment, seed: int, spacing: float = 0.15
             ) -> Iterator[tuple[int, OccupancyMap, Observation]]:
    """Drive a ``room_tour`` by placing the robot pose by pose, folding every scan into a
    map and every panorama's depth into its heights, as the agent's perception does; yields
    (step, map, observation) after each update."""
    sim = Simulator(WorldScene(world), body, SimConfig(), seed=seed)
    occ = OccupancyMap(MapConfig.for_body(body), seed=seed)
    tour = room_tour(world, body, np.random.default_rng(seed), spacing=spacing)
    obs = sim.reset(Pose(*tour[0][:2], 0.0, tour[0][2]))
    for k, nxt in enumerate(tour[1:] + [None]):
        occ.update(obs.lidar, np.array([obs.pose.x, obs.pose.y, obs.pose.z + body.lidar_height]),
                   obs.pose.z, body.radius)
        if obs.panorama is not None:
            occ.update_heights(panorama_points(obs.panorama.depth, obs.panorama.pose),
                               obs.pose.z)
        yield k, occ, obs
        if nxt is not None and sim.kin.collision.free(np.array([nxt[:2]]), body.radius)[0]:
            obs = sim.place(Pose(nxt[0], nxt[1], 0.0, nxt[2]))
