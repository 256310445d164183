"""Frontiers: where known free space meets unknown space, grouped into clusters.

The baselines (nearest-frontier and semantic-frontier exploration) plan with nothing else;
SysNav keeps its own simpler fallback for space outside every room. Distances are
geodesic on the robot's own map (one Dijkstra sweep from the robot), so a frontier behind a
wall is not mistaken for a near one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from sysnav.control.global_planner import cost_grid, sweep_from
from sysnav.grid import GridSpec


@dataclass
class Frontier:
    id: int
    goal: np.ndarray
    centroid: np.ndarray
    size: int
    distance: float


def frontier_cells(free: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Free cells beside unknown space (4-connected): where the map can grow."""
    return free & ndimage.binary_dilation(~known)


def frontier_clusters(grid: GridSpec, free: np.ndarray, blocked: np.ndarray, known: np.ndarray,
                      robot: np.ndarray, radius: float, min_cells: int = 6,
                      min_distance: float = 1.0) -> list[Frontier]:
    """Reachable frontier clusters, nearest first.

    A cluster's goal is its cell the robot fits in that is closest (geodesically) to the
    robot; clusters the robot cannot reach on its map, and those within ``min_distance``
    (it is standing at them), are left out.
    """
    frontier = frontier_cells(free, known)
    if frontier.sum() < min_cells:
        return []
    labels, n = ndimage.label(frontier, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    cost, _ = cost_grid(blocked, free, grid.resolution, radius)
    r, c = grid.to_index(robot)
    r, c = int(np.clip(r, 0, grid.rows - 1)), int(np.clip(c, 0, grid.cols - 1))
    dist, _ = sweep_from(cost, (r, c), 3)
    dist = dist * grid.resolution
    rr, cc = np.nonzero(frontier & np.isfinite(dist) & (sizes[labels] >= min_cells))
    if not len(rr):
        return []
    lab = labels[rr, cc]
    d = dist[rr, cc]
    order = np.lexsort((d, lab))
    lab, rr, cc, d = lab[order], rr[order], cc[order], d[order]
    first = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    fr, fc = np.nonzero(frontier)
    fxy = grid.to_world(fr, fc)
    fl = labels[fr, fc]
    centroids = np.column_stack([np.bincount(fl, fxy[:, 0], n + 1),
                                 np.bincount(fl, fxy[:, 1], n + 1)]) / np.maximum(sizes, 1)[:, None]
    xy = grid.to_world(rr, cc)
    out = [Frontier(int(lab[i]), xy[i], centroids[lab[i]], int(sizes[lab[i]]), float(d[i]))
           for i in first if d[i] >= min_distance]
    return sorted(out, key=lambda f: f.distance)
