"""Occupancy and terrain maps from registered scans, grown as the robot explores.

Occupancy is a log-odds grid. Cells holding points in the obstacle band (``band_low`` to the
robot's height above the ground) gain occupied evidence; cells gain free evidence from floor
returns, from the low part of beams (where a beam runs below ``band_low`` it would have hit any
obstacle there) and from the robot's own footprint. A beam passing high over a cell says
nothing about a coffee table beneath it, so the high part of a beam carves nothing; the rest
stays unknown. Points below the band feed the terrain layer: ground height
and the height of low steps per cell, from which each embodiment reads what it can cross. A
cell's step is the second-highest of its scans' highest low returns: one outlying floor return
would otherwise be a step forever (a phantom step that holds a wheeled robot in a gap),
while a real step is seen again by the next scan. The
highest point seen per cell (``top``) tells walls from furniture for room segmentation.
The grid grows in whole chunks when the robot sees past its edge, so one map serves an
apartment or a 2,000 m2 building.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numba
import numpy as np

from sysnav.embodiments import Embodiment
from sysnav.grid import GridSpec


@dataclass(frozen=True)
class MapConfig:
    resolution: float = 0.05
    band_low: float = 0.3
    band_high: float | None = None
    floor_tolerance: float = 0.06
    carve_rays: int = 2000
    carve_range: float = 8.0
    hit: float = 0.9
    miss: float = 0.35
    clamp: float = 4.0
    height_cap: float = 2.0
    occupied_threshold: float = 1.5
    free_threshold: float = -0.6
    initial_size: float = 40.0
    grow_margin: float = 10.0

    @staticmethod
    def for_body(body: Embodiment, **kw) -> "MapConfig":
        return MapConfig(band_high=body.height, **kw)

    def resolved(self, body: Embodiment) -> "MapConfig":
        """This config with the obstacle band's top at the robot's height unless set
        (``band_high: None``): what the robot can hit is what it must map."""
        return self if self.band_high is not None else replace(self, band_high=body.height)


@numba.njit(cache=True)
def _carve_cells(vec: np.ndarray, origin: np.ndarray, stop: np.ndarray, ts: np.ndarray,
                 length: np.ndarray, ground_limit: np.ndarray, origin_x: float,
                 origin_y: float, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """The grid row and column of every sample along the beams (``vec`` from ``origin``, at
    distances ``ts`` along their ground track) before ``stop`` and no higher than
    ``ground_limit[1]`` above ``ground_limit[0]``: the low part of each beam, which clears the
    cells it crosses. Each beam is walked only to its own end; a sample's x/y is the
    whole-table form's float32, its cell ``GridSpec.to_index``'s, bit for bit."""
    n, m = vec.shape[0], ts.shape[0]
    rows = np.empty(n * m, np.int64)
    cols = np.empty(n * m, np.int64)
    k = 0
    for i in range(n):
        for j in range(m):
            if not ts[j] < stop[i]:
                break
            frac = ts[j] / length[i]
            if origin[2] + vec[i, 2] * frac - ground_limit[0] <= ground_limit[1]:
                x = np.float64(origin[0] + vec[i, 0] * frac)
                y = np.float64(origin[1] + vec[i, 1] * frac)
                cols[k] = np.int64(np.floor((x - origin_x) / resolution))
                rows[k] = np.int64(np.floor((y - origin_y) / resolution))
                k += 1
    return rows[:k], cols[:k]


@numba.njit(cache=True)
def _raise(top: np.ndarray, rows: np.ndarray, cols: np.ndarray, heights: np.ndarray) -> None:
    """``np.maximum.at(top, (rows, cols), heights)``: the maximum taken in the heights'
    precision and stored in the map's float32, as the ufunc does, without its slow path."""
    for i in range(rows.shape[0]):
        r, c = rows[i], cols[i]
        if heights[i] > top[r, c]:
            top[r, c] = heights[i]


