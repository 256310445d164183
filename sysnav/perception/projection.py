"""Projecting map-frame points into an equirectangular panorama (DESIGN.md section 2)."""

from __future__ import annotations

import math

import numpy as np

from sysnav.types import HeldImage, Pose


def project_to_panorama(points: np.ndarray, camera: Pose, width: int, height: int
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row, column and range of each point as seen from the camera pose.

    Column u has azimuth ``pi - 2 pi (u + 0.5) / W`` relative to the heading, row v elevation
    ``pi / 2 - pi (v + 0.5) / H``; this is the inverse of the camera model.
    """
    rel = np.asarray(points, dtype=np.float64) - np.array([camera.x, camera.y, camera.z])
    x, y, z = rel[:, 0], rel[:, 1], rel[:, 2]
    # The same sum of squares, in the same order, as a norm over the rows; three times faster.
    rng = np.sqrt(x * x + y * y + z * z)
    az = np.arctan2(y, x) - camera.yaw
    el = np.arcsin(np.clip(z / np.maximum(rng, 1e-9), -1.0, 1.0))
    u = np.floor(np.mod(math.pi - az, 2 * math.pi) / (2 * math.pi) * width).astype(np.int64)
    v = np.floor((math.pi / 2 - el) / math.pi * height).astype(np.int64)
    return np.clip(v, 0, height - 1), np.clip(u, 0, width - 1), rng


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
