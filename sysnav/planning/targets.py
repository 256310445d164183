"""Targets: candidate instances of the goal category, constraints checked on demand, and the
approach pose (paper Sec. IV-A: attributes and relations are inferred only when a goal asks).

A candidate is verified once: colour or material from its best view, a relation against the
objects of the named category, a room constraint against its room's type. A rejected candidate
is marked in the scene graph and the search goes on.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from sysnav.grid import GridSpec
from sysnav.perception.instances import ObjectInstance
from sysnav.planning.exploration import line_of_sight
from sysnav.reasoning.protocol import ObjectInfo, Reasoner
from sysnav.scene.graph import ObjectNode, SceneGraph
from sysnav.types import Goal

APPROACH_DISTANCE = 0.5
APPROACH_LIMIT = 0.75
APPROACH_TOLERANCE = 0.15


def object_info(node: ObjectNode, inst: ObjectInstance | None) -> ObjectInfo:
    image = inst.best_view if inst is not None else None
    return ObjectInfo(node.id, node.category, node.confidence, node.center, node.size,
                      dict(node.attributes), image)


class TargetManager:
    def __init__(self, reasoner: Reasoner, goal: Goal) -> None:
        self.reasoner = reasoner
        self.goal = goal
        self.verdicts: dict[str, bool] = {}

    def candidates(self, graph: SceneGraph) -> list[ObjectNode]:
        return [o for o in graph.objects.values()
                if not o.rejected and o.category == self.goal.category]

    def verify(self, node: ObjectNode, graph: SceneGraph,
               instances: dict[str, ObjectInstance]) -> bool | None:
        """True or False once decided; None when a room constraint waits for the room type."""
        if node.id in self.verdicts:
            return self.verdicts[node.id]
        info = object_info(node, instances.get(node.id))
        ok = True
        for c in self.goal.constraints:
            if c.kind == "attribute":
                attr = c.relation or "color"
                if attr not in node.attributes:
                    node.attributes[attr] = self.reasoner.object_attribute(info, attr).value
                ok &= node.attributes[attr] == c.value
            elif c.kind == "relation":
                others = [o for o in graph.objects.values()
                          if o.category == c.value and o.id != node.id]
                holds = False
                for other in sorted(others, key=lambda o: np.linalg.norm(
                        np.subtract(o.center, node.center))):
                    verdict = self.reasoner.relation(info, object_info(
                        other, instances.get(other.id)), c.relation or "near")
                    if verdict.holds:
                        graph.relations[(node.id, other.id)] = c.relation or "near"
                        holds = True
                        break
                if not holds and len(others) == 0:
                    return None
                ok &= holds
            elif c.kind == "room":
                room = graph.rooms.get(node.room or "")
                if room is None or room.type == "unknown":
                    return None
                ok &= self.reasoner.room_match(room.type, c.value) >= 0.75
        self.verdicts[node.id] = bool(ok)
        if not ok:
            node.rejected = True
        return bool(ok)


def approach_pose(grid: GridSpec, free: np.ndarray, occupied: np.ndarray, node: ObjectNode,
                  robot: np.ndarray, radius: float) -> np.ndarray | None:
    """The nearest free cell (to the robot) near the object's box footprint with line of
    sight to its centre, trying looser tiers in turn.

    First within ``APPROACH_DISTANCE`` with a comfortable clearance; then out to
    ``APPROACH_LIMIT`` (a cup in the middle of a table: its edge is 0.4 m from the cup, and
    the robot keeps its clearance from the edge); then with a clearance the local planner's
    squeeze tier still drives (an armchair wedged between a sofa and a cabinet). With the
    base autonomy stopping within ``APPROACH_TOLERANCE`` of the pose, every tier is inside
    the 1 m success distance."""
    clearance = ndimage.distance_transform_edt(~occupied) * grid.resolution
    lo = np.asarray(node.center[:2]) - np.asarray(node.size[:2]) / 2
    hi = np.asarray(node.center[:2]) + np.asarray(node.size[:2]) / 2
    reach = APPROACH_LIMIT + radius
    r0, c0 = grid.to_index(lo - reach)
    r1, c1 = grid.to_index(hi + reach)
    r0, c0 = max(int(r0), 0), max(int(c0), 0)
    r1, c1 = min(int(r1) + 1, grid.rows), min(int(c1) + 1, grid.cols)
    rr, cc = np.nonzero(free[r0:r1, c0:c1])
    if len(rr) == 0:
        return None
    xy = grid.to_world(rr + r0, cc + c0)
    room = clearance[rr + r0, cc + c0] - radius
    gap = np.linalg.norm(np.maximum(0, np.maximum(lo - xy, xy - hi)), axis=1)
    for limit, margin in ((APPROACH_DISTANCE, 0.08), (APPROACH_LIMIT, 0.08),
                          (APPROACH_LIMIT, 0.05)):
        ok = (gap <= limit) & (room > margin)
        if not ok.any():
            continue
        pts = xy[ok]
        centre = np.broadcast_to(np.asarray(node.center[:2]), pts.shape)
        vis = line_of_sight(free | ~occupied, grid, pts, centre, grid.resolution * 0.8)
        pts = pts[vis] if vis.any() else pts
        return pts[int(np.argmin(np.linalg.norm(pts - robot, axis=1)))]
    return None

def closer_pose(grid: GridSpec, free: np.ndarray, occupied: np.ndarray, node: ObjectNode,
                robot: np.ndarray, radius: float) -> np.ndarray | None:
    """Where to go when no approach pose is mapped yet (the object was seen from afar, or
    over a wall): the nearest cell of the approach ring that is not known to be blocked,
    unknown ones included. Driving there maps the floor round the object."""
    return approach_pose(grid, free | ~occupied, occupied, node, robot, radius)
