"""Scoring one episode against the truth: success, the shortest path, SPL and SPT.

Success (DESIGN.md section 5): the agent stopped within ``success_distance`` (2D, to the box
footprint) of a target instance that is visible from its camera. The shortest path L runs on
the truth traversability grid for the robot's radius to the nearest pose where that holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sysnav.embodiments import Embodiment
from sysnav.sim.simulator import WorldScene
from sysnav.sim.truth import (Traversability, body_traversability, footprint_distance,
                              geodesic_field, visible_from)
from sysnav.sim.world import WorldObject
from sysnav.types import Pose


@dataclass
class SuccessCheck:
    success: bool
    nearest_target: str | None
    distance: float
    visible: bool


class EpisodeScorer:
    def __init__(self, scene: WorldScene, body: Embodiment, target_ids: list[str],
                 success_distance: float = 1.0, trav: Traversability | None = None) -> None:
        objs = scene.world.object_by_id()
        missing = [t for t in target_ids if t not in objs]
        if missing:
            raise ValueError(f"target ids not in the world: {', '.join(missing)}")
        self.scene = scene
        self.body = body
        self.targets: list[WorldObject] = [objs[t] for t in target_ids]
        self.success_distance = success_distance
        self.trav = trav if trav is not None else body_traversability(scene.world, body)
        self._field: np.ndarray | None = None

    def check(self, pose: Pose) -> SuccessCheck:
        """Whether stopping at ``pose`` would succeed (distance and visibility)."""
        xy = np.array([[pose.x, pose.y]])
        eye = np.array([[pose.x, pose.y, pose.z + self.body.camera_height]])
        best: SuccessCheck = SuccessCheck(False, None, float("inf"), False)
        for obj in self.targets:
            d = float(footprint_distance(obj, xy)[0])
            if d <= self.success_distance:
                vis = bool(visible_from(self.scene.caster, obj, eye)[0])
                if vis:
                    return SuccessCheck(True, obj.id, d, True)
            if d < best.distance:
                best = SuccessCheck(False, obj.id, d, False)
        return best

    def success_mask(self) -> np.ndarray:
        """Free cells from which some target is within reach and in view."""
        grid = self.trav.grid
        mask = np.zeros(grid.shape, dtype=bool)
        rows, cols = np.nonzero(self.trav.free)
        xy = grid.to_world(rows, cols)
        for obj in self.targets:
            near = footprint_distance(obj, xy) <= self.success_distance
            if not near.any():
                continue
            eyes = np.column_stack([xy[near], np.full(int(near.sum()),
                                                      self.body.camera_height)])
            vis = visible_from(self.scene.caster, obj, eyes)
            mask[rows[near][vis], cols[near][vis]] = True
        return mask

    def geodesic(self) -> np.ndarray:
        if self._field is None:
            self._field = geodesic_field(self.trav, self.success_mask())
        return self._field

    def shortest_path(self, start: Pose) -> float:
        """Geodesic distance from ``start`` to the nearest success pose (inf if none)."""
        r, c = self.trav.grid.to_index(np.array([start.x, start.y]))
        if not self.trav.grid.contains(r, c):
            return float("inf")
        field = self.geodesic()
        d = float(field[r, c])
        if np.isfinite(d):
            return d
        win = field[max(r - 3, 0):r + 4, max(c - 3, 0):c + 4]
        return float(win.min()) if win.size else float("inf")


FAILURE_KINDS = ("no_target", "never_seen", "seen_not_confirmed", "rejected", "not_reached",
                 "wrong_object", "error")
MATCH_DISTANCE = 0.5


def on_a_target(targets: list[WorldObject], center: tuple[float, ...]) -> bool:
    """Whether a believed object's centre lies within ``MATCH_DISTANCE`` of a target's
    footprint: the node stands for that target."""
    xy = np.array([center[:2]], dtype=float)
    return any(float(footprint_distance(t, xy)[0]) <= MATCH_DISTANCE for t in targets)


@dataclass(frozen=True)
class BeliefObject:
    """An object as the agent's scene graph held it at the end (plain values, so that the
    scorer needs nothing of the agent's packages)."""

    category: str
    center: tuple[float, float, float]
    rejected: bool


def failure_kind(world_objects: dict[str, WorldObject], target_ids: list[str], category: str,
                 reported: dict[str, set[str]], believed: list[BeliefObject],
                 stop_reason: str) -> str:
    """Why an unsuccessful episode failed, from the first thing that went wrong: no target
    in the world; no target ever reported by the detector under the goal's category; reported
    but never confirmed as an object node of that category (within ``MATCH_DISTANCE`` of a
    target's footprint); confirmed but rejected (a constraint, or the close-up look);
    confirmed and accepted but the robot stopped elsewhere or never got there."""
    if stop_reason == "error":
        return "error"
    targets = [world_objects[t] for t in target_ids if t in world_objects]
    if not targets:
        return "no_target"
    if not any(category in reported.get(t.id, ()) for t in targets):
        return "never_seen"
    nodes = [b for b in believed if b.category == category]
    matched = [b for b in nodes if on_a_target(targets, b.center)]
    if not matched:
        return "seen_not_confirmed"
    if all(b.rejected for b in matched):
        return "rejected"
    return "wrong_object" if stop_reason == "wrong_object" else "not_reached"
