"""Filling the scene graph online: rooms from the map, viewpoints by novel coverage, objects
from the fused instances, and the edges between them.

Viewpoints (paper Sec. IV-A): the coverage region of a pose is the set of map cells within
``d_cover`` in line of sight (a 2D ray sweep over the occupancy grid); a new viewpoint node is
added when the pose's coverage adds more than ``epsilon`` square metres to the union of all
viewpoints' coverage. Panoramas are stored only at viewpoints, downscaled and JPEG-compressed.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from sysnav.grid import GridSpec
from sysnav.jpeg import encode_jpeg
from sysnav.perception.instances import ObjectInstance
from sysnav.perception.mapping import OccupancyMap
from sysnav.scene.graph import ObjectNode, RoomNode, SceneGraph, ViewpointNode
from sysnav.scene.rooms import RoomConfig, mask_polygon, match_labels, segment_rooms
from sysnav.types import Panorama, Pose


D_COVER = 3.0


@dataclass(frozen=True)
class SceneConfig:
    epsilon: float = 1.0
    novel_ratio: float = 0.5
    rays: int = 360
    image_width: int = 512
    segment_resolution: float = 0.1
    rooms: RoomConfig = RoomConfig()


def coverage_mask(occ: OccupancyMap, xy: tuple[float, float], d_cover: float, rays: int,
                  heading: float = 0.0, fov: float = 2 * math.pi) -> np.ndarray:
    """Flat indices of the map cells within ``d_cover`` in line of sight of ``xy`` (and within
    ``fov`` of ``heading``)."""
    return coverage_cells(occ.grid, occ.occupied(), xy, d_cover, rays, heading, fov)


def coverage_cells(g: GridSpec, occupied: np.ndarray, xy: tuple[float, float], d_cover: float,
                   rays: int, heading: float = 0.0, fov: float = 2 * math.pi) -> np.ndarray:
    """Flat indices of the cells of ``g`` within ``d_cover`` of ``xy`` that no occupied cell
    hides (rays marched outward; a ray stops after its first occupied cell). A camera
    narrower than a full turn (``fov``) sees the sector round ``heading`` only, with rays as
    dense as a full turn's."""
    step = g.resolution * 0.7
    ts = np.arange(0.0, d_cover, step)
    if fov >= 2 * math.pi - 1e-9:
        ang = np.linspace(-math.pi, math.pi, rays, endpoint=False)
    else:
        n = max(2, int(math.ceil(rays * fov / (2 * math.pi))))
        ang = heading + np.linspace(-fov / 2, fov / 2, n)
    x = xy[0] + np.cos(ang)[:, None] * ts[None, :]
    y = xy[1] + np.sin(ang)[:, None] * ts[None, :]
    r, c = g.to_index(np.stack([x, y], axis=-1))
    inside = g.contains(r, c)
    r, c = np.clip(r, 0, g.rows - 1), np.clip(c, 0, g.cols - 1)
    blocked = occupied[r, c] | ~inside
    blocked_before = np.maximum.accumulate(blocked, axis=1)
    first = np.roll(blocked_before, 1, axis=1)
    first[:, 0] = False
    seen = ~first & inside
    return g.unique_flat(r[seen], c[seen])


def realign(mask_idx: np.ndarray, old: GridSpec, new: GridSpec) -> np.ndarray:
    """Flat cell indices from one grid to a grown one (same resolution)."""
    r, c = np.divmod(mask_idx, old.cols)
    dr = int(round((old.origin_y - new.origin_y) / new.resolution))
    dc = int(round((old.origin_x - new.origin_x) / new.resolution))
    return (r + dr) * new.cols + (c + dc)


