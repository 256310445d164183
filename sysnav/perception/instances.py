"""3D object instances from panorama masks, LiDAR points and the pose (paper Sec. IV-A).

For each panorama the recent registered scans are projected into the image; the points inside
a detection's mask are cleaned (the nearest dense range cluster wins, which removes the wall
seen past an object's edge) and boxed. A detection merges into an existing instance of the same
or a confusable category whose box it overlaps; labels and confidence accumulate over sightings,
the best view (largest mask) is kept as an image crop, and an instance that repeated looks
fail to confirm is dropped. A mask the LiDAR leaves without points (a picture above its
beams) can take its points from a depth fallback instead (``map_depth``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np

from sysnav.perception.projection import project_to_panorama
from sysnav.types import Detection, Panorama
from sysnav.vocabulary import confusable


@dataclass(frozen=True)
class FusionConfig:
    min_points: int = 6
    range_gap: float = 0.3
    merge_distance: float = 0.5
    merge_gap: float = 0.1
    max_points: int = 3000
    voxel: float = 0.05
    confirm_detections: int = 2
    confirm_confidence: float = 0.75
    drop_misses: int = 3
    check_range: float = 5.0
    floor_clearance: float = 0.06
    fallback_pixels: int = 200
    # A detection labelled otherwise than the instance joins it by centres or containment,
    # not by touching boxes (README, "Confusable neighbours kept apart").
    confusable_by_centre: bool = True
    # A detection with too few points to place in 3D is kept as a bearing (``Bearing``).
    # Off by default: measured with ``room_policy.reask_glimpse``, a gain in one suite and
    # a loss in another (README, "Bearings").
    bearings: bool = False


@dataclass
class ObjectInstance:
    id: str
    labels: dict[str, float]
    points: np.ndarray
    confidence: float
    detections: int = 1
    misses: int = 0
    best_view: np.ndarray | None = None
    best_pixels: int = 0
    best_image_id: str = ""
    first_seen: float = 0.0
    last_seen: float = 0.0
    seen_from: list[str] = field(default_factory=list)
    lo: np.ndarray = field(default_factory=lambda: np.zeros(3))
    hi: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.set_points(self.points)

    def set_points(self, points: np.ndarray) -> None:
        """Replace the fused points; the box is the 2nd to 98th percentile (robust to strays)."""
        self.points = points
        self.lo, self.hi = robust_box(points)

    @property
    def category(self) -> str:
        return max(sorted(self.labels), key=lambda k: self.labels[k])

    @property
    def center(self) -> np.ndarray:
        return (self.lo + self.hi) / 2

    @property
    def size(self) -> np.ndarray:
        return np.maximum(self.hi - self.lo, 0.02)

    def confirmed(self, cfg: FusionConfig) -> bool:
        return self.detections >= cfg.confirm_detections or \
            self.confidence >= cfg.confirm_confidence


def robust_box(points: np.ndarray, low: float = 2.0, high: float = 98.0
               ) -> tuple[np.ndarray, np.ndarray]:
    """``np.percentile(points, low, axis=0)`` and ``high``, bit for bit (linear
    interpolation in the points' own precision, numpy's order of operations), from one
    partition of each coordinate: numpy's percentile over the short axis of an N x 3 array
    costs more than the fusion around it."""
    a = np.ascontiguousarray(np.asarray(points).T)
    n = a.shape[1]
    picks = []
    for q in (low / 100, high / 100):
        virtual = (n - 1) * q
        below = min(int(np.floor(virtual)), n - 1)
        picks.append((virtual, below, min(below + 1, n - 1)))
    part = np.partition(a, sorted({k for _, lo, hi in picks for k in (lo, hi)}), axis=1)
    out = []
    for virtual, below, above in picks:
        x, y = part[:, below], part[:, above]
        t = virtual - below
        diff = y - x
        out.append(y - diff * (1 - t) if t >= 0.5 else x + diff * t)
    return out[0], out[1]


@numba.njit(cache=True)
def points_in_boxes(points: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    cell: float = 0.5) -> np.ndarray:
    """How many ``points`` lie in each box, ``lo[b, 0] <= x < hi[b, 0]`` (half open, as a
    search of the points sorted by x has it) and ``lo <= y, z <= hi``: each point is tested
    against the boxes registered in its cell of a coarse grid, not against every box."""
    n_box = lo.shape[0]
    counts = np.zeros(n_box, np.int64)
    if n_box == 0:
        return counts
    x0, y0 = lo[:, 0].min(), lo[:, 1].min()
    cols = int((hi[:, 0].max() - x0) / cell) + 1
    rows = int((hi[:, 1].max() - y0) / cell) + 1
    start = np.zeros(rows * cols + 1, np.int64)
    for b in range(n_box):
        for r in range(int((lo[b, 1] - y0) / cell), int((hi[b, 1] - y0) / cell) + 1):
            for c in range(int((lo[b, 0] - x0) / cell), int((hi[b, 0] - x0) / cell) + 1):
                start[r * cols + c + 1] += 1
    for k in range(rows * cols):
        start[k + 1] += start[k]
    fill = start.copy()
    member = np.empty(start[-1], np.int64)
    for b in range(n_box):
        for r in range(int((lo[b, 1] - y0) / cell), int((hi[b, 1] - y0) / cell) + 1):
            for c in range(int((lo[b, 0] - x0) / cell), int((hi[b, 0] - x0) / cell) + 1):
                member[fill[r * cols + c]] = b
                fill[r * cols + c] += 1
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        if x < x0 or y < y0:
            continue
        c, r = int((x - x0) / cell), int((y - y0) / cell)
        if c >= cols or r >= rows:
            continue
        k = r * cols + c
        for j in range(start[k], start[k + 1]):
            b = member[j]
            if lo[b, 0] <= x < hi[b, 0] and lo[b, 1] <= y <= hi[b, 1] and \
                    lo[b, 2] <= z <= hi[b, 2]:
                counts[b] += 1
    return counts


def _voxel_down(points: np.ndarray, voxel: float, cap: int) -> np.ndarray:
    k = np.floor(points / voxel).astype(np.int64) + (1 << 20)
    keys = (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]
    _, idx = np.unique(keys, return_index=True)
    pts = points[np.sort(idx)]
    return pts[:: max(1, len(pts) // cap + 1)] if len(pts) > cap else pts


def _box_gap(lo1: np.ndarray, hi1: np.ndarray, lo2: np.ndarray, hi2: np.ndarray) -> float:
    d = np.maximum(0.0, np.maximum(lo1 - hi2, lo2 - hi1))
    return float(np.linalg.norm(d))


def _box_inside(lo: np.ndarray, hi: np.ndarray, lo2: np.ndarray, hi2: np.ndarray,
                pad: float, floor: float = 0.05) -> float:
    """The least share, over the axes, of the first box's extent that lies within the second
    box grown by ``pad`` (a flat side seen face-on counts as ``floor`` thick)."""
    extent = np.maximum(hi - lo, floor)
    centre = (lo + hi) / 2
    overlap = (np.minimum(centre + extent / 2, hi2 + pad)
               - np.maximum(centre - extent / 2, lo2 - pad))
    return float(np.min(np.clip(overlap, 0.0, None) / extent))


def clean_points(points: np.ndarray, ranges: np.ndarray, gap: float, min_points: int
                 ) -> np.ndarray:
    """The nearest range cluster holding enough points (foreground of the mask)."""
    order = np.argsort(ranges)
    r = ranges[order]
    breaks = np.flatnonzero(np.diff(r) > gap) + 1
    groups = np.split(order, breaks)
    need = max(min_points, int(0.2 * len(ranges)))
    for g in groups:
        if len(g) >= need:
            return points[g]
    return points[max(groups, key=len)]


class InstanceFusion:
    def __init__(self, config: FusionConfig = FusionConfig()) -> None:
        self.config = config
        self.instances: dict[str, ObjectInstance] = {}
        self._next = 0
        # The last panorama's detections that held too few points to place in 3D.
        self.unplaced: list[Detection] = []

    def confirmed(self) -> list[ObjectInstance]:
        return [o for o in self.instances.values() if o.confirmed(self.config)]

    def update(self, detections: list[Detection], panorama: Panorama, points: np.ndarray,
               t: float, ground_z: float = 0.0,
               fallback: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
               ) -> list[str]:
        """Fuse one panorama's detections; returns the ids of instances created or changed.

        Floor returns are dropped first: seen from the LiDAR below the camera, the floor just
        in front of an object projects into the object's mask. ``fallback`` maps pixel rows
        and columns to map-frame points; it serves masks with too few LiDAR points."""
        cfg = self.config
        h, w = panorama.rgb.shape[:2]
        changed: list[str] = []
        self.unplaced = []
        points = points[points[:, 2] > ground_z + cfg.floor_clearance]
        if len(points) == 0:
            self.unplaced = list(detections)
            return changed
        cam = np.array([panorama.pose.x, panorama.pose.y, panorama.pose.z])
        label = np.full(h * w, -1, dtype=np.int32)
        flat = [np.flatnonzero(det.mask) for det in detections]
        columns = np.zeros(w, dtype=bool)
        for k, cells in enumerate(flat):
            label[cells] = k
            columns[cells % w] = True
        # Only points in the masks' columns are projected (the others lie in no mask).
        v, u, rng = project_to_panorama(points, panorama.pose, w, h, columns)
        point_label = np.full(len(points), -1, dtype=np.int32)
        seen = np.flatnonzero(v >= 0)
        point_label[seen] = label[v[seen] * w + u[seen]]
        inside = np.flatnonzero(point_label >= 0)
        order = inside[np.argsort(point_label[inside], kind="stable")]
        bounds = np.searchsorted(point_label[order], np.arange(len(detections) + 1))
        matched: set[str] = set()
        for k, det in enumerate(detections):
            idx = order[bounds[k]:bounds[k + 1]]
            pts, ranges = points[idx], rng[idx]
            if len(idx) < cfg.min_points and fallback is not None:
                cells = flat[k][::max(1, len(flat[k]) // cfg.fallback_pixels)]
                pts = fallback(cells // w, cells % w)
                ranges = np.linalg.norm(pts - cam, axis=1)
            if len(pts) < cfg.min_points:
                self.unplaced.append(det)
                continue
            pts = clean_points(pts, ranges, cfg.range_gap, cfg.min_points)
            if len(pts) < cfg.min_points:
                self.unplaced.append(det)
                continue
            lo, hi = robust_box(pts)
            target = self._match(det.category, lo, hi)
            pixels = len(flat[k])
            if target is None:
                inst = ObjectInstance(f"obj_{self._next}", {det.category: det.confidence},
                                      _voxel_down(pts, cfg.voxel, cfg.max_points),
                                      det.confidence, first_seen=t, last_seen=t)
                self._next += 1
                self.instances[inst.id] = inst
            else:
                inst = target
                inst.labels[det.category] = inst.labels.get(det.category, 0.0) + det.confidence
                inst.set_points(_voxel_down(np.vstack([inst.points, pts]), cfg.voxel,
                                            cfg.max_points))
                inst.confidence = 1.0 - (1.0 - inst.confidence) * (1.0 - 0.5 * det.confidence)
                inst.detections += 1
                inst.last_seen = t
                inst.misses = max(0, inst.misses - 1)
            if pixels > inst.best_pixels:
                inst.best_pixels = pixels
                inst.best_view = _crop(panorama.rgb, det.mask, flat[k])
                inst.best_image_id = panorama.image_id
            if panorama.image_id and panorama.image_id not in inst.seen_from:
                inst.seen_from.append(panorama.image_id)
            matched.add(inst.id)
            changed.append(inst.id)
        changed += self._misses(matched, points, rng, cam)
        return list(dict.fromkeys(changed))

    def _match(self, category: str, lo: np.ndarray, hi: np.ndarray) -> ObjectInstance | None:
        """The instance a detection adds to: the nearest of its category or a confusable one
        whose centre is within ``merge_distance`` or whose box is within ``merge_gap``. With
        ``confusable_by_centre``, a detection labelled otherwise than the instance is (a
        confusable label) joins it by the centres or when at least half its box lies within
        the instance's on every axis: a detector's confused label sits on the object's own
        box, while a picture hung above a TV only touches the TV's box, and joined to it
        outvoted the TV before the robot got there."""
        cfg = self.config
        best, best_d = None, np.inf
        c = (lo + hi) / 2
        for inst in self.instances.values():
            if not any(confusable(category, k) for k in inst.labels):
                continue
            d = float(np.linalg.norm(inst.center - c))
            near = d <= cfg.merge_distance
            if not near and (category == inst.category or not cfg.confusable_by_centre):
                near = _box_gap(lo, hi, inst.lo, inst.hi) <= cfg.merge_gap
            elif not near:
                near = _box_inside(lo, hi, inst.lo, inst.hi, cfg.merge_gap) >= 0.5
            if near and d < best_d:
                best, best_d = inst, d
        return best

    def _misses(self, matched: set[str], points: np.ndarray, rng: np.ndarray,
                camera: np.ndarray) -> list[str]:
        """Count a miss for each instance whose box the current points show, in range, that no
        detection matched; drop instances that keep failing to be confirmed."""
        cfg = self.config
        dropped: list[str] = []
        todo = [i for i in self.instances.values() if i.id not in matched and
                _box_gap(i.lo, i.hi, camera, camera) <= cfg.check_range]
        if not todo:
            return dropped
        near = points[rng <= cfg.check_range]
        lo = np.array([i.lo for i in todo]) - 0.05
        hi = np.array([i.hi for i in todo]) + 0.05
        counts = points_in_boxes(np.ascontiguousarray(near, dtype=np.float64), lo, hi)
        for inst, count in zip(todo, counts):
            if count < 2 * cfg.min_points:
                continue
            inst.misses += 1
            if inst.misses >= cfg.drop_misses and inst.misses > inst.detections:
                del self.instances[inst.id]
                dropped.append(inst.id)
        return dropped


def _crop(rgb: np.ndarray, mask: np.ndarray, cells: np.ndarray, pad: int = 4) -> np.ndarray:
    """The mask's bounding box as RGBA, alpha 255 on the mask (the best-view image);
    ``cells`` are the mask's flat indices."""
    rows, cols = np.divmod(cells, mask.shape[1])
    r0, r1 = max(rows.min() - pad, 0), min(rows.max() + pad + 1, rgb.shape[0])
    c0, c1 = max(cols.min() - pad, 0), min(cols.max() + pad + 1, rgb.shape[1])
    out = np.zeros((r1 - r0, c1 - c0, 4), dtype=np.uint8)
    out[..., :3] = rgb[r0:r1, c0:c1]
    out[..., 3] = mask[r0:r1, c0:c1] * 255
    return out
