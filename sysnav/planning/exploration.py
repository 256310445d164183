"""``InRoomExplorer``: TARE-style coverage exploration inside one room (paper Sec. IV-B).

Surface points are the boundary cells between known-free and non-free (occupied or unknown)
space in the room. Candidate viewpoints are traversable cells of the room on a 0.2 m lattice
inside the local horizon; a candidate covers the surface points within ``d_cover`` in line of
sight. Stochastic greedy selection by coverage gain (gains updated as points are claimed) runs
until the best gain falls below ``delta``; a TSP (LKH-3 through ``elkai``) orders the selection
from the robot's position; this repeats K times and the cheapest tour wins. Surface points that
a past pose already saw from within ``d_cover`` count as covered.

Distances are geodesic on the robot's map (one Dijkstra sweep from the robot over the inflated
cost grid, in a window around the room): a straight-line tour picks a viewpoint just behind a
wall first and sends the robot round the building for it, then changes its mind at the next
replan. When no candidate is reachable inside the window, the sweep is run again in a much
wider one before the room counts as covered: a robot in the demo's bedroom was 3 m from the
office, but the way there ran round a sofa 4 m outside the window, and the office was declared
covered with half its floor unseen and the bookshelf in it. Between two candidates the tour
uses the larger of their straight-line distance and the difference of their path costs from the
robot, a lower bound that the one sweep gives for free. The sweep crosses known-free space only
(small holes closed): a candidate reachable only through unknown space is usually reachable
only in the planner's optimism, round the outside of the building, and is dropped; unknown
space is the frontier fallback's business. Viewpoints the base autonomy failed to reach are not
offered again (``reject``), and the previous plan's first viewpoint wins near-ties (``stick``)
so the robot does not dither between two equally good tours. Each waypoint comes with the
surface points it is expected to see (``views``): once the robot has reached it, the caller
counts them as covered, as TARE does with visited viewpoints. The panorama's own coverage model
(rays marched on the map) and this line-of-sight test disagree on a few grazing cells along
walls, and without the credit a viewpoint the robot already stands on keeps coming back. The
local horizon bounds the candidates while the robot is near the room; a room it has to travel
to is planned over all of them, so it is not declared covered from afar.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import elkai
import numba
import numpy as np
from scipy import ndimage

from sysnav.control.global_planner import cost_grid, sweep_from
from sysnav.grid import GridSpec, distance_transform
from sysnav.scene.builder import D_COVER
from sysnav.vocabulary import TYPICAL_SIZE


@dataclass(frozen=True)
class ExplorerConfig:
    d_cover: float = D_COVER
    seen_rays: int = 180
    candidate_spacing: float = 0.2
    horizon: float = 8.0
    delta: int = 6
    repetitions: int = 4
    max_candidates: int = 160
    max_surface: int = 400
    clearance: float = 0.15
    resolution: float = 0.1
    window_margin: float = 3.0
    wide_margin: float = 12.0
    stick: float = 1.0
    close_holes: int = 2
    reject_radius: float = 0.6
    goal_sized: bool = True
    reference_size: float = 0.5
    min_cover: float = 1.5


def goal_cover(config: ExplorerConfig, category: str) -> float:
    """The coverage distance for a goal of this category: ``d_cover`` is what a detector
    needs for an object of ``reference_size``; a smaller known object (``TYPICAL_SIZE``) is
    found from nearer, by the square root of the size ratio (the simulated detector's law,
    between a fixed pixel count's linear one and none), down to ``min_cover``."""
    size = TYPICAL_SIZE.get(category)
    if not config.goal_sized or size is None or size >= config.reference_size:
        return config.d_cover
    return max(config.min_cover, config.d_cover * math.sqrt(size / config.reference_size))


@dataclass
class ExplorationPlan:
    waypoints: np.ndarray
    gains: list[int]
    remaining_surface: int
    cost: float
    views: list[np.ndarray] = field(default_factory=list)


@numba.njit(cache=True)
def _sight_kernel(passable: np.ndarray, rows: int, cols: int, ox: float, oy: float,
                  res: float, a: np.ndarray, b: np.ndarray, ts: np.ndarray) -> np.ndarray:
    out = np.ones(a.shape[0], dtype=np.bool_)
    for i in range(a.shape[0]):
        vx, vy = b[i, 0] - a[i, 0], b[i, 1] - a[i, 1]
        for j in range(ts.shape[0]):
            x = a[i, 0] + vx * ts[j]
            y = a[i, 1] + vy * ts[j]
            c = np.int32(np.floor((x - ox) / res))
            r = np.int32(np.floor((y - oy) / res))
            if r < 0 or r >= rows or c < 0 or c >= cols or passable[r * cols + c]:
                continue
            dx, dy = x - b[i, 0], y - b[i, 1]
            if not np.sqrt(dx * dx + dy * dy) < res * 1.5:
                out[i] = False
                break
    return out


def line_of_sight(free_or_unknown: np.ndarray, grid: GridSpec, a: np.ndarray, b: np.ndarray,
                  step: float) -> np.ndarray:
    """For segment pairs (N x 2 starts, N x 2 ends): no occupied cell strictly between (cells
    outside the grid, and those within 1.5 cells of the end, never block).

    A plan tests tens of thousands of pairs; a compiled kernel walks each one and stops at
    its first blocked sample. The samples are those of the whole-table form (every pair
    sampled as finely as the longest), in the same float operations, so cells on a boundary
    fall the same way."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    length = np.linalg.norm(b - a, axis=1)
    n = max(2, int(math.ceil(length.max() / step)) if len(length) else 2)
    ts = np.linspace(0.0, 1.0, n)[1:-1]
    return _sight_kernel(np.ascontiguousarray(free_or_unknown).ravel(), grid.rows, grid.cols,
                         float(grid.origin_x), float(grid.origin_y), float(grid.resolution),
                         a, b, ts)


def tsp_order(points: np.ndarray, start: np.ndarray, from_start: np.ndarray | None = None
              ) -> tuple[list[int], float]:
    """An open tour from ``start`` through ``points`` (indices into points, and its cost).

    ``from_start``: each point's path cost from ``start`` (geodesic); straight-line distances
    otherwise. Legs between points cost at least the difference of their costs from start."""
    n = len(points)
    if n == 0:
        return [], 0.0
    g = np.linalg.norm(points - start, axis=1) if from_start is None else \
        np.maximum(from_start, np.linalg.norm(points - start, axis=1))
    if n == 1:
        return [0], float(g[0])
    d = np.zeros((n + 1, n + 1))
    d[0, 1:] = d[1:, 0] = g
    d[1:, 1:] = np.maximum(np.linalg.norm(points[:, None] - points[None], axis=2),
                           np.abs(g[:, None] - g[None]))
    # An open path as a closed tour: a dummy node joined to the start for free and to every
    # point at one large fixed price, so the cheapest tour leaves the dummy through the
    # start and enters it from the path's last point. LKH wants integers: centimetres.
    full = np.zeros((n + 2, n + 2), dtype=np.int64)
    full[: n + 1, : n + 1] = np.round(d * 100.0)
    big = int(full.max()) * (n + 2) + 1
    full[n + 1, 1:n + 1] = full[1:n + 1, n + 1] = big
    tour = elkai.DistanceMatrix(full.tolist()).solve_tsp()
    tour = tour[:-1] if tour[-1] == tour[0] else tour
    k = tour.index(0)
    tour = tour[k:] + tour[:k]
    if tour[1] == n + 1:
        tour = [0] + tour[1:][::-1]
    order = [i - 1 for i in tour[1:] if 1 <= i <= n]
    legs = [d[0, order[0] + 1]] + [d[a + 1, b + 1] for a, b in zip(order, order[1:])]
    return order, float(np.sum(legs))


def geodesic_from(grid: GridSpec, free: np.ndarray, occupied: np.ndarray, robot: np.ndarray,
                  radius: float, region: np.ndarray, margin: float, close_holes: int = 2
                  ) -> np.ndarray:
    """Path cost (metres, weighted by clearance) from ``robot`` to every cell through known
    free space (holes up to ``close_holes`` cells closed), inf where unreachable; computed
    in a window around ``region`` and the robot, inf outside it."""
    out = np.full(grid.shape, np.inf)
    rr, cc = np.nonzero(region)
    r, c = (int(v) for v in grid.to_index(robot))
    if not len(rr) or not grid.contains(r, c):
        return out
    m = int(math.ceil(margin / grid.resolution))
    r0, c0 = max(min(rr.min(), r) - m, 0), max(min(cc.min(), c) - m, 0)
    r1 = min(max(rr.max(), r) + m + 1, grid.rows)
    c1 = min(max(cc.max(), c) + m + 1, grid.cols)
    win_free = free[r0:r1, c0:c1]
    cost, _ = cost_grid(occupied[r0:r1, c0:c1], win_free, grid.resolution, radius)
    if close_holes:
        win_free = win_free | ndimage.binary_closing(win_free, iterations=close_holes)
    cost[~win_free] = np.inf
    dist, _ = sweep_from(cost, (r - r0, c - c0), int(math.ceil(radius / grid.resolution)) + 2)
    out[r0:r1, c0:c1] = dist * grid.resolution
    return out


class InRoomExplorer:
    def __init__(self, radius: float, config: ExplorerConfig = ExplorerConfig(),
                 rng: np.random.Generator | None = None) -> None:
        self.radius = radius
        self.config = config
        self.rng = rng or np.random.default_rng(0)
        self._last: np.ndarray | None = None
        self.rejected = np.zeros((0, 2))

    def reject(self, xy: np.ndarray) -> None:
        """The base autonomy could not reach ``xy``: offer no viewpoint near it again."""
        self.rejected = np.vstack([self.rejected, np.asarray(xy, dtype=float)[None]])

    def near_rejected(self, xy: np.ndarray) -> np.ndarray:
        """For points (N x 2): whether each lies within ``reject_radius`` of a rejected one."""
        if not len(self.rejected) or not len(xy):
            return np.zeros(len(xy), dtype=bool)
        gap = np.linalg.norm(xy[:, None] - self.rejected[None], axis=2).min(axis=1)
        return gap <= self.config.reject_radius

    def plan(self, grid: GridSpec, free: np.ndarray, occupied: np.ndarray, room: np.ndarray,
             covered: np.ndarray, robot: np.ndarray, first: np.ndarray | None = None
             ) -> ExplorationPlan:
        """A coverage tour of the room's uncovered surface from the robot's position.

        All masks are on ``grid``: ``occupied`` the cells the robot cannot stand in
        (obstacles, and steps it cannot climb), ``room`` the room's mask, ``covered`` cells
        already seen from within ``d_cover``; while any of the surface in ``first`` is
        uncovered, the tour covers that alone (the tables a cup may stand on, before the
        open floor; when no viewpoint covers enough of it, the whole surface)."""
        plan = self._plan(grid, free, occupied, room, covered, robot, first)
        if first is not None and not len(plan.waypoints):
            plan = self._plan(grid, free, occupied, room, covered, robot, None)
        return plan

    def _plan(self, grid: GridSpec, free: np.ndarray, occupied: np.ndarray, room: np.ndarray,
              covered: np.ndarray, robot: np.ndarray, first: np.ndarray | None
              ) -> ExplorationPlan:
        cfg = self.config
        empty = ExplorationPlan(np.zeros((0, 2)), [], 0, 0.0)
        rows, cols = np.nonzero(room)
        if not len(rows):
            return empty
        # The raster work is done in a window round the room: wide enough for the two-cell
        # growth and for every clearance the candidate test compares, so the results are
        # those of the whole map (a 40-room building's map is tens of times one room's).
        res = grid.resolution
        pad = int(math.ceil((self.radius + cfg.clearance) / res)) + 4
        r0, c0 = max(rows.min() - pad, 0), max(cols.min() - pad, 0)
        win = (slice(r0, min(rows.max() + pad + 1, grid.rows)),
               slice(c0, min(cols.max() + pad + 1, grid.cols)))
        w_free, w_occ, w_room = free[win], occupied[win], room[win]
        w_grown = ndimage.binary_dilation(w_room, iterations=2)
        boundary = ~w_free & ndimage.binary_dilation(w_free & w_room)
        surface = boundary & w_grown & ~covered[win]
        if first is not None and (surface & first[win]).any():
            surface &= first[win]
        sr, sc = np.nonzero(surface)
        if len(sr) == 0:
            return empty
        if len(sr) > cfg.max_surface:
            keep = self.rng.choice(len(sr), cfg.max_surface, replace=False)
            sr, sc = sr[keep], sc[keep]
        surf_xy = grid.to_world(sr + r0, sc + c0)
        clearance = distance_transform(~w_occ) * res
        ok = w_free & w_room & (clearance > self.radius + cfg.clearance)
        step = max(1, int(round(cfg.candidate_spacing / res)))
        lattice = np.zeros_like(ok)
        lattice[(-r0) % step::step, (-c0) % step::step] = True
        spots = ok & lattice
        grown = np.zeros(grid.shape, dtype=bool)
        grown[win] = w_grown
        geo = geodesic_from(grid, free, occupied, robot, self.radius, grown, cfg.window_margin,
                            cfg.close_holes)
        if spots.any() and not (spots & np.isfinite(geo[win])).any():
            geo = geodesic_from(grid, free, occupied, robot, self.radius, grown,
                                cfg.wide_margin, cfg.close_holes)
        cr, cc = np.nonzero(spots & np.isfinite(geo[win]))
        cr, cc = cr + r0, cc + c0
        cand = grid.to_world(cr, cc)
        cgeo = geo[cr, cc]
        near = np.linalg.norm(cand - robot, axis=1) <= cfg.horizon
        if not near.any():
            near[:] = True
        near &= ~self.near_rejected(cand)
        cand, cgeo = cand[near], cgeo[near]
        if len(cand) == 0:
            return ExplorationPlan(np.zeros((0, 2)), [], len(sr), 0.0)
        if len(cand) > cfg.max_candidates:
            keep = self.rng.choice(len(cand), cfg.max_candidates, replace=False)
            cand, cgeo = cand[keep], cgeo[keep]
        d = np.linalg.norm(cand[:, None] - surf_xy[None], axis=2)
        ci, si = np.nonzero(d <= cfg.d_cover)
        passable = free | ~occupied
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
            order, cost = tsp_order(cand[chosen], robot, cgeo[chosen])
            views = [surf_xy[cover[chosen[i]]] for i in order]
            plan = ExplorationPlan(cand[chosen][order], [gains[i] for i in order],
                                   int(left.sum()), cost, views)
            if best is None or self._score(plan) < self._score(best):
                best = plan
        self._last = best.waypoints[0] if len(best.waypoints) else None
        return best

    def _score(self, plan: ExplorationPlan) -> float:
        """Tour cost, less ``stick`` when it starts where the previous plan did."""
        if self._last is None or not len(plan.waypoints) or \
                np.linalg.norm(plan.waypoints[0] - self._last) > 0.5:
            return plan.cost
        return plan.cost - self.config.stick
