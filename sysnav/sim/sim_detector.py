"""``SimDetector``: detections from the rendered instance channel, with a real detector's errors.

It is one of the three places allowed to read the truth (the honesty rule): it maps instance
ids to categories. Noise model, per view and per visible instance of a prompted category:

- detection probability: a logistic in effective distance, ``d_eff = d * sqrt(0.5 / s)`` for an
  object of size ``s`` (its largest side): about 0.85 at 3 m and 0.3 at 8 m for a 0.5 m object
  (``realistic``); small pixel areas (< ``min_pixels``) are missed more;
- partial masks: a random band of the mask dropped (up to ``max_mask_loss``) and the edges eaten;
- confusions: with ``confusion_rate`` a true detection carries a confusable label (sofa /
  armchair, table / desk, tv_monitor / picture, cabinet / chest_of_drawers, ...);
- confidences: true ones ``0.4 + 0.5 * Beta(2.5, 2)``, lower with distance; false ones
  ``0.2 + 0.3 * Beta(2, 2)``;
- false positives: Poisson(``false_positives``) per view, a blob on a wall or a piece of
  furniture labelled with a prompted category.

A prompt finds the objects whose category it names in the shared vocabulary (``stove`` and
``oven`` find the same objects), and a detection carries that category, as a real detector's
label carries the prompt it matched.

``hard`` doubles the errors of ``realistic``; ``ideal`` has none (every instance with enough
pixels within 12 m, full masks, true labels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from sysnav.sim.mesh import WorldMesh
from sysnav.sim.world import World
from sysnav.types import Detection, FullImage
from sysnav.vocabulary import CONFUSABLE, category


@dataclass(frozen=True)
class DetectorNoise:
    d50: float = 6.36
    scale: float = 1.94
    min_pixels: int = 40
    max_mask_loss: float = 0.35
    confusion_rate: float = 0.05
    false_positives: float = 0.5
    max_range: float = 12.0
    ideal: bool = False


PRESETS: dict[str, DetectorNoise] = {
    "ideal": DetectorNoise(max_mask_loss=0.0, confusion_rate=0.0, false_positives=0.0,
                           ideal=True, min_pixels=20),
    "realistic": DetectorNoise(),
    "hard": DetectorNoise(d50=4.4, scale=1.94, min_pixels=80, max_mask_loss=0.6,
                          confusion_rate=0.10, false_positives=1.0),
}


def _full_index(index: np.ndarray, scale: float, limit: int) -> np.ndarray:
    """The full image's pixels (rows or columns) that working pixels ``index`` cover."""
    out = np.unique(np.floor(np.concatenate(
        [index * scale + k for k in np.arange(np.ceil(scale))])).astype(np.int64))
    return out[(out >= 0) & (out < limit)]


