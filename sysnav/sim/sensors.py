"""Ray-cast sensors: a Mid-360-like LiDAR, an equirectangular 360 degree camera, a pinhole RGB-D.

Ray directions are precomputed in the sensor frame; each capture rotates them by the yaw and
casts one batch. Pixel angles follow DESIGN.md section 2: column u has azimuth
``pi - 2 pi (u + 0.5) / W`` (centre column forward, growing to the left), row v has elevation
``pi / 2 - pi (v + 0.5) / H``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from sysnav.sim.columns import ColumnRenderer
from sysnav.sim.mesh import WorldMesh
from sysnav.sim.raycast import RayCaster

@dataclass(frozen=True)
class LidarSpec:
    """Livox Mid-360: 360 degrees around, -7 to 52 degrees up, non-repetitive pattern."""

    points: int = 20000
    min_elevation: float = math.radians(-7.0)
    max_elevation: float = math.radians(52.0)
    min_range: float = 0.1
    max_range: float = 40.0
    range_noise: float = 0.02


@dataclass(frozen=True)
class PanoramaSpec:
    """The working image (``width`` x ``height``), which the map and the fusion take, and the
    camera's own resolution (``full_width``, 0 for the same), at which the detector looks
    through crops (``sysnav.types.FullImage``): rendering only what the detector reads keeps
    a 4K camera as cheap to simulate as the working image."""

    width: int = 1024
    height: int = 512
    full_width: int = 0

    def __post_init__(self) -> None:
        if self.width != 2 * self.height:
            raise ValueError(f"an equirectangular panorama needs width = 2 x height, got "
                             f"{self.width}x{self.height}")
        if self.full_width and (self.full_width % 2 or self.full_width < self.width):
            raise ValueError(f"a camera's full width must be even and at least the working "
                             f"width {self.width}, got {self.full_width}")

    @property
    def full(self) -> "PanoramaSpec | None":
        """The camera's own image, where it is larger than the working one."""
        if self.full_width <= self.width:
            return None
        return PanoramaSpec(self.full_width, self.full_width // 2)


# 360 degree cameras by name. The paper's robots carry a Ricoh Theta Z1, which streams
# 3840x1920 (its live view, what a robot uses) and takes 6720x3360 stills.
CAMERAS: dict[str, PanoramaSpec] = {
    "theta-z1": PanoramaSpec(1024, 512, 3840),
    "theta-z1-still": PanoramaSpec(1024, 512, 6720),
    "sim-1k": PanoramaSpec(1024, 512),
}
DEFAULT_CAMERA = "theta-z1"


def camera(name: str) -> PanoramaSpec:
    if name not in CAMERAS:
        raise ValueError(f"unknown camera {name!r}; choose one of {', '.join(CAMERAS)}")
    return CAMERAS[name]


@dataclass(frozen=True)
class PinholeSpec:
    """The Habitat ObjectNav camera."""

    width: int = 640
    height: int = 480
    hfov: float = math.radians(79.0)
    min_depth: float = 0.5
    max_depth: float = 5.0


def _rotate_z(v: np.ndarray, yaw: float) -> np.ndarray:
    """Directions (N x 3, float32) rotated by ``yaw`` about z: one small matrix product."""
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]], dtype=np.float32)
    return v @ rot


def panorama_angles(spec: PanoramaSpec) -> tuple[np.ndarray, np.ndarray]:
    """Azimuth of each column and elevation of each row (DESIGN.md section 2)."""
    u = np.arange(spec.width)
    v = np.arange(spec.height)
    phi = math.pi - 2 * math.pi * (u + 0.5) / spec.width
    theta = math.pi / 2 - math.pi * (v + 0.5) / spec.height
    return phi, theta