@numba.njit(cache=True)
def _fold_steps(step: np.ndarray, peak: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                heights: np.ndarray) -> None:
    """Per cell the scan's highest low return (from 0, in float32), then ``step`` raised to
    it, no higher than the cell's highest return before, and ``peak`` to the higher of the
    two: a step is what two scans agree on. The cells' maxima are gathered in a scratch
    window over the points' cells, not sorted out by ``np.unique``."""
    r0, c0 = rows.min(), cols.min()
    h, w = rows.max() - r0 + 1, cols.max() - c0 + 1
    scan = np.full((h, w), -1.0, np.float32)
    for i in range(rows.shape[0]):
        a, b = rows[i] - r0, cols[i] - c0
        if scan[a, b] < 0:
            scan[a, b] = 0.0
        if heights[i] > scan[a, b]:
            scan[a, b] = heights[i]
    for a in range(h):
        for b in range(w):
            m = scan[a, b]
            if m < 0:
                continue
            r, c = a + r0, b + c0
            p = peak[r, c]
            step[r, c] = max(step[r, c], min(p, m))
            peak[r, c] = max(p, m)


class OccupancyMap:
    def __init__(self, config: MapConfig = MapConfig(band_high=1.0), seed: int = 0) -> None:
        if config.band_high is None:
            raise ValueError("MapConfig.band_high unset: resolve it for the body first "
                             "(MapConfig.resolved)")
        self.config = config
        self.grid: GridSpec | None = None
        self.logodds = np.zeros((0, 0), dtype=np.float32)
        self.ground = np.zeros((0, 0), dtype=np.float32)
        self.step = np.zeros((0, 0), dtype=np.float32)
        self.step_peak = np.zeros((0, 0), dtype=np.float32)
        self.top = np.zeros((0, 0), dtype=np.float32)
        self.rng = np.random.default_rng(seed)
        self.version = 0

    def _alloc(self, grid: GridSpec) -> None:
        old, self.grid = self.grid, grid
        lo = np.zeros(grid.shape, dtype=np.float32)
        gr = np.full(grid.shape, np.nan, dtype=np.float32)
        st = np.zeros(grid.shape, dtype=np.float32)
        pk = np.zeros(grid.shape, dtype=np.float32)
        tp = np.zeros(grid.shape, dtype=np.float32)
        if old is not None:
            r0 = int(round((old.origin_y - grid.origin_y) / grid.resolution))
            c0 = int(round((old.origin_x - grid.origin_x) / grid.resolution))
            sl = (slice(r0, r0 + old.rows), slice(c0, c0 + old.cols))
            lo[sl], gr[sl], st[sl], tp[sl] = self.logodds, self.ground, self.step, self.top
            pk[sl] = self.step_peak
        self.logodds, self.ground, self.step, self.top = lo, gr, st, tp
        self.step_peak = pk

    def _ensure(self, xy_min: np.ndarray, xy_max: np.ndarray) -> None:
        c = self.config
        if self.grid is None:
            centre = (xy_min + xy_max) / 2
            half = c.initial_size / 2
            ox = np.floor((centre[0] - half) / c.resolution) * c.resolution
            oy = np.floor((centre[1] - half) / c.resolution) * c.resolution
            n = int(round(c.initial_size / c.resolution))
            self._alloc(GridSpec(float(ox), float(oy), c.resolution, n, n))
        g = self.grid
        xmax = g.origin_x + g.cols * g.resolution
        ymax = g.origin_y + g.rows * g.resolution
        if xy_min[0] >= g.origin_x and xy_min[1] >= g.origin_y and xy_max[0] < xmax and \
                xy_max[1] < ymax:
            return
        m = c.grow_margin
        nx0 = min(g.origin_x, np.floor((xy_min[0] - m) / c.resolution) * c.resolution)
        ny0 = min(g.origin_y, np.floor((xy_min[1] - m) / c.resolution) * c.resolution)
        nx1 = max(xmax, xy_max[0] + m)
        ny1 = max(ymax, xy_max[1] + m)
        self._alloc(GridSpec(float(nx0), float(ny0), c.resolution,
                             int(np.ceil((ny1 - ny0) / c.resolution)),
                             int(np.ceil((nx1 - nx0) / c.resolution))))

    def update(self, points: np.ndarray, origin: np.ndarray, ground_z: float = 0.0,
               footprint_radius: float = 0.0) -> None:
        """Fold one registered scan (N x 3, map frame) taken from ``origin`` into the map;
        the disc of ``footprint_radius`` under the robot is known free."""
        c = self.config
        pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        origin = np.asarray(origin, dtype=np.float32)
        dx, dy = pts[:, 0] - origin[0], pts[:, 1] - origin[1]
        pts = pts[np.sqrt(dx * dx + dy * dy) <= c.carve_range + 2.0]
        if len(pts) == 0:
            if self.grid is None:
                # A first view can be empty (a depth camera facing a wall nearer than its
                # minimum range); the map starts anyway, so that what reads it has a grid.
                self._ensure(origin[:2], origin[:2])
            return
        xs, ys = pts[:, 0], pts[:, 1]
        self._ensure(np.minimum([xs.min(), ys.min()], origin[:2]),
                     np.maximum([xs.max(), ys.max()], origin[:2]))
        g = self.grid
        rel_z = pts[:, 2] - ground_z
        band = (rel_z >= c.band_low) & (rel_z <= c.band_high)
        floor = np.abs(rel_z) <= c.floor_tolerance
        low = (rel_z > c.floor_tolerance) & (rel_z < c.band_low)
        # Every point's cell once; the floor, band, high and low subsets take theirs from it.
        pr, pc = g.to_index(pts[:, :2])
        k = min(c.carve_rays, len(pts))
        pick = self.rng.choice(len(pts), size=k, replace=False) if k < len(pts) else \
            np.arange(len(pts))
        vec = pts[pick] - origin
        length = np.linalg.norm(vec[:, :2], axis=1)
        stop = np.minimum(length - 1.5 * c.resolution, c.carve_range)
        ts = np.arange(0.0, c.carve_range, c.resolution * 0.8, dtype=np.float32)
        # The heights are compared in the precision numpy would use for a float32 array
        # against this ground height (float32 for a Python float, float64 for a numpy one).
        kind = (np.zeros(1, dtype=np.float32) - ground_z).dtype
        limit = np.array([ground_z, c.band_low + 0.1], dtype=kind)
        r, cc = _carve_cells(vec, origin, stop, ts, np.maximum(length, 1e-6), limit,
                             g.origin_x, g.origin_y, g.resolution)
        fr, fc = pr[floor], pc[floor]
        rr = cc2 = np.zeros(0, dtype=np.int64)
        if footprint_radius > 0:
            n = int(np.ceil(footprint_radius / g.resolution))
            r0, c0 = g.to_index(origin[:2])
            dr, dc = np.mgrid[-n:n + 1, -n:n + 1]
            disc = (dr ** 2 + dc ** 2) * g.resolution ** 2 <= footprint_radius ** 2
            rr, cc2 = r0 + dr[disc], c0 + dc[disc]
            inside = g.contains(rr, cc2)
            rr, cc2 = rr[inside], cc2[inside]
        hr, hc = pr[band], pc[band]
        # Only the window the scan touches is read and written: a building's map is millions
        # of cells, one scan's reach a few hundred thousand.
        rows = np.concatenate([r, fr, rr, hr])
        cols = np.concatenate([cc, fc, cc2, hc])
        if len(rows):
            wr, wc = int(rows.min()), int(cols.min())
            win = (slice(wr, int(rows.max()) + 1), slice(wc, int(cols.max()) + 1))
            shape = (win[0].stop - wr, win[1].stop - wc)
            free = np.zeros(shape, dtype=bool)
            free[r - wr, cc - wc] = True
            free[fr - wr, fc - wc] = True
            free[rr - wr, cc2 - wc] = True
            hit = np.zeros(shape, dtype=bool)
            hit[hr - wr, hc - wc] = True
            lo = self.logodds[win]
            lo[free & ~hit] -= c.miss
            lo[hit] += c.hit
            np.clip(lo, -c.clamp, c.clamp, out=lo)
        if floor.any():
            z = pts[floor, 2]
            cur = self.ground[fr, fc]
            self.ground[fr, fc] = np.where(np.isnan(cur), z, np.minimum(cur, z))
        # Capped as the camera's heights are: a scan that reaches the ceiling (a depth camera
        # looking up, a LiDAR mounted upright) would make every cell under it a wall.
        high = (rel_z > c.band_low) & (rel_z <= c.height_cap)
        if high.any():
            _raise(self.top, pr[high], pc[high], rel_z[high])
        if low.any():
            _fold_steps(self.step, self.step_peak, pr[low], pc[low], rel_z[low])
        self.version += 1

    def update_heights(self, points: np.ndarray, ground_z: float = 0.0) -> None:
        """Raise ``top`` where camera depth points stand above the obstacle band.

        The LiDAR is carried upside down and sees no higher than 7 degrees up, so from a
        few metres a wall reads no taller than a cabinet; the panorama's depth sees the wall
        up to the ceiling. Only heights up to ``height_cap`` (door height, below any
        ceiling) count: a ray that reaches the ceiling over a sofa would make it a wall.
        Only ``top`` changes; occupancy stays the LiDAR's."""
        g = self.grid
        if g is None or len(points) == 0:
            return
        pts = np.asarray(points, dtype=np.float32)
        rel_z = pts[:, 2] - ground_z
        keep = (rel_z > self.config.band_low) & (rel_z <= self.config.height_cap)
        r, c = g.to_index(pts[keep, :2])
        inside = g.contains(r, c)
        np.maximum.at(self.top, (r[inside], c[inside]), rel_z[keep][inside])

    def mark_contact(self, xy: np.ndarray) -> None:
        """Cells (N x 2 points) the robot ran into: blocked for every body from now on, as a
        step too high to climb (steps are never carved away). A robot whose only sensor is a
        depth camera does not see an obstacle nearer than its minimum range, nor one below
        its view; the bump is its only evidence."""
        if self.grid is None or not len(xy):
            return
        g = self.grid
        r, c = g.to_index(np.asarray(xy, dtype=float))
        ok = g.contains(r, c)
        r, c = r[ok], c[ok]
        self.step[r, c] = np.maximum(self.step[r, c], self.config.band_high)
        self.step_peak[r, c] = np.maximum(self.step_peak[r, c], self.config.band_high)
        self.version += 1

    def occupied(self, region: tuple[slice, slice] | None = None) -> np.ndarray:
        """Occupied cells, of ``region`` only when given (cheaper than slicing the whole)."""
        lo = self.logodds if region is None else self.logodds[region]
        return lo >= self.config.occupied_threshold

    def free(self, region: tuple[slice, slice] | None = None) -> np.ndarray:
        """Known-free cells, of ``region`` only when given."""
        lo = self.logodds if region is None else self.logodds[region]
        return lo <= self.config.free_threshold

    def known(self) -> np.ndarray:
        return self.occupied() | self.free()

    def blocked(self, body: Embodiment) -> np.ndarray:
        """Cells the robot cannot stand in: occupied, or a step higher than it can climb."""
        return self.occupied() | (self.step > body.step_height)

    def traversable(self, body: Embodiment) -> np.ndarray:
        """Known-free cells with no step the embodiment cannot climb."""
        return self.free() & ~(self.step > body.step_height)

    def window(self, centre: tuple[float, float], half: float
               ) -> tuple[GridSpec, tuple[slice, slice]]:
        """A rolling local window around ``centre`` (for the local planner): its grid and
        the slices into the full arrays."""
        g = self.grid
        r, c = g.to_index(np.asarray(centre, dtype=float))
        n = int(round(half / g.resolution))
        r0, c0 = max(int(r) - n, 0), max(int(c) - n, 0)
        r1, c1 = min(int(r) + n + 1, g.rows), min(int(c) + n + 1, g.cols)
        sub = GridSpec(g.origin_x + c0 * g.resolution, g.origin_y + r0 * g.resolution,
                       g.resolution, r1 - r0, c1 - c0)
        return sub, (slice(r0, r1), slice(c0, c1))
