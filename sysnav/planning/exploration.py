"""``InRoomExplorer``: TARE-style coverage exploration inside one room (paper Sec. IV-B).

Surface points are the boundary cells between known-free and non-free (occupied or unknown)
space in the room. Candidate viewpoints are traversable cells of the room on a 0.2 m lattice
inside the local horizon; a candidate covers the surface points within ``d_cover`` in line of
sight. Stochastic greedy selection by coverage gain (gains updated as points are claimed) runs
until the best gain falls below ``delta``; a TSP (LKH-3 through ``elkai``) orders the selection
from the robot's position; this repeats K times and the cheapest tour wins. Surface points that
a past pose already saw from within ``d_cover`` count as covered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import elkai
import numpy as np
from scipy import ndimage

from sysnav.grid import GridSpec


@dataclass(frozen=True)
class ExplorerConfig:
    d_cover: float = 3.0
    candidate_spacing: float = 0.2
    horizon: float = 8.0
    delta: int = 6
    repetitions: int = 4
    max_candidates: int = 160
    max_surface: int = 400
    clearance: float = 0.15
    resolution: float = 0.1


@dataclass
class ExplorationPlan:
    waypoints: np.ndarray
    gains: list[int]
    remaining_surface: int
    cost: float


def line_of_sight(free_or_unknown: np.ndarray, grid: GridSpec, a: np.ndarray, b: np.ndarray,
                  step: float) -> np.ndarray:
    """For segment pairs (N x 2 starts, N x 2 ends): no occupied cell strictly between."""
    vec = b - a
    length = np.linalg.norm(vec, axis=1)
    n = max(2, int(math.ceil(length.max() / step)) if len(length) else 2)
    ts = np.linspace(0.0, 1.0, n)[1:-1]
    pts = a[:, None, :] + vec[:, None, :] * ts[None, :, None]
    r, c = grid.to_index(pts)
    inside = grid.contains(r, c)
    r, c = np.clip(r, 0, grid.rows - 1), np.clip(c, 0, grid.cols - 1)
    ok = free_or_unknown[r, c] | ~inside
    near_end = (np.linalg.norm(pts - b[:, None, :], axis=2) < grid.resolution * 1.5)
    return np.all(ok | near_end, axis=1)


def tsp_order(points: np.ndarray, start: np.ndarray) -> tuple[list[int], float]:
    """An open tour from ``start`` through ``points`` (indices into points, and its length)."""
    n = len(points)
    if n == 0:
        return [], 0.0
    if n == 1:
        return [0], float(np.linalg.norm(points[0] - start))
    nodes = np.vstack([start, points])
    d = np.linalg.norm(nodes[:, None] - nodes[None], axis=2)
    full = np.zeros((n + 2, n + 2))
    full[: n + 1, : n + 1] = d
    full[n + 1, 1:n + 1] = full[1:n + 1, n + 1] = 0.0
    full[n + 1, 0] = full[0, n + 1] = 1e6
    tour = elkai.DistanceMatrix(full.tolist()).solve_tsp()
    tour = tour[:-1] if tour[-1] == tour[0] else tour
    k = tour.index(0)
    tour = tour[k:] + tour[:k]
    if tour[1] == n + 1:
        tour = [0] + tour[1:][::-1]
    order = [i - 1 for i in tour[1:] if 1 <= i <= n]
    path = np.vstack([start, points[order]])
    return order, float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


class InRoomExplorer:
    def __init__(self, radius: float, config: ExplorerConfig = ExplorerConfig(),
                 rng: np.random.Generator | None = None) -> None:
        self.radius = radius
        self.config = config
        self.rng = rng or np.random.default_rng(0)

    def plan(self, grid: GridSpec, free: np.ndarray, occupied: np.ndarray, room: np.ndarray,
             covered: np.ndarray, robot: np.ndarray) -> ExplorationPlan:
        """A coverage tour of the room's uncovered surface from the robot's position.

        All masks are on ``grid``: ``room`` the room's mask, ``covered`` cells already seen
        from within ``d_cover``."""
        cfg = self.config
        unknown = ~(free | occupied)
        grown = ndimage.binary_dilation(room, iterations=2)
        nonfree = ~free
        boundary = nonfree & ndimage.binary_dilation(free & room)
        surface = boundary & grown & ~covered
        sr, sc = np.nonzero(surface)
        if len(sr) == 0:
            return ExplorationPlan(np.zeros((0, 2)), [], 0, 0.0)
        if len(sr) > cfg.max_surface:
            keep = self.rng.choice(len(sr), cfg.max_surface, replace=False)
            sr, sc = sr[keep], sc[keep]
        surf_xy = grid.to_world(sr, sc)
        clearance = ndimage.distance_transform_edt(~occupied) * grid.resolution
        ok = free & room & (clearance > self.radius + cfg.clearance)
        step = max(1, int(round(cfg.candidate_spacing / grid.resolution)))
        lattice = np.zeros_like(ok)
        lattice[::step, ::step] = True
        cr, cc = np.nonzero(ok & lattice)
        cand = grid.to_world(cr, cc)
        near = np.linalg.norm(cand - robot, axis=1) <= cfg.horizon
        cand = cand[near]
        if len(cand) == 0:
            return ExplorationPlan(np.zeros((0, 2)), [], len(sr), 0.0)
        if len(cand) > cfg.max_candidates:
            cand = cand[self.rng.choice(len(cand), cfg.max_candidates, replace=False)]
        d = np.linalg.norm(cand[:, None] - surf_xy[None], axis=2)
        ci, si = np.nonzero(d <= cfg.d_cover)
        passable = free | unknown
        vis = line_of_sight(passable, grid, cand[ci], surf_xy[si], grid.resolution * 0.8)
        cover = np.zeros((len(cand), len(surf_xy)), dtype=bool)
        cover[ci[vis], si[vis]] = True
        best: ExplorationPlan | None = None
        for _ in range(cfg.repetitions):
            left = np.ones(len(surf_xy), dtype=bool)
            chosen, gains = [], []
            while True:
                g = (cover & left).sum(axis=1)
                if g.max() < cfg.delta:
                    break
                top = np.argsort(-g)[:5]
                w = g[top].astype(float) ** 2
                pick = int(top[self.rng.choice(len(top), p=w / w.sum())])
                chosen.append(pick)
                gains.append(int(g[pick]))
                left &= ~cover[pick]
            order, cost = tsp_order(cand[chosen], robot)
            plan = ExplorationPlan(cand[chosen][order], [gains[i] for i in order],
                                   int(left.sum()), cost)
            if best is None or plan.cost < best.cost:
                best = plan
        return best
