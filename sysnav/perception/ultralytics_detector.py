"""A real open-vocabulary detector for robots with weights on disk: YOLO-World (or YOLOE)
through ``ultralytics``, with SAM 2 masks when its weights are given (``pip install
'sysnav[detector]'``).

Nothing is downloaded: weight files are named in the configuration and a missing file is a
clear error. The panorama's left and right edges are the same direction, so the image is
padded by wrapping before detection and the boxes are mapped back, duplicates across the seam
merged; without SAM the mask is the box.

Where the camera's own image is larger than the working one (a Theta Z1 streams 3840x1920),
the model runs on overlapping square tiles of it (``tiles`` across the width): a detector
resizes its input to ``image_size``, and a whole 4K panorama squeezed to that leaves a cup a
few pixels wide. Boxes come back in the working image's pixels, an object cut by a tile's
edge merged with its whole self from the neighbouring tile.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysnav.errors import SysNavInputError
from sysnav.types import Detection, FullImage


@dataclass(frozen=True)
class UltralyticsConfig:
    weights: str
    sam_weights: str | None = None
    confidence: float = 0.1
    image_size: int = 1280
    wrap: float = 0.1
    device: str = "cpu"
    tiles: int = 4
    tile_overlap: float = 0.15


def wrap_pad(rgb: np.ndarray, frac: float) -> tuple[np.ndarray, int]:
    """The panorama with ``frac`` of its width copied from each side onto the other."""
    pad = int(round(rgb.shape[1] * frac))
    if pad == 0:
        return rgb, 0
    return np.concatenate([rgb[:, -pad:], rgb, rgb[:, :pad]], axis=1), pad


def unwrap_boxes(boxes: np.ndarray, pad: int, width: int) -> np.ndarray:
    """Boxes (x0, y0, x1, y1) in the padded image, back in panorama columns; x1 may exceed
    ``width`` for a box across the seam (masks wrap it)."""
    out = np.asarray(boxes, dtype=float).copy()
    out[:, [0, 2]] -= pad
    shift = np.where(out[:, 0] < 0, width, 0) + np.where(out[:, 0] >= width, -width, 0)
    out[:, [0, 2]] += shift[:, None]
    return out


def box_mask(box: np.ndarray, height: int, width: int) -> np.ndarray:
    """A boolean mask for a box whose right edge may run past the seam."""
    x0, y0, x1, y1 = box
    mask = np.zeros((height, width), dtype=bool)
    r0, r1 = int(max(np.floor(y0), 0)), int(min(np.ceil(y1), height))
    cols = np.arange(int(np.floor(x0)), int(np.ceil(x1))) % width
    mask[r0:r1, cols] = True
    return mask


def seam_overlap(a: np.ndarray, b: np.ndarray, width: int
                 ) -> tuple[float, float, float, float]:
    """The largest intersection of boxes ``a`` and ``b`` (x0, y0, x1, y1) over the ways the
    panorama's seam can place them, their areas, and the shift of ``a``'s x that gives it."""
    area_a = (a[2] - a[0]) * (a[3] - a[1])
    area_b = (b[2] - b[0]) * (b[3] - b[1])
    inter, best = 0.0, 0.0
    for shift in (0.0, width, -width):
        ix = max(0.0, min(a[2] + shift, b[2]) - max(a[0] + shift, b[0]))
        iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
        if ix * iy > inter:
            inter, best = ix * iy, shift
    return inter, area_a, area_b, best


def merge_duplicates(boxes: np.ndarray, classes: np.ndarray, scores: np.ndarray, width: int,
                     iou: float = 0.5) -> np.ndarray:
    """Indices to keep: of two same-class boxes overlapping by ``iou`` (seam-aware), the
    higher score."""
    keep: list[int] = []
    for i in np.argsort(-scores):
        dup = False
        for j in keep:
            if classes[i] != classes[j]:
                continue
            inter, area_i, area_j, _ = seam_overlap(boxes[i], boxes[j], width)
            union = area_i + area_j - inter
            if union > 0 and inter / union >= iou:
                dup = True
                break
        if not dup:
            keep.append(int(i))
    return np.asarray(sorted(keep), dtype=int)


def tile_grid(width: int, height: int, across: int, overlap: float
              ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Rows and columns (index arrays; columns wrap at the seam) of square tiles covering an
    equirectangular image: ``across`` tiles around, as many rows of them as fill the height,
    each grown by ``overlap`` of its side on every side so that an object up to that size
    lies whole in some tile."""
    side = width / across
    grow = int(round(side * overlap))
    down = max(1, int(np.ceil(height / side)))
    row_step = height / down
    out = []
    for i in range(down):
        r0 = max(int(round(i * row_step)) - grow, 0)
        r1 = min(int(round((i + 1) * row_step)) + grow, height)
        for j in range(across):
            c0 = int(round(j * side)) - grow
            c1 = int(round((j + 1) * side)) + grow
            out.append((np.arange(r0, r1), np.arange(c0, c1) % width))
    return out


