"""Projecting map-frame points into an equirectangular panorama (DESIGN.md section 2)."""

from __future__ import annotations

import math

import numba
import numpy as np

from sysnav.types import HeldImage, Pose


def project_to_panorama(points: np.ndarray, camera: Pose, width: int, height: int,
                        columns: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row, column and range of each point as seen from the camera pose.

    Column u has azimuth ``pi - 2 pi (u + 0.5) / W`` relative to the heading, row v elevation
    ``pi / 2 - pi (v + 0.5) / H``; this is the inverse of the camera model. With ``columns``
    (one flag a panorama column), only points that may fall in a flagged column get a row and
    column (the others get -1): the arc functions, most of a projection's cost, run only for
    them, on the same values, so those rows and columns are the whole projection's.
    """
    rel = np.asarray(points, dtype=np.float64) - np.array([camera.x, camera.y, camera.z])
    x, y, z = rel[:, 0], rel[:, 1], rel[:, 2]
    # The same sum of squares, in the same order, as a norm over the rows; three times faster.
    rng = np.sqrt(x * x + y * y + z * z)
    if columns is None:
        v, u = _angles(rel, rng, camera.yaw, width, height)
        return v, u, rng
    v = np.full(len(rel), -1, dtype=np.int64)
    u = np.full(len(rel), -1, dtype=np.int64)
    if not np.any(columns):
        return v, u, rng
    near = np.flatnonzero(_near_columns(rel, camera.yaw, _widen(columns)))
    v[near], u[near] = _angles(rel[near], rng[near], camera.yaw, width, height)
    return v, u, rng


def _angles(rel: np.ndarray, rng: np.ndarray, yaw: float, width: int, height: int
            ) -> tuple[np.ndarray, np.ndarray]:
    x, y, z = rel[:, 0], rel[:, 1], rel[:, 2]
    az = np.arctan2(y, x) - yaw
    el = np.arcsin(np.clip(z / np.maximum(rng, 1e-9), -1.0, 1.0))
    u = np.floor(np.mod(math.pi - az, 2 * math.pi) / (2 * math.pi) * width).astype(np.int64)
    v = np.floor((math.pi / 2 - el) / math.pi * height).astype(np.int64)
    return np.clip(v, 0, height - 1), np.clip(u, 0, width - 1)


def _widen(columns: np.ndarray) -> np.ndarray:
    """The flagged columns and their neighbours, round the seam."""
    c = np.asarray(columns, dtype=bool)
    return c | np.roll(c, 1) | np.roll(c, -1)


@numba.njit(cache=True)
def _near_columns(rel: np.ndarray, yaw: float, columns: np.ndarray) -> np.ndarray:
    """Whether each point's column, from an azimuth within 1e-5 rad of the true one (a
    polynomial arctangent), is flagged: with ``columns`` widened by one, no point whose true
    column is flagged is missed (a column spans 6e-3 rad at 1024)."""
    width = columns.shape[0]
    out = np.empty(rel.shape[0], np.bool_)
    for i in range(rel.shape[0]):
        x, y = rel[i, 0], rel[i, 1]
        ax, ay = abs(x), abs(y)
        hi = max(ax, ay)
        a = min(ax, ay) / hi if hi > 0 else 0.0
        s = a * a
        t = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a
        if ay > ax:
            t = 0.5 * math.pi - t
        if x < 0:
            t = math.pi - t
        if y < 0:
            t = -t
        f = ((math.pi - (t - yaw)) / (2 * math.pi)) % 1.0
        out[i] = columns[int(f * width) % width]
    return out


def pixel_rays(v: np.ndarray, u: np.ndarray, camera: Pose, width: int, height: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """World azimuth and elevation of pixel rows ``v`` and columns ``u`` (the camera model
    that ``project_to_panorama`` inverts)."""
    az = math.pi - 2 * math.pi * (np.asarray(u, float) + 0.5) / width + camera.yaw
    el = math.pi / 2 - math.pi * (np.asarray(v, float) + 0.5) / height
    return az, el


def panorama_points(depth: np.ndarray, camera: Pose, stride: int = 4, upper_only: bool = True
                    ) -> np.ndarray:
    """Map-frame points (N x 3) of every ``stride``-th pixel of a range-depth panorama
    (0 = no hit), from the upper half only when ``upper_only``: that is where the camera
    sees what the upside-down LiDAR cannot, the walls above its 7-degree ceiling."""
    h, w = depth.shape
    rows = np.arange(stride // 2, h // 2 if upper_only else h, stride)
    cols = np.arange(stride // 2, w, stride)
    v, u = np.meshgrid(rows, cols, indexing="ij")
    d = depth[v, u]
    hit = d > 0
    az, el = pixel_rays(v[hit], u[hit], camera, w, h)
    r = d[hit].astype(np.float64)
    flat = r * np.cos(el)
    return np.stack([camera.x + flat * np.cos(az), camera.y + flat * np.sin(az),
                     camera.z + r * np.sin(el)], axis=1)


def working_image(rgb: np.ndarray, depth: np.ndarray | None, width: int
                  ) -> tuple[np.ndarray, np.ndarray | None, HeldImage | None]:
    """A camera's panorama at the working width the map and the fusion take, and the image
    itself as the full one a detector may look into (``None`` when it is no larger). RGB is
    area-averaged, as a camera's own downscaling is; depth is sampled at each working pixel's
    centre, since averaging ranges across an edge makes a surface nobody saw."""
    h, w = rgb.shape[:2]
    if w <= width:
        return rgb, depth, None
    from PIL import Image

    small = np.asarray(Image.fromarray(np.ascontiguousarray(rgb[..., :3])).resize(
        (width, width // 2), Image.Resampling.BOX))
    if depth is not None:
        rows = ((np.arange(width // 2) + 0.5) * h / (width // 2)).astype(np.int64)
        cols = ((np.arange(width) + 0.5) * w / width).astype(np.int64)
        depth = depth[np.ix_(rows, cols)]
    return small, depth, HeldImage(rgb)
