"""Room segmentation from the robot's map (paper Sec. IV-A, after Hydra and HOV-SG).

Walls are told from furniture by their points: cells whose points reach high (``top``, which
the panorama's depth raises to the wall's full height where the upside-down LiDAR sees only
its foot), or occupied cells in long straight runs (a morphological opening with line
elements, the grid form of fitting planes to wall points) that stand taller than furniture.
Where two pieces of wall in one line end free, facing each other across an opening, the
line a floor plan would draw between them counts as wall too (a kitchen open to the living
room), unless walls run on behind it (corridors meeting at a corner stay one) or the floor
behind it is not seen yet (``open_plan_lines``). Dilating the walls by
more than half a door's width cuts the free space at every doorway; each remaining
connected component seeds a room, as may (``hallway_seeds``) a long strip
of floor down a hallway too narrow to keep any floor that far from its walls, and the seeds
grow back over all free space.
Where two rooms' masks meet, the boundary is a doorway: a room-room edge. Room identity is
kept as the map grows by matching each new segmentation to the previous rooms by overlap.
A narrow, long room onto three rooms or more is a passage (``is_passage``): a corridor or a
hallway, walked through rather than searched.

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
from skimage.draw import polygon as draw_polygon
from skimage.measure import find_contours
from skimage.morphology import skeletonize
from skimage.segmentation import watershed

from sysnav.grid import GridSpec, distance_transform


@dataclass(frozen=True)
class RoomConfig:
    wall_height: float = 1.3
    wall_run: float = 1.2
    run_top: float = 1.0
    door_half_width: float = 0.5
    min_room_area: float = 1.0
    min_seed_area: float = 0.75
    # ``None``: on in homes, off elsewhere (``SysNavConfig.for_vocabulary``); they find a
    # home's open kitchens and hallways but cost search in buildings (README, "Open plans
    # and narrow hallways"). ``None`` reads as off here.
    open_plan_lines: bool | None = None
    hallway_seeds: bool | None = None
    hall_half_width: float = 0.35
    min_hall_length: float = 2.0
    max_opening: float = 4.5
    stub_length: float = 0.3
    corridor_depth: float = 8.0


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
    if cfg.open_plan_lines:
        walls = walls | opening_lines(walls, free, occupied, res, cfg)
    clearance = distance_transform(~walls) * res
    seeds, n = ndimage.label(free & (clearance > cfg.door_half_width))
    if n:
        sizes = ndimage.sum_labels(np.ones_like(seeds), seeds,
                                   index=np.arange(1, n + 1)) * res ** 2
        keep = np.flatnonzero(sizes >= cfg.min_seed_area) + 1
        seeds = np.where(np.isin(seeds, keep), seeds, 0)
    if cfg.hallway_seeds:
        seeds = _add_hall_seeds(seeds, free, occupied & ~walls, clearance, res, cfg)
    if not seeds.any():
        empty = np.zeros(free.shape, dtype=np.int32)
        return Segmentation(empty, {}, empty)
    _, idx = ndimage.distance_transform_edt(seeds == 0, return_indices=True)
    grown = seeds[idx[0], idx[1]]
    labels = np.where(free, grown, 0).astype(np.int32)
    reach = distance_transform(seeds == 0) * res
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
    extent = room_extent(labels, occupied & ~walls, walls, ~free & ~occupied)
    return Segmentation(labels, doors, extent)


def opening_lines(walls: np.ndarray, free: np.ndarray, occupied: np.ndarray, res: float,
                  cfg: RoomConfig) -> np.ndarray:
    """The wall line a floor plan draws across an opening: between two pieces of wall in
    one line whose facing ends stand free (floor on both sides, no wall running across), up
    to ``max_opening`` apart over known floor, most of it free (a plant may stand in it).
    A kitchen open to the living room is told from it by such a line; a wall ending in a
    corner or a T-junction (the walls between rooms along a corridor) has no free end, and
    an opening with a corridor, or floor not seen yet, behind it (``_channel``) gets no line,
    so corridors are not cut up."""
    return _opening_lines_along(walls, free, occupied, res, cfg) | \
        _opening_lines_along(walls.T, free.T, occupied.T, res, cfg).T


def _opening_lines_along(walls: np.ndarray, free: np.ndarray, occupied: np.ndarray,
                         res: float, cfg: RoomConfig) -> np.ndarray:
    """``opening_lines`` for lines running along axis 0, every column at once."""
    rows, cols = walls.shape
    side = max(2, int(round(cfg.stub_length / res)))
    if rows < 2 * side + 2 or cols < 2 * side + 1:
        return np.zeros(walls.shape, dtype=bool)
    padded = np.pad(walls, ((0, 0), (side, side)))
    # A free end: no wall ``side`` cells to either side of the end, across the line.
    open_across = ~padded[:, :-2 * side] & ~padded[:, 2 * side:]
    idx = np.broadcast_to(np.arange(rows)[:, None], walls.shape)
    # Each wall cell's run of wall up to it (``run``) and from it on (``back``).
    run = idx - np.maximum.accumulate(np.where(walls, -1, idx), axis=0)
    back = np.minimum.accumulate(np.where(walls, rows, idx)[::-1], axis=0)[::-1] - idx
    nxt = np.minimum.accumulate(np.where(walls, idx, rows)[::-1], axis=0)[::-1]
    er, ec = np.nonzero(walls[:-1] & ~walls[1:])
    b = nxt[er + 1, ec]
    ok = b < rows
    er, ec, b = er[ok], ec[ok], b[ok]
    gap = b - er - 1
    ok = (gap <= int(cfg.max_opening / res)) & (run[er, ec] >= side) & (back[b, ec] >= side) \
        & open_across[er, ec] & open_across[b, ec]
    er, ec, b, gap = er[ok], ec[ok], b[ok], gap[ok]
    # Cells of each kind above row r, per column (row 0: none).
    zero = np.zeros((1, cols), dtype=np.int32)
    n_free = np.vstack([zero, np.cumsum(free, axis=0)])
    n_known = np.vstack([zero, np.cumsum(free | occupied, axis=0)])
    n_wall = np.vstack([zero, np.cumsum(walls, axis=0)])
    # Over the gap (rows er + 1 to b - 1): all of it known floor, most of it free.
    in_free = n_free[b, ec] - n_free[er + 1, ec]
    in_known = n_known[b, ec] - n_known[er + 1, ec]
    ok = (in_known == gap) & (2 * in_free >= gap)
    er, ec, b = er[ok], ec[ok], b[ok]
    ok = ~(_channel(n_wall, n_known, er, b, ec, 1, side, res, cfg) |
           _channel(n_wall, n_known, er, b, ec, -1, side, res, cfg))
    mark = np.zeros((rows + 1, cols), dtype=np.int32)
    np.add.at(mark, (er[ok] + 1, ec[ok]), 1)
    np.add.at(mark, (b[ok], ec[ok]), -1)
    return np.cumsum(mark[:-1], axis=0) > 0


def _channel(n_wall: np.ndarray, n_known: np.ndarray, er: np.ndarray, b: np.ndarray,
             ec: np.ndarray, step: int, side: int, res: float, cfg: RoomConfig) -> np.ndarray:
    """Whether, on the ``step`` side of each gap (rows ``er`` + 1 to ``b`` - 1 of column
    ``ec``), a channel as wide as the gap runs on for most of ``corridor_depth``: a corridor
    (a ring's corridors meeting at a corner), where a kitchen's walls stop at its back wall.
    A column is channel where walls stand at both ends of the gap, or where the floor across
    it is not seen yet (on a half-mapped map a corridor's walls are not seen either, and a
    line drawn then parts the corridor); the channel ends at the first wall across it.
    ``n_wall[r, c]`` and ``n_known[r, c]``: wall and seen cells above row ``r``."""
    depth = int(cfg.corridor_depth / res)
    if len(er) == 0 or depth == 0:
        return np.zeros(len(er), dtype=bool)
    rows, cols = n_wall.shape[0] - 1, n_wall.shape[1]
    cc = ec[:, None] + step * np.arange(1, depth + 1)[None, :]
    inside = (cc >= 0) & (cc < cols)
    cc = np.clip(cc, 0, cols - 1)

    def count(n: np.ndarray, r0: np.ndarray, r1: np.ndarray) -> np.ndarray:
        r0 = np.clip(r0, 0, rows)[:, None]
        r1 = np.clip(r1, 0, rows)[:, None]
        return n[r1, cc] - n[r0, cc]

    gap = (b - er - 1)[:, None]
    both = (count(n_wall, er - side - 1, er + 1) > 0) & (count(n_wall, b, b + side + 2) > 0)
    unseen = 2 * (gap - count(n_known, er + 1, b)) >= gap
    closed = np.maximum.accumulate(2 * count(n_wall, er + 1, b) >= gap, axis=1)
    return ((both | unseen) & inside & ~closed).mean(axis=1) >= 0.6


def _add_hall_seeds(seeds: np.ndarray, free: np.ndarray, furniture: np.ndarray,
                    clearance: np.ndarray, res: float, cfg: RoomConfig) -> np.ndarray:
    """Seeds for hallways too narrow to hold floor farther than half a door's width from
    their walls (1.1 to 1.3 m wide): the floor with ``hall_half_width`` of clearance that
    neither a room's seed nor its furniture standing that far from the walls reaches into,
    kept where it runs at least ``min_hall_length``. A doorway is as narrow but only a
    wall's thickness long, so it seeds nothing; the floor left between a room's furniture
    and its wall is narrow because of the furniture, not the walls, so it seeds nothing."""
    grow = cfg.door_half_width - cfg.hall_half_width + res
    body = (seeds > 0) | (furniture & (clearance > cfg.door_half_width))
    near = distance_transform(~body) * res <= grow if body.any() else \
        np.zeros(seeds.shape, dtype=bool)
    strips, n = ndimage.label(free & (clearance > cfg.hall_half_width) & ~near)
    if n == 0:
        return seeds
    out = seeds.copy()
    label = int(seeds.max())
    for k, box in enumerate(ndimage.find_objects(strips), start=1):
        length = max(box[0].stop - box[0].start, box[1].stop - box[1].start) * res
        if length < cfg.min_hall_length:
            continue
        label += 1
        out[box][strips[box] == k] = label
    return out


def room_extent(labels: np.ndarray, furniture: np.ndarray, walls: np.ndarray,
                unknown: np.ndarray) -> np.ndarray:
    """Each room's free floor grown over the ``furniture`` cells it touches, nearest room
    first, never across a wall or unknown space (so a bed against a wall stays in its own
    room, however near the next room's floor lies behind the wall); then over the walls
    round it, which the rooms on either side share out, so that an outline reaches the
    middle of its walls as a floor plan's does, a wardrobe taken for wall included; then
    over the ``unknown`` pockets the rooms enclose (the floor behind a bed or a wardrobe
    that no sensor saw)."""
    flat = np.zeros(labels.shape, dtype=np.uint8)
    grown = watershed(flat, markers=labels, mask=(labels > 0) | furniture, connectivity=1)
    extent = watershed(flat, markers=grown, mask=(grown > 0) | walls, connectivity=1)
    holes = ndimage.binary_fill_holes(extent > 0) & (extent == 0) & unknown
    if holes.any():
        extent = watershed(flat, markers=extent, mask=(extent > 0) | holes, connectivity=1)
    return extent.astype(np.int32)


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


@dataclass(frozen=True)
class PassageRule:
    """What makes a room a passage (a building's corridor, a home's hallway): no wider than
    ``max_width``, at least ``min_elongation`` times as long as wide, and opening onto at
    least ``min_doors`` other rooms. The doors keep a room seen as a strip through its one
    doorway from reading as a corridor."""

    max_width: float = 3.2
    min_elongation: float = 3.0
    min_doors: int = 3


def room_width(polygon: np.ndarray, resolution: float = 0.1) -> float:
    """The typical width of a room (its outline, K x 2 in metres, drawn at ``resolution``):
    twice the 90th percentile of the distance to the outline along its medial axis. The
    outline, not the free floor, because the floor runs narrow between furniture; a
    percentile, because the axis's branches into a room's corners run near its walls and
    where corridors meet it runs farther from them, and neither is a tenth of the axis."""
    if len(polygon) < 3:
        return 0.0
    lo = polygon.min(axis=0)
    rc = (polygon - lo) / resolution + 1.0
    shape = (int(np.ceil(rc[:, 1].max())) + 2, int(np.ceil(rc[:, 0].max())) + 2)
    inside = np.zeros(shape, dtype=bool)
    rr, cc = draw_polygon(rc[:, 1], rc[:, 0], shape)
    inside[rr, cc] = True
    axis = skeletonize(inside)
    if not axis.any():
        return 0.0
    return 2.0 * float(np.percentile(distance_transform(inside)[axis], 90)) * \
        resolution


def is_passage(polygon: np.ndarray, doors: int, rule: PassageRule = PassageRule()) -> bool:
    """Whether a room (its outline, K x 2, and how many rooms it opens onto) is a passage
    (``PassageRule``): walked through on the way to rooms, and seen whole while walking it,
    not a room to search viewpoint by viewpoint."""
    if doors < rule.min_doors or len(polygon) < 3:
        return False
    width = room_width(polygon)
    return 0.0 < width <= rule.max_width and \
        Polygon(polygon).area >= rule.min_elongation * width ** 2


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