@numba.njit(cache=True)
def instance_stats(instance: np.ndarray, depth: np.ndarray, n: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per instance id below ``n``, in one pass over the image: its pixel count, the sum of
    its pixels' depths (float64, added in pixel order, as ``np.bincount`` adds its weights)
    and its bounding box as first row, row past the last, first column, column past the
    last (all -1 where it shows nowhere), as ``ndimage.find_objects`` gives them."""
    h, w = instance.shape
    counts = np.zeros(n, np.int64)
    dsum = np.zeros(n, np.float64)
    boxes = np.full((n, 4), -1, np.int64)
    for r in range(h):
        for c in range(w):
            k = instance[r, c]
            if k < 0 or k >= n:
                continue
            counts[k] += 1
            dsum[k] += np.float64(depth[r, c])
            if boxes[k, 0] < 0:
                boxes[k, 0] = r
                boxes[k, 2] = c
                boxes[k, 3] = c + 1
            boxes[k, 1] = r + 1
            if c < boxes[k, 2]:
                boxes[k, 2] = c
            if c + 1 > boxes[k, 3]:
                boxes[k, 3] = c + 1
    return counts, dsum, boxes


def box_slices(boxes: np.ndarray, tag: int) -> tuple[slice, slice]:
    """An instance's box from ``instance_stats`` as the slices ``find_objects`` gives."""
    r0, r1, c0, c1 = (int(v) for v in boxes[tag])
    return slice(r0, r1), slice(c0, c1)


class SimDetector:
    def __init__(self, world: World, mesh: WorldMesh, preset: str | DetectorNoise = "realistic",
                 seed: int = 0) -> None:
        if isinstance(preset, str):
            if preset not in PRESETS:
                raise ValueError(f"unknown detector preset {preset!r}; choose one of "
                                 f"{', '.join(PRESETS)}")
            preset = PRESETS[preset]
        self.noise = preset
        self.rng = np.random.default_rng(seed)
        objs = world.object_by_id()
        n = len(mesh.tags)
        self._category = np.array([objs[t].category if t in objs else "" for t in mesh.tags],
                                  dtype=object)
        self._size = np.array([max(objs[t].size) if t in objs else 0.0 for t in mesh.tags])
        self._surface = np.array([t.startswith("wall") or t in objs for t in mesh.tags])
        self._tags = list(mesh.tags)
        self._index = mesh.tag_index()
        self._n = n
        # Whether any pixel of each instance has been in a view handed to the detector,
        # whatever was prompted (read by the harness for when a target was first in view).
        self._in_view = np.zeros(n, dtype=bool)
        # World object id -> the labels it was reported under: the scorer's record of what
        # the robot was shown (read by the harness only, never by the agent).
        self.reported: dict[str, set[str]] = {}

    def in_view(self, object_ids: list[str]) -> bool:
        """Whether any pixel of any of the objects has been in a view so far."""
        return any(self._in_view[self._index[i]] for i in object_ids if i in self._index)

    def p_detect(self, distance: np.ndarray, size: np.ndarray, pixels: np.ndarray) -> np.ndarray:
        nz = self.noise
        d_eff = np.asarray(distance) * np.sqrt(0.5 / np.maximum(np.asarray(size), 0.05))
        if nz.ideal:
            p = (np.asarray(distance) <= nz.max_range).astype(float)
        else:
            p = 1.0 / (1.0 + np.exp((d_eff - nz.d50) / nz.scale))
            p = np.where(np.asarray(distance) <= nz.max_range, p, 0.0)
        return p * np.clip(np.asarray(pixels) / nz.min_pixels, 0.0, 1.0)

    def _partial(self, mask: np.ndarray, r0: int = 0, c0: int = 0) -> np.ndarray:
        """Drop a band from one side of the mask (left, right or bottom), then maybe erode.
        ``mask`` may be a crop of the image whose first row and column are ``r0`` and
        ``c0``: the band is measured in image pixels all the same, and the erosion treats
        what lies beyond the crop as empty, as the rest of the image is."""
        nz = self.noise
        if nz.max_mask_loss <= 0:
            return mask
        rows, cols = np.nonzero(mask)
        rows, cols = rows + r0, cols + c0
        out = mask.copy()
        loss = self.rng.uniform(0.0, nz.max_mask_loss)
        side = int(self.rng.integers(3))
        if side == 0:
            out[:, : int(cols.min() + (cols.max() - cols.min() + 1) * loss) - c0] = False
        elif side == 1:
            out[:, int(cols.max() + 1 - (cols.max() - cols.min() + 1) * loss) - c0:] = False
        else:
            out[int(rows.max() + 1 - (rows.max() - rows.min() + 1) * loss) - r0:, :] = False
        if out.sum() > 60 and self.rng.random() < 0.5:
            out = ndimage.binary_erosion(out)
        return out if out.any() else mask

    def full_pixels(self, tags: np.ndarray, counts: np.ndarray, instance: np.ndarray,
                    full: FullImage, boxes: np.ndarray | None = None) -> np.ndarray:
        """Each instance's pixel count in the camera's full image, which the pixel rule
        reads: the working count scaled by the area ratio where that is well past
        ``min_pixels`` (the rule no longer cares), else counted in a full-resolution crop
        of the instance's box, grown by a working pixel all round. An instance with no
        working pixel is not looked for: it lies between the working pixels' centres, under
        a working pixel across (for the Theta Z1's stream, a few of its pixels). ``boxes``:
        the instances' boxes in the working image (``instance_stats``), when the caller has
        found them."""
        h, w = instance.shape
        scale = full.width / w
        out = counts * scale * scale
        small = np.flatnonzero(out < 3 * self.noise.min_pixels)
        if not len(small):
            return out
        if boxes is None:
            boxes = instance_stats(instance, np.zeros(instance.shape, np.float32), self._n)[2]
        for i in small:
            tag = int(tags[i])
            rows, cols = box_slices(boxes, tag)
            r = np.arange(max(rows.start - 1, 0), min(rows.stop + 1, h))
            if cols.stop - cols.start > w // 2:
                # Across the seam: the columns it covers, not the box around the turn.
                cols_at = np.flatnonzero((instance[rows] == tag).any(axis=0))
                c = np.unique(np.concatenate([cols_at - 1, cols_at, cols_at + 1]) % w)
            else:
                c = np.arange(cols.start - 1, cols.stop + 1) % w
            _, inst = full.crop(_full_index(r, scale, full.height),
                                _full_index(c, scale, full.width))
            out[i] = float(np.count_nonzero(inst == tag)) if inst is not None else out[i]
        return out

    def detect(self, rgb: np.ndarray, prompts: list[str], image_id: str = "",
               instance: np.ndarray | None = None, depth: np.ndarray | None = None,
               full: FullImage | None = None) -> list[Detection]:
        """Detections in the working image; with ``full``, the camera's own image, the
        pixel rule counts an object's pixels there (masks stay in the working image, which
        the fusion projects)."""
        if instance is None or depth is None:
            raise ValueError("the simulated detector needs the instance channel and depth")
        nz = self.noise
        wanted = {category(p) for p in prompts}
        counts, dsum, boxes = instance_stats(instance, depth, self._n)
        self._in_view |= counts > 0
        tags = np.flatnonzero(counts)
        cats = self._category[tags]
        keep = np.array([c in wanted and c != "" for c in cats], dtype=bool)
        tags = tags[keep]
        dist = dsum[tags] / counts[tags]
        pixels = counts[tags]
        # Each instance's pixels are looked at inside its bounding box only, for the full
        # image's crops and for the masks.
        if full is not None and len(tags):
            pixels = self.full_pixels(tags, pixels.astype(float), instance, full, boxes)
        p = self.p_detect(dist, self._size[tags], pixels)
        hit = self.rng.random(len(tags)) < p
        dets: list[Detection] = []
        for tag, d, ok in zip(tags, dist, hit):
            if not ok:
                continue
            box = box_slices(boxes, int(tag))
            mask = np.zeros(instance.shape, dtype=bool)
            mask[box] = self._partial(instance[box] == tag, box[0].start, box[1].start)
            cat = str(self._category[tag])
            alts = [c for c in CONFUSABLE.get(cat, ()) if c in wanted]
            if alts and self.rng.random() < nz.confusion_rate:
                cat = str(self.rng.choice(alts))
            conf = 0.4 + 0.5 * self.rng.beta(2.5, 2.0)
            conf = conf if nz.ideal else conf * (1.0 - 0.25 * min(d / nz.max_range, 1.0))
            self.reported.setdefault(self._tags[tag], set()).add(cat)
            dets.append(Detection(cat, float(np.clip(conf, 0.05, 0.99)), mask, image_id))
        if nz.false_positives > 0 and wanted:
            dets += self._false_positives(instance, sorted(wanted), image_id)
        return dets

    def _false_positives(self, instance: np.ndarray, prompts: list[str], image_id: str
                         ) -> list[Detection]:
        out = []
        h, w = instance.shape
        for _ in range(int(self.rng.poisson(self.noise.false_positives))):
            for _attempt in range(10):
                r, c = int(self.rng.integers(h // 4, 3 * h // 4)), int(self.rng.integers(w))
                tag = instance[r, c]
                if tag >= 0 and self._surface[tag]:
                    break
            else:
                continue
            bh, bw = int(self.rng.integers(8, 30)), int(self.rng.integers(8, 40))
            mask = np.zeros_like(instance, dtype=bool)
            blob = (slice(max(r - bh // 2, 0), r + bh // 2), slice(max(c - bw // 2, 0),
                                                                 c + bw // 2))
            mask[blob] = instance[blob] == tag
            if mask.sum() < 20:
                continue
            cat = str(self.rng.choice(prompts[:min(len(prompts), 40)]))
            conf = 0.2 + 0.3 * self.rng.beta(2.0, 2.0)
            out.append(Detection(cat, float(conf), mask, image_id))
        return out
