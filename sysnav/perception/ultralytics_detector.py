"""A real open-vocabulary detector for robots with weights on disk: YOLO-World (or YOLOE)
through ``ultralytics``, with SAM 2 masks when its weights are given (``pip install
'sysnav[detector]'``).

Nothing is downloaded: weight files are named in the configuration and a missing file is a
clear error. The panorama's left and right edges are the same direction, so the image is
padded by wrapping before detection and the boxes are mapped back, duplicates across the seam
merged; without SAM the mask is the box.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sysnav.errors import SysNavInputError
from sysnav.types import Detection


@dataclass(frozen=True)
class UltralyticsConfig:
    weights: str
    sam_weights: str | None = None
    confidence: float = 0.1
    image_size: int = 1280
    wrap: float = 0.1
    device: str = "cpu"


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


def merge_duplicates(boxes: np.ndarray, classes: np.ndarray, scores: np.ndarray, width: int,
                     iou: float = 0.5) -> np.ndarray:
    """Indices to keep: of two same-class boxes overlapping by ``iou`` (seam-aware), the
    higher score."""
    order = np.argsort(-scores)
    keep: list[int] = []
    for i in order:
        dup = False
        for j in keep:
            if classes[i] != classes[j]:
                continue
            for shift in (0, width, -width):
                a, b = boxes[i].copy(), boxes[j]
                a[[0, 2]] += shift
                ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
                iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
                inter = ix * iy
                union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
                if union > 0 and inter / union >= iou:
                    dup = True
            if dup:
                break
        if not dup:
            keep.append(int(i))
    return np.asarray(sorted(keep), dtype=int)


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
    def __init__(self, config: UltralyticsConfig) -> None:
        for label, path in (("detector", config.weights), ("SAM", config.sam_weights)):
            if path is not None and not Path(path).is_file():
                raise SysNavInputError(f"{label} weights not found: {path} (no weights are "
                                       f"downloaded; put the file there or fix the path)")
        try:
            from ultralytics import SAM, YOLOWorld
        except ImportError:
            raise SysNavInputError("the real detector needs ultralytics: pip install "
                                   "'sysnav[detector]'") from None
        self.config = config
        self.model = YOLOWorld(config.weights)
        self.sam = SAM(config.sam_weights) if config.sam_weights else None
        self._classes: list[str] = []

    def detect(self, rgb: np.ndarray, prompts: list[str], image_id: str = "",
               instance: np.ndarray | None = None, depth: np.ndarray | None = None
               ) -> list[Detection]:
        names = [p.replace("_", " ") for p in prompts]
        if names != self._classes:
            self.model.set_classes(names)
            self._classes = names
        padded, pad = wrap_pad(rgb, self.config.wrap)
        res = self.model.predict(padded, conf=self.config.confidence,
                                 imgsz=self.config.image_size, device=self.config.device,
                                 verbose=False)[0]
        if res.boxes is None or len(res.boxes) == 0:
            return []
        boxes = res.boxes.xyxy.cpu().numpy()
        classes = res.boxes.cls.cpu().numpy().astype(int)
        scores = res.boxes.conf.cpu().numpy()
        masks = None
        h, w = rgb.shape[:2]
        if self.sam is not None:
            seg = self.sam(padded, bboxes=boxes, verbose=False)[0]
            full = seg.masks.data.cpu().numpy().astype(bool)
            masks = []
            for m in full:
                core = m[:, pad:pad + w].copy()
                core[:, :pad] |= m[:, pad + w:]
                core[:, w - pad:] |= m[:, :pad]
                masks.append(core)
        return to_detections(unwrap_boxes(boxes, pad, w), classes, scores, list(prompts),
                             (h, w), image_id, masks)