def merge_cut(boxes: np.ndarray, classes: np.ndarray, scores: np.ndarray, width: int,
              cover: float = 0.6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Same-class boxes of which one lies mostly (``cover`` of its area) inside the other,
    seam-aware, become one: their union, with the higher score. A tile's edge cuts an object
    into a part box inside the whole one the next tile saw."""
    boxes = np.asarray(boxes, dtype=float).copy()
    alive = np.ones(len(boxes), dtype=bool)
    scores = np.asarray(scores, dtype=float).copy()
    for i in np.argsort(-scores):
        if not alive[i]:
            continue
        for j in range(len(boxes)):
            if j == i or not alive[j] or classes[j] != classes[i]:
                continue
            inter, area_j, area_i, shift = seam_overlap(boxes[j], boxes[i], width)
            small = min(area_i, area_j)
            if small > 0 and inter / small >= cover:
                a, b = boxes[i], boxes[j] + np.array([shift, 0.0, shift, 0.0])
                boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]),
                            max(a[3], b[3])]
                alive[j] = False
    return boxes[alive], np.asarray(classes)[alive], scores[alive]


def _array(values) -> np.ndarray:
    """A model output (a torch tensor, or an array from a stand-in model) as numpy."""
    return np.asarray(values.cpu().numpy() if hasattr(values, "cpu") else values)


def to_detections(boxes: np.ndarray, classes: np.ndarray, scores: np.ndarray,
                  names: list[str], shape: tuple[int, int], image_id: str,
                  masks: list[np.ndarray] | None = None) -> list[Detection]:
    h, w = shape
    keep = merge_duplicates(boxes, classes, scores, w)
    out = []
    for i in keep:
        mask = masks[i] if masks is not None else box_mask(boxes[i], h, w)
        if mask.any():
            out.append(Detection(names[int(classes[i])], float(scores[i]), mask, image_id))
    return out


class UltralyticsDetector:
    """``model`` and ``sam`` stand in for the YOLO-World and SAM models (anything with their
    ``set_classes``/``predict`` and call signatures): the adapter's own work, tiling and
    mapping back, is tested with them where no weights can be had."""

    def __init__(self, config: UltralyticsConfig, model=None, sam=None) -> None:
        self.config = config
        self._classes: list[str] = []
        if model is not None:
            self.model, self.sam = model, sam
            return
        for label, path in (("detector", config.weights), ("SAM", config.sam_weights)):
            if path is not None and not Path(path).is_file():
                raise SysNavInputError(f"{label} weights not found: {path} (no weights are "
                                       f"downloaded; put the file there or fix the path)")
        try:
            from ultralytics import SAM, YOLOWorld
        except ImportError:
            raise SysNavInputError("the real detector needs ultralytics: pip install "
                                   "'sysnav[detector]'") from None
        self.model = YOLOWorld(config.weights)
        self.sam = SAM(config.sam_weights) if config.sam_weights else None

    def _predict(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        res = self.model.predict(image, conf=self.config.confidence,
                                 imgsz=self.config.image_size, device=self.config.device,
                                 verbose=False)[0]
        if res.boxes is None or len(res.boxes) == 0:
            return np.zeros((0, 4)), np.zeros(0, dtype=int), np.zeros(0)
        return (_array(res.boxes.xyxy).astype(float), _array(res.boxes.cls).astype(int),
                _array(res.boxes.conf).astype(float))

    def _tiled(self, full: FullImage, width: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boxes over the full image's tiles, in working-image pixels (x may run past the
        seam as ``unwrap_boxes`` leaves it)."""
        scale = full.width / width
        found = []
        for rows, cols in tile_grid(full.width, full.height, self.config.tiles,
                                    self.config.tile_overlap):
            rgb, _ = full.crop(rows, cols)
            boxes, classes, scores = self._predict(rgb)
            if not len(boxes):
                continue
            # The tile's first column, unwrapped (the first tile starts left of the seam).
            c0 = cols[0] if cols[0] <= cols[-1] else cols[0] - full.width
            boxes = unwrap_boxes(boxes + np.array([0.0, rows[0], 0.0, rows[0]]), -c0,
                                 full.width)
            found.append((boxes / scale, classes, scores))
        if not found:
            return np.zeros((0, 4)), np.zeros(0, dtype=int), np.zeros(0)
        boxes, classes, scores = (np.concatenate(parts) for parts in zip(*found))
        return merge_cut(boxes, classes, scores, width)

    def detect(self, rgb: np.ndarray, prompts: list[str], image_id: str = "",
               instance: np.ndarray | None = None, depth: np.ndarray | None = None,
               full: FullImage | None = None) -> list[Detection]:
        names = [p.replace("_", " ") for p in prompts]
        if names != self._classes:
            self.model.set_classes(names)
            self._classes = names
        h, w = rgb.shape[:2]
        padded, pad = wrap_pad(rgb, self.config.wrap)
        if full is not None and self.config.tiles > 0 and full.width > w:
            boxes, classes, scores = self._tiled(full, w)
        else:
            boxes, classes, scores = self._predict(padded)
            boxes = unwrap_boxes(boxes, pad, w) if len(boxes) else boxes
        if not len(boxes):
            return []
        masks = None
        if self.sam is not None:
            seg = self.sam(padded, bboxes=boxes + np.array([pad, 0, pad, 0]), verbose=False)[0]
            full_masks = _array(seg.masks.data).astype(bool)
            masks = []
            for m in full_masks:
                core = m[:, pad:pad + w].copy()
                core[:, :pad] |= m[:, pad + w:]
                core[:, w - pad:] |= m[:, :pad]
                masks.append(core)
        return to_detections(boxes, classes, scores, list(prompts), (h, w), image_id, masks)
