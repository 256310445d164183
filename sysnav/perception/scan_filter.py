"""Range denoising of a registered LiDAR scan, for the local obstacle check.

A LiDAR's noise lies along each beam (the Mid-360: about 2 cm, one sigma), and the local
planner asks "how near is the nearest point?", the minimum over the hundreds of points a wall
beside the robot returns. That minimum sits about three sigmas in front of the surface: gaps
read 12 to 14 cm narrower than they are, and a 0.8 m gap that a 0.6 m robot clears by 10 cm
reads closed.

The fix works in the sensor's own terms. A beam's direction is exact and only its range is
noisy, so each point's range is replaced by the median range of the beams around it (within
``rho`` radians) that hit the same surface (ranges within ``gate``). The median, unlike a
mean, keeps a depth edge where it is: at a door jamb's edge the beams that pass the jamb and
hit the far wall are gated out, and the jamb keeps its corner. A thin obstacle, a table leg,
is its own surface and stays. The lower median of an even count is taken, the nearer one.

The neighbour search runs in a compiled kernel over a grid of unit beam directions (cells of
``rho``): the k nearest beams within ``rho`` are the same as a KD-tree's, found without a
tree, about three times as fast over the 4,000 to 11,000 near points of a scan.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _median_ranges(u: np.ndarray, r: np.ndarray, k: int, rho: float, gate: float
                   ) -> np.ndarray:
    """Per beam: the lower median range over its ``k`` nearest beams (chord distance below
    ``rho``, itself included) whose range is within ``gate`` of its own."""
    n = u.shape[0]
    inv = 1.0 / rho
    # Cells are offset by two along each axis, so that every neighbour's key, and the key
    # before it, is a valid index.
    side = int(np.floor(2.0 * inv)) + 4
    cell = np.empty((n, 3), np.int64)
    key = np.empty(n, np.int64)
    start = np.zeros(side * side * side + 1, np.int64)
    for i in range(n):
        for a in range(3):
            cell[i, a] = int(np.floor((u[i, a] + 1.0) * inv)) + 2
        key[i] = (cell[i, 0] * side + cell[i, 1]) * side + cell[i, 2]
        start[key[i] + 1] += 1
    for c in range(side * side * side):
        start[c + 1] += start[c]
    # A counting sort in place (a copy of ``start`` costs more than the rest of the set-up):
    # afterwards ``end[c]`` is where cell c's members end, ``end[c - 1]`` where they start.
    end = start
    su = np.empty((n, 3))
    sr = np.empty(n)
    for i in range(n):
        j = end[key[i]]
        end[key[i]] += 1
        su[j, 0], su[j, 1], su[j, 2] = u[i, 0], u[i, 1], u[i, 2]
        sr[j] = r[i]
    bound = rho * rho
    out = np.empty(n)
    near_d = np.empty(n)
    near_j = np.empty(n, np.int64)
    heap_d = np.empty(k)
    heap_r = np.empty(k)
    vals = np.empty(k)
    for q in range(n):
        ux, uy, uz = u[q, 0], u[q, 1], u[q, 2]
        # Every beam within rho, gathered without a branch per candidate (the three cells
        # along z are consecutive keys, so one run of members each).
        m = 0
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                base = ((cell[q, 0] + dx) * side + cell[q, 1] + dy) * side + cell[q, 2]
                for j in range(end[base - 2], end[base + 1]):
                    ex, ey, ez = ux - su[j, 0], uy - su[j, 1], uz - su[j, 2]
                    d = ex * ex + ey * ey + ez * ez
                    near_d[m] = d
                    near_j[m] = j
                    m += d < bound
        # The k nearest of them in a max-heap on distance (all of them when there are no
        # more than k: their order does not matter to the median).
        h = 0
        if m <= k:
            for t in range(m):
                heap_r[t] = sr[near_j[t]]
            h = m
        else:
            for t in range(m):
                d, rv = near_d[t], sr[near_j[t]]
                if h < k:
                    p = h
                    h += 1
                    while p > 0 and heap_d[(p - 1) >> 1] < d:
                        heap_d[p], heap_r[p] = heap_d[(p - 1) >> 1], heap_r[(p - 1) >> 1]
                        p = (p - 1) >> 1
                    heap_d[p], heap_r[p] = d, rv
                elif d < heap_d[0]:
                    p = 0
                    while True:
                        c = 2 * p + 1
                        if c >= k:
                            break
                        if c + 1 < k and heap_d[c + 1] > heap_d[c]:
                            c += 1
                        if heap_d[c] <= d:
                            break
                        heap_d[p], heap_r[p] = heap_d[c], heap_r[c]
                        p = c
                    heap_d[p], heap_r[p] = d, rv
        # The lower median of their ranges within the gate, by insertion.
        cnt = 0
        for a in range(h):
            rv = heap_r[a]
            if abs(rv - r[q]) < gate:
                p = cnt
                while p > 0 and vals[p - 1] > rv:
                    vals[p] = vals[p - 1]
                    p -= 1
                vals[p] = rv
                cnt += 1
        out[q] = vals[(cnt - 1) // 2]
    return out


def denoise_ranges(points: np.ndarray, origin: np.ndarray, k: int = 24, rho: float = 0.05,
                   gate: float = 0.1) -> np.ndarray:
    """``points`` (N x 3, world frame) moved along their beams from ``origin`` (the sensor)
    to the median range of their ``k`` nearest beams within ``rho`` radians and ``gate``
    metres of their own range. A point with no such neighbour keeps its range."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return pts.copy()
    rel = pts - np.asarray(origin, dtype=np.float64)
    r = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
    u = rel / r[:, None]
    # Chord length on the unit sphere stands in for the angle: equal to 0.1% at 0.05 rad.
    median = _median_ranges(u, r, min(k, len(pts)), rho, gate)
    return np.asarray(origin, dtype=np.float64) + u * median[:, None]