def panorama_pixel(spec: PanoramaSpec, azimuth: np.ndarray, elevation: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of directions given in the camera frame (the inverse of the above)."""
    az = np.mod(math.pi - np.asarray(azimuth), 2 * math.pi)
    u = np.clip(np.floor(az / (2 * math.pi) * spec.width), 0, spec.width - 1).astype(np.int64)
    v = np.clip(np.floor((math.pi / 2 - np.asarray(elevation)) / math.pi * spec.height), 0,
                spec.height - 1).astype(np.int64)
    return v, u


def _unit(az: np.ndarray, el: np.ndarray) -> np.ndarray:
    ce = np.cos(el)
    return np.stack([ce * np.cos(az), ce * np.sin(az), np.sin(el)], axis=-1)


@functools.lru_cache(maxsize=8)
def _pattern_bank(spec: LidarSpec, inverted: bool) -> tuple[np.ndarray, ...]:
    """The cycle of shifted scan patterns, made once a process for each LiDAR (an
    evaluation worker builds a simulator an episode), read-only since every simulator
    shares them."""
    bank = tuple(_pattern(spec, inverted, k) for k in range(Lidar.PATTERNS))
    for dirs in bank:
        dirs.flags.writeable = False
    return bank


def _pattern(s: LidarSpec, inverted: bool, scan: int) -> np.ndarray:
    k = np.arange(s.points)
    shift = (scan * 0.7548776662466927) % 1.0
    az = 2 * math.pi * ((k * 0.6180339887498949 + shift) % 1.0)
    lo, hi = math.sin(s.min_elevation), math.sin(s.max_elevation)
    el = np.arcsin(lo + (hi - lo) * (((k + 0.5) / s.points + shift * 0.37) % 1.0))
    if inverted:
        el = -el
    return _unit(az, el).astype(np.float32)


@numba.njit(cache=True)
def _hit_points(position: np.ndarray, dirs: np.ndarray, dist: np.ndarray, noise: np.ndarray
                ) -> np.ndarray:
    """``position + dirs * (dist + noise)`` for the beams that hit (``dist > 0``, in order),
    in float32 as numpy's masked form computes it, without its gathered copies."""
    out = np.empty((noise.shape[0], 3), np.float32)
    j = 0
    for i in range(dist.shape[0]):
        if dist[i] > 0:
            r = dist[i] + noise[j]
            for a in range(3):
                out[j, a] = position[a] + dirs[i, a] * r
            j += 1
    return out


class Lidar:
    """A registered scan per call: hit points in the world frame, with range noise.

    The Mid-360 pattern never repeats; here each scan draws fresh directions from a rotating
    low-discrepancy sequence, so successive scans fill in different gaps.
    """

    def __init__(self, caster: RayCaster, spec: LidarSpec = LidarSpec(),
                 inverted: bool = False) -> None:
        self.caster = caster
        self.spec = spec
        self.inverted = inverted
        self._bank = _pattern_bank(spec, inverted)
        self._scan = 0

    PATTERNS = 32

    def directions(self) -> np.ndarray:
        """The next scan's directions in the sensor frame (a cycle of shifted patterns)."""
        dirs = self._bank[self._scan % self.PATTERNS]
        self._scan += 1
        return dirs

    def scan(self, position: np.ndarray, yaw: float, rng: np.random.Generator) -> np.ndarray:
        dirs = _rotate_z(self.directions(), yaw)
        dist = self.caster.distances(position, dirs, max_range=self.spec.max_range,
                                     min_range=self.spec.min_range)
        keep = dist > 0
        noise = rng.standard_normal(int(keep.sum()), dtype=np.float32) * \
            np.float32(self.spec.range_noise)
        return _hit_points(np.asarray(position, dtype=np.float32), dirs, dist, noise)


def shade(mesh: WorldMesh, triangle: np.ndarray) -> np.ndarray:
    """Flat colours with fixed Lambert shading per triangle: colours stay nameable, and the
    cost per pixel is one table lookup."""
    packed = np.take(mesh.lit_rgba, triangle)
    return packed.view(np.uint8).reshape(*triangle.shape, 4)[..., :3]


class PanoramaCamera:
    """An equirectangular camera: RGB, range depth (0 = no hit) and the instance channel at
    the working resolution, and the camera's full image behind it, rendered crop by crop."""

    def __init__(self, mesh: WorldMesh, spec: PanoramaSpec = PanoramaSpec()) -> None:
        self.mesh = mesh
        self.spec = spec
        phi, theta = panorama_angles(spec)
        self._renderer = ColumnRenderer(mesh, phi, np.tan(theta), np.ones(spec.width))
        self._full: ColumnRenderer | None = None
        if spec.full is not None:
            phi, theta = panorama_angles(spec.full)
            self._full = ColumnRenderer(mesh, phi, np.tan(theta), np.ones(spec.full.width))

    def capture(self, position: np.ndarray, yaw: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        dist, tri = self._renderer.render(position, yaw)
        return shade(self.mesh, tri), dist.astype(np.float32), self.mesh.triangle_tag[tri]

    def full_image(self, position: np.ndarray, yaw: float) -> "RenderedImage | None":
        """The full image seen from this pose, rendered only where it is read."""
        if self._full is None or self.spec.full is None:
            return None
        return RenderedImage(self.mesh, self._full, self.spec.full,
                             np.asarray(position, dtype=float).copy(), yaw)


@dataclass
class RenderedImage:
    """``sysnav.types.FullImage`` in the simulator: each crop is rendered when asked for."""

    mesh: WorldMesh
    renderer: ColumnRenderer
    spec: PanoramaSpec
    position: np.ndarray
    yaw: float

    @property
    def width(self) -> int:
        return self.spec.width

    @property
    def height(self) -> int:
        return self.spec.height

    def crop(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        _, tri = self.renderer.render(self.position, self.yaw, np.asarray(rows),
                                      np.asarray(cols))
        return shade(self.mesh, tri), self.mesh.triangle_tag[tri]


class PinholeCamera:
    """A pinhole RGB-D camera looking along the heading; depth is along the optical axis."""

    def __init__(self, mesh: WorldMesh, spec: PinholeSpec = PinholeSpec()) -> None:
        self.mesh = mesh
        self.spec = spec
        f = (spec.width / 2) / math.tan(spec.hfov / 2)
        u = np.arange(spec.width) + 0.5 - spec.width / 2
        v = np.arange(spec.height) + 0.5 - spec.height / 2
        # Column u looks along (f, -u) and row v climbs -v per sqrt(f^2 + u^2) across.
        across = np.hypot(f, u)
        self._renderer = ColumnRenderer(mesh, np.arctan2(-u, f), -v, 1.0 / across)
        self._axial = f / np.sqrt(across[None, :] ** 2 + v[:, None] ** 2)

    def capture(self, position: np.ndarray, yaw: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.spec
        dist, tri = self._renderer.render(position, yaw)
        tag = self.mesh.triangle_tag[tri]
        depth = dist * self._axial
        valid = (tag >= 0) & (depth >= s.min_depth) & (depth <= s.max_depth)
        return shade(self.mesh, tri), np.where(valid, depth, 0.0).astype(np.float32), tag
