"""Spatial relations between two objects from their 3D boxes (axis-aligned, world frame).

The offline reasoner's answer to "is the cup on the table?": geometry, with tolerances that
allow for boxes fused from noisy LiDAR points. A tall piece's top is what the sensors see
least (a 1.96 m bookshelf was fused 1.65 m tall), so an object above a box's top, over its
footprint, is on it up to ``ON_ABOVE`` higher, with less confidence.
"""

from __future__ import annotations

import numpy as np

from sysnav.reasoning.protocol import ObjectInfo

NEAR = 1.2
NEXT_TO = 0.6
TOUCH = 0.12
ON_ABOVE = 0.35


def gap_2d(a: ObjectInfo, b: ObjectInfo) -> float:
    """Horizontal gap between two boxes (0 when their footprints overlap)."""
    d = np.maximum(0.0, np.maximum(a.lo[:2] - b.hi[:2], b.lo[:2] - a.hi[:2]))
    return float(np.hypot(d[0], d[1]))


def _xy_inside(p: np.ndarray, b: ObjectInfo, pad: float = 0.05) -> bool:
    return bool(np.all(p[:2] >= b.lo[:2] - pad) and np.all(p[:2] <= b.hi[:2] + pad))


def relation_holds(a: ObjectInfo, b: ObjectInfo, relation: str) -> tuple[bool, float]:
    """Whether ``a`` stands in ``relation`` to ``b``, with a confidence in [0, 1]."""
    ca = np.asarray(a.center)
    if relation == "on":
        above = a.lo[2] - b.hi[2]
        if not (-TOUCH <= above <= ON_ABOVE and _xy_inside(ca, b)):
            return False, 0.1
        if above <= TOUCH:
            return True, float(np.clip(1.0 - abs(above) / (2 * TOUCH), 0.0, 1.0))
        return True, 0.4
    if relation == "under":
        ok = a.hi[2] <= b.lo[2] + TOUCH and gap_2d(a, b) == 0.0
        return ok, 0.8 if ok else 0.1
    if relation == "in":
        ok = bool(np.all(ca >= b.lo) and np.all(ca <= b.hi))
        return ok, 0.8 if ok else 0.1
    gap = gap_2d(a, b)
    if relation == "next_to":
        overlap_z = min(a.hi[2], b.hi[2]) - max(a.lo[2], b.lo[2])
        ok = gap <= NEXT_TO and overlap_z > 0
        return ok, float(np.clip(1 - gap / NEXT_TO, 0.2, 1.0)) if ok else 0.1
    if relation == "near":
        ok = gap <= NEAR
        return ok, float(np.clip(1 - gap / NEAR, 0.2, 1.0)) if ok else 0.1
    raise ValueError(f"unknown relation {relation!r}")
