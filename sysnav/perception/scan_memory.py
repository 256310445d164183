"""``BlindMemory``: the obstacle points a LiDAR saw and can no longer see.

A LiDAR mounted high (the humanoid's, at 1.2 m) looks over anything low that comes near: a
0.45 m coffee table is under every beam nearer than 0.59 m. A robot that closes in on one
loses it from the scan just when it matters. The
occupancy map remembers it, but only in 5 cm cells: a cell's centre lets the body brush the
table, the cell's nearest point read it 9 cm nearer than it is and closed a gap the robot
fits through.

So the memory keeps the scan's own (range-denoised) points instead, as precise as the sensor:
every step it adds the latest points that the next move could take under the beams and
keeps, of what it held, only the points that now lie under the lowest beam (below
``lidar_z - d * tan(lidar_down)`` at horizontal distance ``d``). A point the scan could see
now is dropped, whether the scan hits it again (then the fresh return stands for it) or not
(then it has moved away), so the memory holds no stale obstacles where the sensor can look.
Points are thinned to one per ``voxel`` so that a robot standing still does not pile up
copies.

A robot switched on next to a coffee table never sees the part of it already under the beams
(its near corner can be nearer than anything the first scan returns).
What the first scan does show is where the lowest beam cuts the table's top: a point at the
edge of what a beam can reach at its height, with nothing above it, as a wall's face has.
The surface may go on toward the robot, so the first scan's cut points are carried inward
along their bearing (``shadow``), by up to ``depth``: carried all the way to the body's edge
they boxed the humanoid in, and it turned in place until declared stuck. Moving off shows
what is there: a shadow point the beams can reach again is dropped like any other.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from sysnav.embodiments import Embodiment
from sysnav.types import Pose


class BlindMemory:
    def __init__(self, body: Embodiment, travel: float = 0.3, voxel: float = 0.02,
                 jump: float = 1.0, cut: float = 0.04, face: float = 0.05,
                 face_rise: float = 0.08, depth: float = 0.15) -> None:
        """``travel``: more than the robot moves between two scans; only fresh points that
        would be under the beams after such a move are kept (the rest the next scan sees
        again), which keeps the memory to a few hundred points. ``jump``: a pose moved
        further than this between updates (a reset, a relocalisation) clears the memory,
        whose points were registered in a frame that no longer holds. A first-scan point
        within ``cut`` of the lowest beam's reach at its height is a cut point unless
        another point stands ``face_rise`` above it within ``face`` (a vertical face); its
        shadow runs ``depth`` toward the robot."""
        self.body = body
        self.travel = travel
        self.voxel = voxel
        self.jump = jump
        self.cut = cut
        self.face = face
        self.face_rise = face_rise
        self.depth = depth
        self.clear()

    def clear(self) -> None:
        self._points = np.zeros((0, 3))
        self._blind = np.zeros((0, 3))
        self._last: np.ndarray | None = None

    def _beam(self, points: np.ndarray, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """Each point's horizontal distance from the robot and the lowest beam's height there."""
        d = np.hypot(points[:, 0] - pose.x, points[:, 1] - pose.y)
        return d, pose.z + self.body.lidar_height - d * math.tan(self.body.lidar_down)

    def hidden(self, points: np.ndarray, pose: Pose) -> np.ndarray:
        """Which ``points`` lie under every beam of a LiDAR at ``pose``."""
        return points[:, 2] < self._beam(points, pose)[1]

    def shadow(self, points: np.ndarray, pose: Pose) -> np.ndarray:
        """The cut points of a first scan carried up to ``depth`` inward (not into the body),
        one every ``voxel`` along their bearing, at their height."""
        if not len(points):
            return np.zeros((0, 3))
        d, beam = self._beam(points, pose)
        reach = np.tan(self.body.lidar_down) * self.cut
        cut = (points[:, 2] <= beam + reach) & (d > self.body.radius)
        if not cut.any():
            return np.zeros((0, 3))
        idx = np.flatnonzero(cut)
        k = min(32, len(points))
        _, nb = cKDTree(points[:, :2]).query(points[idx, :2], k=k,
                                             distance_upper_bound=self.face)
        nb = nb.reshape(len(idx), -1)
        z_nb = np.where(nb < len(points), points[np.minimum(nb, len(points) - 1), 2], -np.inf)
        above = (z_nb > points[idx, 2, None] + self.face_rise).any(axis=1)
        idx = idx[~above]
        if not len(idx):
            return np.zeros((0, 3))
        start = self.body.radius + self.voxel
        steps = np.arange(start, float(d[idx].max()), self.voxel)
        frac = steps[None, :] / d[idx, None]
        keep = (frac < 1.0) & (steps[None, :] >= d[idx, None] - self.depth)
        here = np.array([pose.x, pose.y])
        xy = here + (points[idx, None, :2] - here) * frac[..., None]
        z = np.broadcast_to(points[idx, None, 2], frac.shape)
        return np.column_stack([xy[keep], z[keep]])

    def update(self, points: np.ndarray, pose: Pose) -> None:
        """Take in the latest scan's obstacle points (N x 3, world frame, denoised)."""
        here = np.array([pose.x, pose.y])
        if self._last is not None and np.linalg.norm(here - self._last) > self.jump:
            self.clear()
        fresh = self._last is None
        self._last = here
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        beam = self._beam(pts, pose)[1]
        soon = pts[pts[:, 2] < beam + self.travel * math.tan(self.body.lidar_down)]
        if fresh:
            self._blind = self.shadow(pts, pose)
        else:
            self._blind = self._points[self.hidden(self._points, pose)]
        merged = np.vstack([soon, self._blind])
        if len(merged):
            k = np.floor(merged / self.voxel).astype(np.int64) + (1 << 20)
            key = (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]
            _, first = np.unique(key, return_index=True)
            merged = merged[np.sort(first)]
        self._points = merged

    def blind_points(self) -> np.ndarray:
        """The remembered points the latest scan could not see (M x 3)."""
        return self._blind
