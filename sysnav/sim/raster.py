"""Rasterising world geometry onto a ``GridSpec``: polygons to boolean masks.

Vectorised through ``shapely.contains_xy`` over the cell centres inside each polygon's bounding
window, so that cost scales with the area drawn and not with the whole grid.
"""

from __future__ import annotations


import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from sysnav.grid import GridSpec


def polygon_window(grid: GridSpec, geom: BaseGeometry) -> tuple[slice, slice] | None:
    """The row and column slices of the cells whose centres may fall inside ``geom``."""
    xmin, ymin, xmax, ymax = geom.bounds
    r0, c0 = grid.to_index(np.array([xmin, ymin]))
    r1, c1 = grid.to_index(np.array([xmax, ymax]))
    r0, c0 = max(int(r0), 0), max(int(c0), 0)
    r1, c1 = min(int(r1) + 1, grid.rows - 1), min(int(c1) + 1, grid.cols - 1)
    if r0 > r1 or c0 > c1:
        return None
    return slice(r0, r1 + 1), slice(c0, c1 + 1)


def draw(mask: np.ndarray, grid: GridSpec, geom: BaseGeometry, value: bool = True,
         pad: float = 0.0) -> None:
    """Set the cells of ``mask`` whose centres lie in ``geom`` (grown by ``pad``) to ``value``."""
    if pad:
        geom = geom.buffer(pad, join_style="mitre")
    if geom.is_empty:
        return
    win = polygon_window(grid, geom)
    if win is None:
        return
    rs, cs = win
    xs = grid.origin_x + (np.arange(cs.start, cs.stop) + 0.5) * grid.resolution
    ys = grid.origin_y + (np.arange(rs.start, rs.stop) + 0.5) * grid.resolution
    gx, gy = np.meshgrid(xs, ys)
    inside = shapely.contains_xy(geom, gx, gy)
    if value:
        mask[rs, cs] |= inside
    else:
        mask[rs, cs] &= ~inside
