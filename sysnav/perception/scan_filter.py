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
    ``rho``, itself included; of beams equally far at the k-th distance, the first in cell
    order) whose range is within ``gate`` of its own."""
    n = u.shape[0]
    inv = 1.0 / rho
    # Cells are offset by two along each axis, so that every neighbour's key, and the key
    # before it, is a valid index.
    side = int(np.floor(2.0 * inv)) + 4
    key = np.empty(n, np.int64)
    start = np.zeros(side * side * side + 1, np.int64)
    for i in range(n):
        c0 = int(np.floor((u[i, 0] + 1.0) * inv)) + 2
        c1 = int(np.floor((u[i, 1] + 1.0) * inv)) + 2
        c2 = int(np.floor((u[i, 2] + 1.0) * inv)) + 2
        key[i] = (c0 * side + c1) * side + c2
        start[key[i] + 1] += 1
    for c in range(side * side * side):
        start[c + 1] += start[c]
    # A counting sort in place (a copy of ``start`` costs more than the rest of the set-up):
    # afterwards ``end[c]`` is where cell c's members end, ``end[c - 1]`` where they start.
    # Coordinates apart (one array each), so that the distance loops vectorise.
    end = start
    sx, sy, sz, sr = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    perm = np.empty(n, np.int64)
    for i in range(n):
        j = end[key[i]]
        end[key[i]] += 1
        sx[j], sy[j], sz[j], sr[j] = u[i, 0], u[i, 1], u[i, 2], r[i]
        perm[j] = i
    bound = rho * rho
    out = np.empty(n)
    bx, by, bz, br = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    dd, near_d, near_r = np.empty(n), np.empty(n), np.empty(n)
    rest, vals = np.empty(n), np.empty(n)
    j0 = 0
    while j0 < n:
        # The beams of one cell share their candidates: those of the 27 cells round it (the
        # three cells along z are consecutive keys, so one run of members each).
        c = key[perm[j0]]
        j1 = end[c]
        cz, cy, cx = c % side, (c // side) % side, c // (side * side)
        nb = 0
        for dx in range(-1, 2):
            for dy in range(-1, 2):
                base = ((cx + dx) * side + cy + dy) * side + cz
                for j in range(end[base - 2], end[base + 1]):
                    bx[nb], by[nb], bz[nb], br[nb] = sx[j], sy[j], sz[j], sr[j]
                    nb += 1
        for q in range(j0, j1):
            ux, uy, uz, rq = sx[q], sy[q], sz[q], sr[q]
            for t in range(nb):
                ex, ey, ez = ux - bx[t], uy - by[t], uz - bz[t]
                dd[t] = ex * ex + ey * ey + ez * ez
            m = 0
            for t in range(nb):
                near_d[m], near_r[m] = dd[t], br[t]
                m += dd[t] < bound
            # The k-th distance, by taking the farthest off until k are left (there are
            # rarely more than a few too many).
            dk = np.inf
            if m > k:
                for t in range(m):
                    rest[t] = near_d[t]
                left = m
                while left > k:
                    top = 0
                    for t in range(1, left):
                        if rest[t] > rest[top]:
                            top = t
                    rest[top] = rest[left - 1]
                    left -= 1
                dk = rest[0]
                for t in range(1, k):
                    dk = max(dk, rest[t])
            below = 0
            for t in range(m):
                below += near_d[t] < dk
            ties = k - below
            cnt = 0
            for t in range(m):
                d, rv = near_d[t], near_r[t]
                take = d < dk
                if not take and d == dk and ties > 0:
                    take = True
                    ties -= 1
                vals[cnt] = rv
                cnt += take and abs(rv - rq) < gate
            # The lower median: the largest value with at most ``target`` values below it.
            target = (cnt - 1) // 2
            med = -np.inf
            for a in range(cnt):
                va = vals[a]
                lt = 0
                for b in range(cnt):
                    lt += vals[b] < va
                if lt <= target and va > med:
                    med = va
            out[perm[q]] = med
        j0 = j1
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
