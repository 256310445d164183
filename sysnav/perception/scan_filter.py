"""Range denoising of a registered LiDAR scan, for the local obstacle check.

A LiDAR's noise lies along each beam (the Mid-360: about 2 cm, one sigma), and the local
planner asks "how near is the nearest point?", the minimum over the hundreds of points a wall
beside the robot returns. That minimum sits about three sigmas in front of the surface: gaps
read 12 to 14 cm narrower than they are, and a 0.8 m gap that a 0.6 m robot clears by 10 cm
reads closed (autonomy apartments 706 and 730, exploration apartment 3003).

The fix works in the sensor's own terms. A beam's direction is exact and only its range is
noisy, so each point's range is replaced by the median range of the beams around it (within
``rho`` radians) that hit the same surface (ranges within ``gate``). The median, unlike a
mean, keeps a depth edge where it is: at a door jamb's edge the beams that pass the jamb and
hit the far wall are gated out, and the jamb keeps its corner. A thin obstacle, a table leg,
is its own surface and stays. The lower median of an even count is taken, the nearer one.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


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
    k = min(k, len(pts))
    # Chord length on the unit sphere stands in for the angle: equal to 0.1% at 0.05 rad.
    d, i = cKDTree(u).query(u, k=k, distance_upper_bound=rho)
    d, i = d.reshape(len(u), -1), i.reshape(len(u), -1)
    ok = np.isfinite(d)
    near = r[np.where(ok, i, 0)]
    ok &= np.abs(near - r[:, None]) < gate
    near = np.sort(np.where(ok, near, np.inf), axis=1)
    median = np.take_along_axis(near, ((ok.sum(axis=1) - 1) // 2)[:, None], axis=1)[:, 0]
    return np.asarray(origin, dtype=np.float64) + u * median[:, None]
