"""Ground truth for scoring: traversability for a robot radius, geodesic distances, visibility.

Read by the scorer, the episode maker and the tests only; agents never see it (the honesty
rule). Distances run over a 16-neighbour grid graph with Euclidean step lengths, which keeps
the metric error of a grid path under about 3 % on any heading (8 neighbours: up to 8 %).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from sysnav.grid import GridSpec
from sysnav.sim.raster import draw
from sysnav.sim.world import World, solid_wall_footprints

OBSTACLE_TOP = 1.0
_STEPS = [(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3)
          if (dr, dc) != (0, 0) and np.gcd(abs(dr), abs(dc)) == 1]


@dataclass
class Traversability:
    """Obstacles and the cells a robot's centre may occupy, for one radius."""

    grid: GridSpec
    obstacle: np.ndarray
    clearance: np.ndarray
    free: np.ndarray
    radius: float

    def reachable_from(self, xy: np.ndarray) -> np.ndarray:
        """The connected free component holding the point (all False if the point is blocked)."""
        labels, _ = ndimage.label(self.free, structure=np.ones((3, 3)))
        r, c = self.grid.to_index(np.asarray(xy, dtype=float))
        if not self.grid.contains(r, c) or labels[r, c] == 0:
            return np.zeros(self.grid.shape, dtype=bool)
        return labels == labels[r, c]


def obstacle_mask(world: World, grid: GridSpec, obstacle_top: float = OBSTACLE_TOP
                  ) -> np.ndarray:
    """Cells blocked at floor level: solid walls and objects whose bottom is below ``top``."""
    mask = np.zeros(grid.shape, dtype=bool)
    for foot in solid_wall_footprints(world, z=0.05):
        draw(mask, grid, foot)
    for obj in world.objects:
        if obj.bottom < obstacle_top:
            draw(mask, grid, obj.footprint())
    return mask


def traversability(world: World, radius: float, resolution: float = 0.05,
                   obstacle_top: float = OBSTACLE_TOP) -> Traversability:
    xmin, ymin, xmax, ymax = world.bounds()
    grid = GridSpec.covering(xmin, ymin, xmax, ymax, resolution, margin=0.5)
    obstacle = obstacle_mask(world, grid, obstacle_top)
    clearance = ndimage.distance_transform_edt(~obstacle) * resolution
    free = clearance > radius
    inside = np.zeros(grid.shape, dtype=bool)
    for room in world.rooms:
        draw(inside, grid, room.shape)
    return Traversability(grid, obstacle, clearance, free & inside, radius)


def geodesic_field(trav: Traversability, sources: np.ndarray) -> np.ndarray:
    """Shortest free-space distance (metres) from any source cell to every cell; inf if cut off.

    ``sources`` is a boolean mask over the grid; source cells need not be free (a target
    region), but paths only step through free cells.
    """
    free = trav.free | sources
    rows, cols = trav.grid.shape
    idx = np.full(free.shape, -1, dtype=np.int64)
    cells = np.flatnonzero(free)
    idx.flat[cells] = np.arange(cells.size)
    r, c = np.divmod(cells, cols)
    src, dst, w = [], [], []
    for dr, dc in _STEPS:
        rr, cc = r + dr, c + dc
        ok = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        ok[ok] &= free[rr[ok], cc[ok]]
        if max(abs(dr), abs(dc)) == 2:
            mr, mc = r + dr // 2 if abs(dr) == 2 else r, c + dc // 2 if abs(dc) == 2 else c
            mr2, mc2 = r + (dr - dr // 2), c + (dc - dc // 2)
            ok[ok] &= free[mr[ok], mc[ok]] & free[mr2[ok], mc2[ok]]
        src.append(np.flatnonzero(ok))
        dst.append(idx[rr[ok], cc[ok]])
        w.append(np.full(int(ok.sum()), np.hypot(dr, dc) * trav.grid.resolution))
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))),
                       shape=(cells.size, cells.size)).tocsr()
    start = idx.flat[np.flatnonzero(sources)]
    start = start[start >= 0]
    out = np.full(free.shape, np.inf)
    if start.size == 0:
        return out
    dist = dijkstra(graph, directed=True, indices=start, min_only=True)
    out.flat[cells] = dist
    return out
