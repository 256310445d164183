"""Camera rendering over a world of upright boxes, one image column at a time.

Every solid in a world mesh is a box turned about the vertical only (floor and ceiling slabs,
wall pieces, objects), and a camera that neither rolls nor pitches sees each image column in
one vertical plane through its centre: the equirectangular panorama's columns are azimuths,
the pinhole's columns are too. So the horizontal ray of a column crosses the same boxes, at
the same horizontal distances, for every row; only the ray's climb per metre (its slope)
differs from row to row. The renderer finds each column's crossings once (a 2-D slab test per
box), sorts them by entry, and resolves each pixel against the sorted list with the row's
slope, stopping at the first crossing that starts beyond the nearest hit so far.

A general-purpose ray caster (Embree) casts every one of a panorama's half million rays
through the 3-D hierarchy; this costs a fraction of that per pixel and gives the same surface,
distance and triangle (``tests/test_columns.py`` compares the two), so the simulator renders
cameras here and keeps Embree for the rays that have no shared column (the LiDAR's pattern,
line-of-sight checks).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sysnav.sim.mesh import WorldMesh

_BOTTOM, _TOP, _YMINUS, _XPLUS, _YPLUS, _XMINUS = range(6)


@numba.njit(cache=True, inline="always")
def _triangle(box: int, face: int, a: float, b: float, z: float) -> int:
    """The mesh triangle (``mesh.box_triangles`` order) holding a hit on ``face`` of ``box``,
    from the hit's local coordinates scaled to [-1, 1] (``a`` along x, ``b`` along y, ``z``
    up): each face is two triangles split along one diagonal."""
    if face == _BOTTOM:
        first = a > b
    elif face == _TOP:
        first = a > b
    elif face == _YMINUS:
        first = a > z
    elif face == _XPLUS:
        first = b > z
    elif face == _YPLUS:
        first = -a > z
    else:
        first = -b > z
    return 12 * box + 2 * face + (0 if first else 1)


@numba.njit(cache=True, inline="always")
def _slab(pos: float, step: float, half: float, face_minus: int, face_plus: int
          ) -> tuple[bool, float, float, int, int]:
    """Where a line ``pos + step * s`` is between -``half`` and ``half`` (entry, exit and the
    faces crossed there); ``False`` when it never is."""
    if step == 0.0:
        return abs(pos) <= half, -np.inf, np.inf, -1, -1
    t1, t2 = (-half - pos) / step, (half - pos) / step
    if t1 < t2:
        return True, t1, t2, face_minus, face_plus
    return True, t2, t1, face_plus, face_minus


@numba.njit(cache=True, inline="always")
def _cross(ox: float, oy: float, dx: float, dy: float, centre: np.ndarray, half: np.ndarray,
           cos_yaw: np.ndarray, sin_yaw: np.ndarray, b: int
           ) -> tuple[bool, float, float, int, int]:
    """Where the horizontal ray from (``ox``, ``oy``) along the unit (``dx``, ``dy``) is
    inside box ``b``'s footprint: entry and exit distances and the side faces crossed there
    (``False`` when it never is, or only behind the origin)."""
    rx, ry = ox - centre[b, 0], oy - centre[b, 1]
    c, s = cos_yaw[b], sin_yaw[b]
    lx, ly = c * rx + s * ry, -s * rx + c * ry
    ldx, ldy = c * dx + s * dy, -s * dx + c * dy
    ok, lo, hi, face_lo, face_hi = _slab(lx, ldx, half[b, 0], _XMINUS, _XPLUS)
    if not ok:
        return False, 0.0, 0.0, -1, -1
    ok, ylo, yhi, fylo, fyhi = _slab(ly, ldy, half[b, 1], _YMINUS, _YPLUS)
    if not ok:
        return False, 0.0, 0.0, -1, -1
    if ylo > lo:
        lo, face_lo = ylo, fylo
    if yhi < hi:
        hi, face_hi = yhi, fyhi
    if hi <= lo or hi <= 0.0:
        return False, 0.0, 0.0, -1, -1
    return True, lo, hi, face_lo, face_hi


@numba.njit(cache=True, inline="always")
def _enter(lo: float, hi: float, f_in: int, f_out: int, zb: float, zt: float, oz: float,
           m: float) -> tuple[float, int]:
    """Where a ray climbing ``m`` per horizontal metre from height ``oz`` first meets a box
    it crosses between horizontal distances ``lo`` and ``hi`` (faces ``f_in``, ``f_out``),
    spanning ``zb`` to ``zt``: the distance and face, or face -1 for none."""
    if lo >= 0.0:
        z = oz + m * lo
        if zb <= z <= zt:
            hit, face = lo, f_in
        elif z > zt and m < 0.0:
            hit, face = (zt - oz) / m, _TOP
        elif z < zb and m > 0.0:
            hit, face = (zb - oz) / m, _BOTTOM
        else:
            return 0.0, -1
    elif oz > zt:
        if m >= 0.0:
            return 0.0, -1
        hit, face = (zt - oz) / m, _TOP
    elif oz < zb:
        if m <= 0.0:
            return 0.0, -1
        hit, face = (zb - oz) / m, _BOTTOM
    else:
        # The origin inside the box: the first surface is on the way out.
        hit, face = hi, f_out
        if m > 0.0 and (zt - oz) / m < hit:
            hit, face = (zt - oz) / m, _TOP
        elif m < 0.0 and (zb - oz) / m < hit:
            hit, face = (zb - oz) / m, _BOTTOM
    if hit > hi:
        return 0.0, -1
    return hit, face


@numba.njit(cache=True)
def _render(origin: np.ndarray, angle: np.ndarray, row_slope: np.ndarray,
            col_scale: np.ndarray, centre: np.ndarray, half: np.ndarray, cos_yaw: np.ndarray,
            sin_yaw: np.ndarray, full_height: np.ndarray, dist: np.ndarray,
            tri: np.ndarray) -> None:
    """Fill ``dist`` (range along each pixel's unit ray, 0 for none) and ``tri`` (mesh
    triangle, -1 for none) for pixel (v, u), whose ray has azimuth ``angle[u]`` and climbs
    ``row_slope[v] * col_scale[u]`` metres per horizontal metre."""
    ox, oy, oz = origin[0], origin[1], origin[2]
    n_box = centre.shape[0]
    h, w = dist.shape
    s_in = np.empty(n_box)
    s_out = np.empty(n_box)
    f_in = np.empty(n_box, np.int64)
    f_out = np.empty(n_box, np.int64)
    order = np.empty(n_box, np.int64)
    for u in range(w):
        dx, dy = math.cos(angle[u]), math.sin(angle[u])
        n = 0
        for b in range(n_box):
            ok, lo, hi, face_lo, face_hi = _cross(ox, oy, dx, dy, centre, half, cos_yaw,
                                                  sin_yaw, b)
            if not ok:
                continue
            s_in[b], s_out[b], f_in[b], f_out[b] = lo, hi, face_lo, face_hi
            # Insertion by entry (clamped at the camera): the lists are short and nearly
            # sorted.
            key = max(lo, 0.0)
            p = n
            while p > 0 and max(s_in[order[p - 1]], 0.0) > key:
                order[p] = order[p - 1]
                p -= 1
            order[p] = b
            n += 1
        # Nothing beyond the first box that spans floor to ceiling is visible.
        for k in range(n):
            b = order[k]
            if full_height[b] and s_in[b] >= 0.0:
                n = k + 1
                break
        for v in range(h):
            m = row_slope[v] * col_scale[u]
            best = np.inf
            best_tri = -1
            for k in range(n):
                b = order[k]
                lo, hi = s_in[b], s_out[b]
                if max(lo, 0.0) >= best:
                    break
                hit, face = _enter(lo, hi, f_in[b], f_out[b], centre[b, 2] - half[b, 2],
                                   centre[b, 2] + half[b, 2], oz, m)
                if face < 0:
                    continue
                if hit >= best:
                    continue
                best = hit
                px, py = ox + dx * hit - centre[b, 0], oy + dy * hit - centre[b, 1]
                c, s = cos_yaw[b], sin_yaw[b]
                a = (c * px + s * py) / half[b, 0]
                bb = (-s * px + c * py) / half[b, 1]
                zz = (oz + m * hit - centre[b, 2]) / half[b, 2]
                best_tri = _triangle(b, face, a, bb, zz)
            if best_tri >= 0:
                dist[v, u] = best * math.sqrt(1.0 + m * m)
                tri[v, u] = best_tri
            else:
                dist[v, u] = 0.0
                tri[v, u] = -1


class ColumnRenderer:
    """Renders a camera whose image columns are vertical planes through its centre.

    ``azimuth`` (W) is each column's direction in the camera frame (radians, left of
    forward), and pixel (v, u) climbs ``row_slope[v] * col_scale[u]`` per horizontal metre.
    """

    def __init__(self, mesh: WorldMesh, azimuth: np.ndarray, row_slope: np.ndarray,
                 col_scale: np.ndarray) -> None:
        self.mesh = mesh
        self.azimuth = np.ascontiguousarray(azimuth, dtype=np.float64)
        self.row_slope = np.ascontiguousarray(row_slope, dtype=np.float64)
        self.col_scale = np.ascontiguousarray(col_scale, dtype=np.float64)
        boxes = mesh.boxes
        self._centre = np.ascontiguousarray(boxes.centers, dtype=np.float64)
        self._half = np.ascontiguousarray(boxes.sizes, dtype=np.float64) / 2
        self._cos = np.cos(boxes.yaws)
        self._sin = np.sin(boxes.yaws)
        lo, hi = self._centre[:, 2] - self._half[:, 2], self._centre[:, 2] + self._half[:, 2]
        self._full = (lo <= 0.0) & (hi >= mesh.wall_height)

    def render(self, position: np.ndarray, yaw: float, rows: np.ndarray | None = None,
               cols: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Range along each pixel's ray (H x W, 0 where nothing is hit) and the triangle hit
        (-1 for none); with ``rows`` and ``cols`` (indices), only those pixels' block: a
        crop costs its own pixels, not the image's."""
        azimuth, col_scale, row_slope = self.azimuth, self.col_scale, self.row_slope
        if cols is not None:
            azimuth, col_scale = azimuth[cols], col_scale[cols]
        if rows is not None:
            row_slope = row_slope[rows]
        h, w = len(row_slope), len(azimuth)
        dist = np.empty((h, w), dtype=np.float64)
        tri = np.empty((h, w), dtype=np.int64)
        _render(np.asarray(position, dtype=np.float64), azimuth + yaw,
                np.ascontiguousarray(row_slope), np.ascontiguousarray(col_scale), self._centre,
                self._half, self._cos, self._sin, self._full, dist, tri)
        return dist, tri
