"""Room segmentation from the robot's map (paper Sec. IV-A, after Hydra and HOV-SG).

Walls are told from furniture by their points: cells whose points reach high (``top``, which
the panorama's depth raises to the wall's full height where the upside-down LiDAR sees only
its foot), or occupied cells in long straight runs (a morphological opening with line
elements, the grid form of fitting planes to wall points) that stand taller than furniture.
Dilating the walls by more than half a door's width cuts the free space at every doorway;
each remaining connected component seeds a room, and the seeds grow back over all free space.
Where two rooms' masks meet, the boundary is a doorway: a room-room edge. Room identity is
kept as the map grows by matching each new segmentation to the previous rooms by overlap.

A room's mask is its free floor (where the robot plans); its extent is what its walls
enclose: the free floor grown, without crossing a wall, over the furniture standing on it
(a double bed and wardrobes cover a third of a real bedroom, whose free floor alone is a
fragment of the room). Outlines are traced from the extent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from shapely.geometry import Polygon
from skimage.measure import find_contours
from skimage.segmentation import watershed

from sysnav.grid import GridSpec


@dataclass(frozen=True)
class RoomConfig:
    wall_height: float = 1.3
    wall_run: float = 1.2
    run_top: float = 1.0
    door_half_width: float = 0.5
    min_room_area: float = 1.0
    min_seed_area: float = 0.75


@dataclass
class Segmentation:
    labels: np.ndarray
    doors: dict[tuple[int, int], tuple[float, float]]
    extent: np.ndarray


def wall_mask(occupied: np.ndarray, top: np.ndarray, resolution: float,
              cfg: RoomConfig) -> np.ndarray:
    """Cells that are wall: tall, or in a long straight run no lower than ``run_top``.

    A run alone is not enough: kitchen counters, beds and sofas make runs too, and walling
    them off left a furnished kitchen or bathroom too little floor to seed a room of its own,
    so its neighbour swallowed it (scene-graph tours: room recall 0.89 to 0.95, doorway
    recall 0.89 to 0.95 over 30 apartments)."""
    tall = occupied & (top >= cfg.wall_height)
    n = max(3, int(round(cfg.wall_run / resolution)))
    runs = ndimage.binary_opening(occupied, structure=np.ones((1, n), dtype=bool)) | \
        ndimage.binary_opening(occupied, structure=np.ones((n, 1), dtype=bool))
    return tall | (runs & (top >= cfg.run_top))


def segment_rooms(free: np.ndarray, occupied: np.ndarray, top: np.ndarray, grid: GridSpec,
                  cfg: RoomConfig = RoomConfig()) -> Segmentation:
    res = grid.resolution
    walls = wall_mask(occupied, top, res, cfg)
    cut = ndimage.distance_transform_edt(~walls) * res > cfg.door_half_width
    seeds, n = ndimage.label(free & cut)
    if n == 0:
        empty = np.zeros(free.shape, dtype=np.int32)
        return Segmentation(empty, {}, empty)
    sizes = ndimage.sum_labels(np.ones_like(seeds), seeds, index=np.arange(1, n + 1)) * res ** 2
    keep = np.flatnonzero(sizes >= cfg.min_seed_area) + 1
    seeds = np.where(np.isin(seeds, keep), seeds, 0)
    _, idx = ndimage.distance_transform_edt(seeds == 0, return_indices=True)
    grown = seeds[idx[0], idx[1]]
    labels = np.where(free, grown, 0).astype(np.int32)
    reach = ndimage.distance_transform_edt(seeds == 0) * res
    labels[reach > 6.0] = 0
    doors: dict[tuple[int, int], tuple[float, float]] = {}
    for axis in (0, 1):
        a = labels
        b = np.roll(labels, -1, axis=axis)
        edge = (a > 0) & (b > 0) & (a != b)
        if axis == 0:
            edge[-1, :] = False
        else:
            edge[:, -1] = False
        rr, cc = np.nonzero(edge)
        pairs = np.stack([np.minimum(a[rr, cc], b[rr, cc]), np.maximum(a[rr, cc], b[rr, cc])],
                         axis=1)
        for (p, q) in np.unique(pairs, axis=0):
            sel = (pairs[:, 0] == p) & (pairs[:, 1] == q)
            if sel.sum() < 3:
                continue
            xy = grid.to_world(rr[sel], cc[sel]).mean(axis=0)
            doors[(int(p), int(q))] = (float(xy[0]), float(xy[1]))
    return Segmentation(labels, doors, room_extent(labels, occupied & ~walls, walls))


def room_extent(labels: np.ndarray, furniture: np.ndarray, walls: np.ndarray) -> np.ndarray:
    """Each room's free floor grown over the ``furniture`` cells it touches, nearest room
    first, never across a wall or unknown space (so a bed against a wall stays in its own
    room, however near the next room's floor lies behind the wall); then over the walls
    round it, which the rooms on either side share out, so that an outline reaches the
    middle of its walls as a floor plan's does, a wardrobe taken for wall included."""
    flat = np.zeros(labels.shape, dtype=np.uint8)
    grown = watershed(flat, markers=labels, mask=(labels > 0) | furniture, connectivity=1)
    return watershed(flat, markers=grown, mask=(grown > 0) | walls,
                     connectivity=1).astype(np.int32)


def mask_polygon(mask: np.ndarray, grid: GridSpec) -> np.ndarray:
    """The outline of a room mask in the world frame (the largest part, holes dropped).

    Traced as the 0.5 iso-line of the padded mask (marching squares), which runs through
    the middle of each boundary cell edge, then simplified to within three quarters of a
    cell: a polygon of tens of vertices, not one per cell."""
    if not mask.any():
        return np.zeros((0, 2))
    padded = np.pad(mask, 1).astype(np.float32)
    best, area = None, 0.0
    for line in find_contours(padded, 0.5):
        if len(line) < 4:
            continue
        ring = Polygon(line[:, ::-1])
        if ring.is_valid and ring.area > area:
            best, area = ring, ring.area
    if best is None:
        return np.zeros((0, 2))
    rc = np.asarray(best.simplify(0.75).exterior.coords)[:-1]
    res = grid.resolution
    return np.stack([grid.origin_x + (rc[:, 0] - 0.5) * res,
                     grid.origin_y + (rc[:, 1] - 0.5) * res], axis=1)


def match_labels(previous: np.ndarray, labels: np.ndarray, min_share: float = 0.2
                 ) -> dict[int, int | None]:
    """Which previous room each new label continues (by overlap), or None for a new room.

    ``previous`` holds the previous rooms as labels 1..P on the same cells as ``labels``.
    A previous room keeps its identity for the new label that covers most of it; a label
    claimed by no previous room is new, and so is one that covers less than ``min_share`` of
    the room it overlaps most. The overlaps of all pairs come from one histogram."""
    n_new = int(labels.max()) + 1
    n_old = int(previous.max()) + 1
    pairs = np.bincount((previous.astype(np.int64) * n_new + labels).ravel(),
                        minlength=n_old * n_new).reshape(n_old, n_new)
    old_size = pairs.sum(axis=1)
    new_ids = [int(k) for k in np.flatnonzero(pairs[:, 1:].sum(axis=0)) + 1]
    scores = []
    for j in range(1, n_old):
        for k in np.flatnonzero(pairs[j, 1:]) + 1:
            scores.append((pairs[j, k] / max(int(old_size[j]), 1), int(k), j))
    out: dict[int, int | None] = {}
    taken: set[int] = set()
    for frac, k, j in sorted(scores, reverse=True):
        if k in out or j in taken or frac < min_share:
            continue
        out[k] = j
        taken.add(j)
    for k in new_ids:
        out.setdefault(k, None)
    return out
