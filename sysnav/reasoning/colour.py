"""Naming the dominant colour of an image crop, in the project's 12-colour palette.

Pixels are classed in HSV with thresholds that allow for shading (a white side face in shadow
is still white, not gray); the most common named colour among the object's pixels wins.
"""

from __future__ import annotations

import numpy as np

from sysnav.vocabulary import COLOURS


def _hsv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = rgb.reshape(-1, 3).astype(np.float32) / 255.0
    mx, mn = x.max(1), x.min(1)
    d = mx - mn
    s = np.where(mx > 0, d / np.maximum(mx, 1e-6), 0)
    r, g, b = x[:, 0], x[:, 1], x[:, 2]
    dd = np.maximum(d, 1e-6)
    h = np.where(mx == r, ((g - b) / dd) % 6, np.where(mx == g, (b - r) / dd + 2,
                                                       (r - g) / dd + 4)) * 60.0
    return h, s, mx


def name_pixels(rgb: np.ndarray) -> np.ndarray:
    """A colour index (into ``COLOURS``) per pixel."""
    h, s, v = _hsv(rgb)
    idx = {c: i for i, c in enumerate(COLOURS)}
    out = np.full(h.shape, idx["gray"], dtype=np.int64)
    grey = s < 0.18
    out[grey & (v < 0.22)] = idx["black"]
    out[grey & (v >= 0.55)] = idx["white"]
    col = ~grey
    out[col & (v < 0.18)] = idx["black"]
    col &= v >= 0.18
    warm = (h >= 10) & (h < 45)
    out[col & warm & (s < 0.42) & (v >= 0.45)] = idx["beige"]
    out[col & warm & (s >= 0.42) & (v < 0.58)] = idx["brown"]
    out[col & warm & (s >= 0.42) & (v >= 0.58)] = idx["orange"]
    out[col & ((h < 10) | (h >= 345)) & (s >= 0.55)] = idx["red"]
    out[col & ((h < 10) | (h >= 345)) & (s < 0.55)] = idx["pink"]
    out[col & (h >= 300) & (h < 345)] = idx["pink"]
    out[col & (h >= 45) & (h < 70)] = idx["yellow"]
    out[col & (h >= 70) & (h < 170)] = idx["green"]
    out[col & (h >= 170) & (h < 255)] = idx["blue"]
    out[col & (h >= 255) & (h < 300)] = idx["purple"]
    return out


def dominant_colour(rgb: np.ndarray, mask: np.ndarray | None = None) -> tuple[str, float]:
    """The most common colour name in the (masked) crop and the share of pixels it holds."""
    pix = rgb.reshape(-1, 3) if mask is None else rgb[mask.astype(bool)]
    if len(pix) == 0:
        return "gray", 0.0
    counts = np.bincount(name_pixels(pix), minlength=len(COLOURS))
    i = int(np.argmax(counts))
    return COLOURS[i], float(counts[i] / counts.sum())