def _block_any(mask: np.ndarray, f: int) -> np.ndarray:
    rows, cols = mask.shape[0] // f * f, mask.shape[1] // f * f
    # One axis at a time: numpy reduces two strided axes at once several times slower.
    return mask[:rows, :cols].reshape(rows // f, f, cols // f, f).any(axis=3).any(axis=1)


def _coarsen(occ: OccupancyMap, resolution: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, GridSpec, tuple[int, int]]:
    """The known part of the map at the segmentation resolution: a coarse cell is occupied
    if any fine cell is, free if any is free and none occupied; ``top`` is the block
    maximum. Only the bounding box of known cells (plus a coarse cell) is kept: the map
    is allocated with metres of unknown margin that segmentation need not look at. Returns
    the coarse grid and the fine (row, col) of its first cell."""
    g = occ.grid
    f = max(1, int(round(resolution / g.resolution)))
    known = occ.known()
    rows_k, cols_k = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
    if len(rows_k) == 0:
        rows_k = cols_k = np.array([0])
    r0 = max(0, (rows_k[0] - f) // f * f)
    c0 = max(0, (cols_k[0] - f) // f * f)
    r1 = min(g.rows // f * f, (rows_k[-1] + 2 * f) // f * f)
    c1 = min(g.cols // f * f, (cols_k[-1] + 2 * f) // f * f)
    sl = (slice(r0, r1), slice(c0, c1))
    occupied = _block_any(occ.occupied(sl), f)
    free = _block_any(occ.free(sl), f) & ~occupied
    rows, cols = (r1 - r0) // f, (c1 - c0) // f
    top = occ.top[sl].reshape(rows, f, cols, f).max(axis=3).max(axis=1)
    coarse = GridSpec(g.origin_x + c0 * g.resolution, g.origin_y + r0 * g.resolution,
                      g.resolution * f, rows, cols)
    return free, occupied, top, coarse, (int(r0), int(c0))


def encode_panorama(rgb: np.ndarray, width: int) -> bytes:
    """JPEG, ``width`` wide, the aspect kept (a panorama's 2:1 gives ``width // 2`` rows)."""
    return encode_jpeg(rgb, (width, max(1, int(round(width * rgb.shape[0] / rgb.shape[1])))),
                       quality=80)


def _filled(panorama: Panorama) -> np.ndarray:
    """The part of the image that holds pixels: all of a panorama, the camera's view of a
    pinhole frame on the panorama grid (the VLM is shown that, not a mostly black image)."""
    if not panorama.partial:
        return panorama.rgb
    rows, cols = np.nonzero(panorama.rgb.any(axis=2) | (panorama.depth > 0))
    if not len(rows):
        return panorama.rgb
    return panorama.rgb[rows.min():rows.max() + 1, cols.min():cols.max() + 1]


def decode_image(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


class SceneGraphBuilder:
    def __init__(self, config: SceneConfig = SceneConfig(), d_cover: float = D_COVER) -> None:
        """``d_cover``: a viewpoint covers the cells within it in line of sight (the
        explorer's coverage radius, passed down so that both use one value)."""
        self.config = config
        self.d_cover = d_cover
        self.graph = SceneGraph()
        self.grid: GridSpec | None = None
        self.covered = np.zeros(0, dtype=np.int64)
        self._next_room = 0
        self._next_vp = 0
        self.new_rooms: list[str] = []
        self._room_lookup: tuple[np.ndarray, GridSpec, dict[int, str]] | None = None
        self._outlines: dict[str, tuple[tuple, np.ndarray]] = {}

    def _sync_grid(self, occ: OccupancyMap) -> None:
        if self.grid is not None and occ.grid != self.grid:
            self.covered = realign(self.covered, self.grid, occ.grid)
            for v in self.graph.viewpoints.values():
                v.coverage = realign(v.coverage, self.grid, occ.grid)
            for room in self.graph.rooms.values():
                room.mask = realign(room.mask, self.grid, occ.grid)
        self.grid = occ.grid

    def update_rooms(self, occ: OccupancyMap, t: float) -> list[str]:
        """Re-segment the map into rooms; returns ids of rooms seen for the first time."""
        self._sync_grid(occ)
        g = occ.grid
        free, occupied, top, coarse, (r0, c0) = _coarsen(occ, self.config.segment_resolution)
        seg = segment_rooms(free, occupied, top, coarse, self.config.rooms)
        f = int(round(coarse.resolution / g.resolution))
        sl = (slice(r0, r0 + coarse.rows * f), slice(c0, c0 + coarse.cols * f))
        fine = np.repeat(np.repeat(seg.labels, f, axis=0), f, axis=1) * occ.free(sl)
        old_ids = list(self.graph.rooms)
        previous = np.zeros(fine.shape, dtype=np.int32)
        for j, rid in enumerate(old_ids, start=1):
            rr, cc = np.divmod(self.graph.rooms[rid].mask, g.cols)
            rr, cc = rr - r0, cc - c0
            ok = (rr >= 0) & (rr < fine.shape[0]) & (cc >= 0) & (cc < fine.shape[1])
            previous[rr[ok], cc[ok]] = j
        match = match_labels(previous, fine)
        sizes = np.bincount(fine.ravel(), minlength=int(fine.max()) + 1)
        rooms: dict[str, RoomNode] = {}
        new: list[str] = []
        label_to_id: dict[int, str] = {}
        # Per-room work on each room's bounding box: scanning the whole map once per room
        # was most of an update in a 40-room building.
        boxes = ndimage.find_objects(seg.labels)
        extents = ndimage.find_objects(seg.extent)
        for k, j in match.items():
            area = float(sizes[k]) * g.resolution ** 2
            if area < self.config.rooms.min_room_area:
                continue
            if j is None:
                rid = f"room_{self._next_room}"
                self._next_room += 1
                node = RoomNode(rid, np.zeros(0, dtype=np.int64), np.zeros((0, 2)))
                new.append(rid)
            else:
                rid = old_ids[j - 1]
                node = self.graph.rooms[rid]
            box_r, box_c = boxes[k - 1]
            sub = (slice(box_r.start * f, box_r.stop * f), slice(box_c.start * f, box_c.stop * f))
            rr, cc = np.nonzero(fine[sub] == k)
            rr, cc = rr + sub[0].start + r0, cc + sub[1].start + c0
            node.mask = rr.astype(np.int64) * g.cols + cc
            er, ec = extents[k - 1]
            node.polygon = self._outline(rid, seg.extent[er, ec] == k, GridSpec(
                coarse.origin_x + ec.start * coarse.resolution,
                coarse.origin_y + er.start * coarse.resolution, coarse.resolution,
                er.stop - er.start, ec.stop - ec.start))
            node.area = area
            cxy = g.to_world(np.array([rr.mean()]), np.array([cc.mean()]))[0]
            node.centroid = (float(cxy[0]), float(cxy[1]))
            rooms[rid] = node
            label_to_id[k] = rid
        self.graph.mark(*(set(rooms) ^ set(old_ids)))
        self.graph.rooms = rooms
        self._outlines = {rid: v for rid, v in self._outlines.items() if rid in rooms}
        self._index_rooms(seg.labels, coarse, label_to_id)
        self.graph.room_edges = {}
        for (a, b), door in seg.doors.items():
            if a in label_to_id and b in label_to_id:
                ra, rb = sorted((label_to_id[a], label_to_id[b]))
                self.graph.room_edges[(ra, rb)] = door
        for v in self.graph.viewpoints.values():
            v.room = self.room_at(v.position[:2])
        self._assign_object_rooms()
        self._best_views(fine, (r0, c0), label_to_id)
        self.graph.t = t
        self.new_rooms = new
        return new

    def _outline(self, rid: str, mask: np.ndarray, box: GridSpec) -> np.ndarray:
        """``mask_polygon`` of a room's coarse mask, traced again only when the mask or
        where it lies has changed: in a 40-room building most rooms are the same from one
        update to the next, and tracing every outline was a third of an update."""
        key = (round(box.origin_x, 6), round(box.origin_y, 6), mask.shape, mask.tobytes())
        cached = self._outlines.get(rid)
        if cached is not None and cached[0] == key:
            return cached[1]
        polygon = mask_polygon(mask, box)
        polygon.flags.writeable = False  # shared with later updates while the room stays
        self._outlines[rid] = (key, polygon)
        return polygon

    def dense_mask(self, flat: np.ndarray, grid: GridSpec | None = None) -> np.ndarray:
        """A boolean grid mask from flat cell indices (room masks are stored sparse), on
        ``grid`` when given: the map may have grown since the rooms were segmented."""
        if grid is not None and self.grid is not None and grid != self.grid:
            flat = realign(flat, self.grid, grid)
        m = np.zeros((grid or self.grid).shape, dtype=bool)
        m.flat[flat[(flat >= 0) & (flat < m.size)]] = True
        return m

    def _index_rooms(self, labels: np.ndarray, grid: GridSpec, label_to_id: dict[int, str]
                     ) -> None:
        """Every coarse cell's nearest kept room label, computed once per segmentation, so
        that ``room_at`` is one lookup (objects stand on occupied cells, outside every mask)."""
        kept = np.isin(labels, np.fromiter(label_to_id, dtype=np.int64))
        self._room_lookup = None
        if kept.any():
            _, (ir, ic) = ndimage.distance_transform_edt(~kept, return_indices=True)
            self._room_lookup = (labels[ir, ic], grid, label_to_id)

    def room_at(self, xy) -> str | None:
        """The room whose mask holds the point, else the room with the nearest mask cell (a
        point on a wall, in a doorway or on furniture belongs to its nearest room)."""
        if self._room_lookup is None:
            return None
        nearest, grid, label_to_id = self._room_lookup
        r, c = grid.to_index(np.asarray(xy, dtype=float))
        if not grid.contains(r, c):
            return None
        return label_to_id.get(int(nearest[r, c]))

    def maybe_add_viewpoint(self, pose: Pose, panorama: Panorama | None, occ: OccupancyMap
                            ) -> ViewpointNode | None:
        """Add a viewpoint when the pose's coverage is novel enough (needs a panorama)."""
        if panorama is None or occ.grid is None:
            return None
        self._sync_grid(occ)
        cov = coverage_mask(occ, (pose.x, pose.y), self.d_cover, self.config.rays,
                            panorama.pose.yaw, panorama.fov)
        novel = np.setdiff1d(cov, self.covered, assume_unique=True)
        cell = occ.grid.resolution ** 2
        if novel.size * cell <= max(self.config.epsilon, self.config.novel_ratio * cov.size * cell):
            return None
        vid = f"vp_{self._next_vp}"
        self._next_vp += 1
        node = ViewpointNode(vid, (pose.x, pose.y, panorama.pose.z), cov,
                             self.room_at((pose.x, pose.y)),
                             encode_panorama(_filled(panorama), self.config.image_width),
                             panorama.image_id)
        self.graph.viewpoints[vid] = node
        self.graph.mark(vid)
        self.covered = np.union1d(self.covered, cov)
        return node

    def update_objects(self, instances: list[ObjectInstance]) -> None:
        """Mirror the confirmed instances as object nodes, with their room and viewpoint
        edges."""
        keep = {}
        for inst in instances:
            old = self.graph.objects.get(inst.id)
            node = ObjectNode(inst.id, inst.category, float(inst.confidence),
                              tuple(float(v) for v in inst.center),
                              tuple(float(v) for v in inst.size),
                              dict(old.attributes) if old else {}, None,
                              old.rejected if old else False)
            keep[inst.id] = node
        self.graph.mark(*(set(keep) ^ set(self.graph.objects)))
        self.graph.objects = keep
        self._assign_object_rooms()
        by_image = {v.image_id: v.id for v in self.graph.viewpoints.values()}
        edges = set()
        for inst in instances:
            for image in inst.seen_from:
                if image in by_image:
                    edges.add((by_image[image], inst.id))
        g = self.grid
        if g is not None and self.graph.objects:
            ids = list(self.graph.objects)
            r, c = g.to_index(np.array([self.graph.objects[i].center[:2] for i in ids]))
            cells = np.where(g.contains(r, c), r * g.cols + c, -1)
            for v in self.graph.viewpoints.values():
                for k in np.flatnonzero(np.isin(cells, v.coverage)):
                    edges.add((v.id, ids[k]))
        self.graph.viewpoint_objects = edges

    def _assign_object_rooms(self) -> None:
        for o in self.graph.objects.values():
            o.room = self.room_at(o.center[:2])

    def _best_views(self, labels: np.ndarray, offset: tuple[int, int],
                    label_to_id: dict[int, str]) -> None:
        """Each room's best view: the viewpoint whose coverage holds most of its cells.
        One label lookup and histogram per viewpoint, not one set intersection per room and
        viewpoint (a 40-room building has hundreds of viewpoints)."""
        g = self.grid
        vps = list(self.graph.viewpoints.values())
        n = int(labels.max()) + 1
        counts = np.zeros((max(len(vps), 1), n), dtype=np.int64)
        for i, v in enumerate(vps):
            rr, cc = np.divmod(v.coverage, g.cols)
            rr, cc = rr - offset[0], cc - offset[1]
            ok = (rr >= 0) & (rr < labels.shape[0]) & (cc >= 0) & (cc < labels.shape[1])
            counts[i] = np.bincount(labels[rr[ok], cc[ok]], minlength=n)
        first_best = counts.argmax(axis=0)
        for k, rid in label_to_id.items():
            room = self.graph.rooms[rid]
            i, c = int(first_best[k]), int(counts[first_best[k], k])
            room.best_view, room.best_view_cells = (vps[i].id, c) if c > 0 else (None, 0)
