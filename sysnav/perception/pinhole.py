"""The Habitat profile's pinhole RGB-D image in the terms the rest of perception uses.

SysNav's perception is built on a 360 degree panorama and a LiDAR scan. A Habitat agent has
neither: one 79 degree RGB-D camera. Rather than a second pipeline, each pinhole frame is
turned into what the first one takes:

- a *partial panorama*: the frame resampled onto the equirectangular grid of DESIGN.md
  section 2 at the default panorama resolution, with pixels outside the camera's field of view
  empty (depth 0, instance -1) and ``fov`` saying how wide the filled span is. Resampling at
  the panorama's own resolution keeps an object's pixel count, which the detector's
  confidence and the fusion's thresholds were tuned on, what it would be in a panorama;
- a *pseudo-scan*: the depth image back-projected to map-frame points, which the occupancy map
  and the base autonomy take as they take a LiDAR scan. It covers only what the camera faces,
  so the robot has to turn to see (the agents look round on arrival, ``look_around_turns``).

The pinhole-to-panorama pixel map depends only on the two image shapes and the field of view
(azimuths are relative to the heading), so it is computed once and each frame is one gather.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from sysnav.types import Panorama, Pose, RGBDImage


def focal_length(width: int, hfov: float) -> float:
    """Pixels: the pinhole model of ``sysnav.sim.sensors.PinholeCamera``."""
    return (width / 2) / math.tan(hfov / 2)


@lru_cache(maxsize=8)
def _panorama_lookup(height: int, width: int, hfov: float, pano_height: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Flat panorama pixels inside the camera's view, the flat pinhole pixel each one samples,
    and each one's range per unit of axial depth."""
    pano_width = 2 * pano_height
    f = focal_length(width, hfov)
    u = np.arange(pano_width)
    v = np.arange(pano_height)
    az = math.pi - 2 * math.pi * (u + 0.5) / pano_width
    el = math.pi / 2 - math.pi * (v + 0.5) / pano_height
    el_g, az_g = np.meshgrid(el, az, indexing="ij")
    fwd = np.cos(el_g) * np.cos(az_g)
    left = np.cos(el_g) * np.sin(az_g)
    up = np.sin(el_g)
    with np.errstate(divide="ignore", invalid="ignore"):
        col = np.floor(width / 2 - f * left / fwd).astype(np.int64)
        row = np.floor(height / 2 - f * up / fwd).astype(np.int64)
    inside = (fwd > 1e-6) & (col >= 0) & (col < width) & (row >= 0) & (row < height)
    pano_flat = np.flatnonzero(inside)
    src = row[inside] * width + col[inside]
    return pano_flat, src, 1.0 / fwd[inside]


def pinhole_panorama(img: RGBDImage, pano_height: int = 512) -> Panorama:
    """The frame as a partial equirectangular panorama at the camera pose; depth becomes range
    along the ray, as a panorama's is."""
    h, w = img.depth.shape
    pano_flat, src, per_depth = _panorama_lookup(h, w, float(img.hfov), pano_height)
    shape = (pano_height, 2 * pano_height)
    rgb = np.zeros(shape + (3,), dtype=np.uint8)
    rgb.reshape(-1, 3)[pano_flat] = img.rgb.reshape(-1, 3)[src]
    depth = np.zeros(shape, dtype=np.float32)
    depth.ravel()[pano_flat] = img.depth.ravel()[src] * per_depth
    instance = None
    if img.instance is not None:
        instance = np.full(shape, -1, dtype=img.instance.dtype)
        instance.ravel()[pano_flat] = img.instance.ravel()[src]
        instance.ravel()[pano_flat[depth.ravel()[pano_flat] <= 0]] = -1
    return Panorama(rgb, depth, img.pose, instance, img.image_id, fov=float(img.hfov))


def pinhole_points(img: RGBDImage, stride: int = 4) -> np.ndarray:
    """Map-frame points (N x 3, float32) of every ``stride``-th pixel with a depth reading."""
    h, w = img.depth.shape
    f = focal_length(w, img.hfov)
    rows = np.arange(stride // 2, h, stride)
    cols = np.arange(stride // 2, w, stride)
    v, u = np.meshgrid(rows, cols, indexing="ij")
    d = img.depth[v, u].astype(np.float64)
    hit = d > 0
    d, v, u = d[hit], v[hit], u[hit]
    fwd = d
    left = -(u + 0.5 - w / 2) / f * d
    up = -(v + 0.5 - h / 2) / f * d
    p: Pose = img.pose
    c, s = math.cos(p.yaw), math.sin(p.yaw)
    return np.stack([p.x + c * fwd - s * left, p.y + s * fwd + c * left, p.z + up],
                    axis=1).astype(np.float32)
