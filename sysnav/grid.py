"""One ``GridSpec`` maps world x/y to grid row/column everywhere (DESIGN.md section 2).

Row index grows with y and column index with x, so ``grid[row, col]`` drawn with
``origin="lower"`` is the map as seen from above. Callers never do index arithmetic themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class GridSpec:
    origin_x: float
    origin_y: float
    resolution: float
    rows: int
    cols: int

    @staticmethod
    def covering(xmin: float, ymin: float, xmax: float, ymax: float, resolution: float = 0.1,
                 margin: float = 0.0) -> "GridSpec":
        """The smallest grid at ``resolution`` covering the box plus ``margin`` on every side."""
        ox, oy = xmin - margin, ymin - margin
        cols = int(np.ceil((xmax + margin - ox) / resolution))
        rows = int(np.ceil((ymax + margin - oy) / resolution))
        return GridSpec(ox, oy, resolution, max(rows, 1), max(cols, 1))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    def to_index(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of each world point (N x 2, or 2); may fall outside the grid."""
        xy = np.asarray(xy, dtype=float)
        col = np.floor((xy[..., 0] - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin_y) / self.resolution).astype(np.int64)
        return row, col

    def contains(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        return (row >= 0) & (row < self.rows) & (col >= 0) & (col < self.cols)

    def to_world(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """World x/y of cell centres (N x 2)."""
        x = self.origin_x + (np.asarray(col, dtype=float) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row, dtype=float) + 0.5) * self.resolution
        return np.stack([x, y], axis=-1)

    def unique_flat(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """``np.unique(row * cols + col)`` for cells inside the grid, marked in the window
        they span instead of sorted: the same sorted indices for a fraction of the time when
        many cells repeat (rays marched through a small disc)."""
        row, col = np.asarray(row, dtype=np.int64), np.asarray(col, dtype=np.int64)
        if not row.size:
            return np.zeros(0, dtype=np.int64)
        r0, c0 = int(row.min()), int(col.min())
        h, w = int(row.max()) - r0 + 1, int(col.max()) - c0 + 1
        mark = np.zeros(h * w, dtype=bool)
        mark[(row - r0) * w + (col - c0)] = True
        local = np.flatnonzero(mark)
        rr, cc = np.divmod(local, w)
        return (rr + r0) * self.cols + (cc + c0)


def clear_of(occupied: np.ndarray, rows: np.ndarray, cols: np.ndarray, resolution: float,
             reach: float) -> np.ndarray:
    """Whether each cell (``rows``, ``cols``) is more than ``reach`` metres from every
    occupied cell: ``distance_transform_edt(~occupied)[rows, cols] * resolution > reach``,
    with the same float arithmetic, looked up only round the cells asked about rather than
    over a whole building's map for a few hundred frontier cells."""
    if not occupied.any():
        from scipy import ndimage

        return ndimage.distance_transform_edt(~occupied)[rows, cols] * resolution > reach
    k = int(reach / resolution) + 1
    dr, dc = np.mgrid[-k:k + 1, -k:k + 1]
    near = np.sqrt((dr * dr + dc * dc).astype(np.float64)) * resolution <= reach
    clear = np.ones(len(rows), dtype=bool)
    for r, c in zip(dr[near], dc[near]):
        rr, cc = rows + r, cols + c
        inside = (rr >= 0) & (rr < occupied.shape[0]) & (cc >= 0) & (cc < occupied.shape[1])
        hit = np.zeros(len(rows), dtype=bool)
        hit[inside] = occupied[rr[inside], cc[inside]]
        clear &= ~hit
    return clear


def beside(mask: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Whether each cell (``rows``, ``cols``) has a ``mask`` cell among its eight neighbours
    or is one: ``binary_dilation(mask, np.ones((3, 3)))[rows, cols]``, looked up for the
    cells asked about rather than dilating the whole window."""
    padded = np.pad(mask, 1)
    out = np.zeros(len(rows), dtype=bool)
    for dr in range(3):
        for dc in range(3):
            out |= padded[rows + dr, cols + dc]
    return out


def distance_transform(mask: np.ndarray) -> np.ndarray:
    """``scipy.ndimage.distance_transform_edt(mask)`` (cells, no sampling), bit for bit: the
    square root of the same integer squared distances, three to six times as fast on a
    map-sized grid. A mask with no False cell goes to scipy, whose answer there is its own."""
    mask = np.asarray(mask, dtype=bool)
    if mask.size == 0 or mask.all():
        from scipy import ndimage

        return ndimage.distance_transform_edt(mask)
    return np.sqrt(_squared_distances(mask))


@numba.njit(cache=True)
def _squared_distances(mask: np.ndarray) -> np.ndarray:
    """Squared distance of each True cell to the nearest False one, exact integers in
    float64: each column's 1-D distances, then each row's lower envelope of parabolas
    (Felzenszwalb and Huttenlocher)."""
    h, w = mask.shape
    inf = 1e300
    f = np.empty((h, w))
    # columns: 1-D distance to the nearest zero, squared
    for c in range(w):
        last = -1
        for r in range(h):
            if not mask[r, c]:
                last = r
                f[r, c] = 0.0
            elif last >= 0:
                f[r, c] = float((r - last) * (r - last))
            else:
                f[r, c] = inf
        last = -1
        for r in range(h - 1, -1, -1):
            if not mask[r, c]:
                last = r
            elif last >= 0:
                d2 = float((last - r) * (last - r))
                if d2 < f[r, c]:
                    f[r, c] = d2
    out = np.empty((h, w))
    v = np.empty(w, np.int64)
    z = np.empty(w + 1)
    g = np.empty(w)
    for r in range(h):
        for c in range(w):
            g[c] = f[r, c]
        k = -1
        for q in range(w):
            if g[q] >= inf:
                continue
            if k < 0:
                k = 0
                v[0] = q
                z[0] = -inf
                z[1] = inf
                continue
            while True:
                p = v[k]
                s = ((g[q] + q * q) - (g[p] + p * p)) / (2.0 * (q - p))
                if s <= z[k]:
                    k -= 1
                    if k < 0:
                        break
                else:
                    break
            k += 1
            v[k] = q
            z[k] = s if k > 0 else -inf
            z[k + 1] = inf
        # Some column holds a False cell (an all-True mask went to scipy), so every row has
        # a finite entry and an envelope.
        j = 0
        for c in range(w):
            while z[j + 1] < c:
                j += 1
            p = v[j]
            out[r, c] = (c - p) * (c - p) + g[p]
    return out
