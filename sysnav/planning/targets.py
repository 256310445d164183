"""Targets: candidate instances of the goal category, constraints checked on demand, and the
approach pose (paper Sec. IV-A: attributes and relations are inferred only when a goal asks).

A candidate is verified once: colour or material from its best view, a relation against the
objects of the named category, a room constraint against its room's type. A rejected candidate
is marked in the scene graph and the search goes on; one the robot cannot reach yet is put off
and tried again. The approach pose stands within ``REACH`` of the estimated box, as near it as
the robot's clearance allows, with the object in sight on the robot's own 2.5D map.
"""

from __future__ import annotations

import numpy as np

from sysnav.grid import GridSpec, distance_transform
from sysnav.perception.instances import ObjectInstance
from sysnav.planning.contexts import object_info
from sysnav.planning.exploration import line_of_sight
from sysnav.planning.room_typing import RoomTyping
from sysnav.reasoning.protocol import ObjectInfo, Reasoner
from sysnav.reasoning.relations import NEAR, gap_2d
from sysnav.scene.graph import ObjectNode, SceneGraph
from sysnav.types import Goal

REACH = 0.9
APPROACH_MARGINS = (0.08, 0.05)
DETOUR_WEIGHT = 0.15
DEFER_S = 8.0
TALL = 1.0
BOX_ERROR = 0.1
MAX_DEFERS = 3
ROOM_SURE = 0.6
RECHECK_RANGE = NEAR + 0.5
RECHECK_MOVE = 0.1
REREAD_GROWTH = 2.0


class TargetManager:
    def __init__(self, reasoner: Reasoner, goal: Goal) -> None:
        self.reasoner = reasoner
        self.goal = goal
        self.typing = RoomTyping(reasoner)
        self.verdicts: dict[str, bool] = {}
        self.deferred: dict[str, tuple[float, int]] = {}
        self.unmet: dict[str, float] = {}
        self._fallen_back: set[str] = set()
        self._relation_views: dict[str, dict[str, np.ndarray]] = {}
        self._asked: dict[tuple[str, str, str], tuple[np.ndarray, bool]] = {}
        # Candidate id -> the best view's pixels when its attribute was read.
        self._read_at: dict[str, int] = {}

    def _relation(self, a: ObjectInfo, b: ObjectInfo, relation: str) -> bool:
        """Whether ``a`` stands in ``relation`` to ``b``: the reasoner's verdict, asked once a
        pair while neither box has moved by ``RECHECK_MOVE``, and not asked at all of an
        anchor beyond ``RECHECK_RANGE``, where no relation a goal can name holds: each
        question costs a VLM's user seconds and money."""
        if gap_2d(a, b) > RECHECK_RANGE:
            return False
        key = (a.id, b.id, relation)
        boxes = np.concatenate([a.lo, a.hi, b.lo, b.hi])
        known = self._asked.get(key)
        if known is not None and np.abs(known[0] - boxes).max() < RECHECK_MOVE:
            return known[1]
        holds = self.reasoner.relation(a, b, relation).holds
        self._asked[key] = (boxes, holds)
        return holds

    def candidates(self, graph: SceneGraph, t: float = float("inf")) -> list[ObjectNode]:
        """Unrejected instances of the goal category, less those deferred past ``t``."""
        return [o for o in graph.objects.values()
                if not o.rejected and o.category == self.goal.category
                and self.deferred.get(o.id, (-np.inf, 0))[0] <= t]

    def defer(self, graph: SceneGraph, node: ObjectNode, t: float) -> bool:
        """Put off a candidate the robot cannot reach yet (seen through a doorway into a
        room whose entrance is not mapped): the search goes on and the approach is tried
        again after ``DEFER_S``. Returns False, and the candidate is rejected, once it has
        been put off ``MAX_DEFERS`` times."""
        n = self.deferred.get(node.id, (0.0, 0))[1] + 1
        if n > MAX_DEFERS:
            self.reject(graph, node)
            return False
        self.deferred[node.id] = (t + DEFER_S, n)
        return True

    def reject(self, graph: SceneGraph, node: ObjectNode) -> None:
        """Not the goal (seen close up as something else, or given up on): never again."""
        graph.reject(node.id)
        self.verdicts[node.id] = False

    def release(self, t: float) -> bool:
        """Make every put-off candidate due now (there is nothing else left to do); False
        when none is waiting."""
        waiting = [k for k, (until, _) in self.deferred.items() if until > t]
        for k in waiting:
            self.deferred[k] = (t, self.deferred[k][1])
        return bool(waiting)

    def fallback(self, graph: SceneGraph) -> ObjectNode | None:
        """Once nothing is left to search: the candidate whose constraints came nearest to
        holding (its room's type the nearest to the one asked for, its relation's anchor the
        nearest), reconsidered once, since stopping at the likeliest instance beats giving
        up; None when there is none."""
        left = [(score, k) for k, score in self.unmet.items()
                if k in graph.objects and k not in self._fallen_back]
        if not left:
            return None
        _, best = max(left)
        self._fallen_back.add(best)
        self._relation_views.pop(best, None)
        graph.reconsider(best)
        self.verdicts[best] = True
        return graph.objects[best]

    def _relation_view(self, node: ObjectNode, graph: SceneGraph) -> dict[str, np.ndarray]:
        """The boxes a relation verdict on ``node`` was decided from: its own and those of
        the anchors within ``RECHECK_RANGE`` of it."""
        cats = {c.value for c in self.goal.constraints if c.kind == "relation"}
        info = object_info(node)
        view = {node.id: _box(node)}
        for o in graph.objects.values():
            if o.category in cats and o.id != node.id and \
                    gap_2d(info, object_info(o)) <= RECHECK_RANGE:
                view[o.id] = _box(o)
        return view

    def _better_view(self, node_id: str, instances: dict[str, ObjectInstance]) -> bool:
        """Whether the candidate's best view has grown ``REREAD_GROWTH`` times since its
        attribute was read: a colour read from a far, few-pixel first view mixes in what
        lies behind the object."""
        inst = instances.get(node_id)
        at = self._read_at.get(node_id)
        return inst is not None and at is not None and \
            inst.best_pixels >= REREAD_GROWTH * max(at, 1)

    def recheck(self, graph: SceneGraph,
                instances: dict[str, ObjectInstance] | None = None) -> list[str]:
        """Candidates rejected by a relation alone whose view has changed since (an anchor
        found later, or grown from a partial first view: a cushion judged not on an armchair
        whose seat was half seen), and candidates rejected by an attribute read from a view
        since bettered, are candidates again, to be verified anew; their ids."""
        again = []
        for k in [k for k in self._read_at if self.verdicts.get(k) is False]:
            node = graph.objects.get(k)
            if node is not None and self._better_view(k, instances or {}) and \
                    k not in self._fallen_back:
                self.verdicts.pop(k, None)
                self.unmet.pop(k, None)
                self._relation_views.pop(k, None)
                graph.reconsider(k)
                again.append(k)
        for k, before in list(self._relation_views.items()):
            node = graph.objects.get(k)
            if node is None:
                del self._relation_views[k]
                continue
            now = self._relation_view(node, graph)
            if now.keys() - before.keys() or any(
                    np.abs(now[i] - before[i]).max() >= RECHECK_MOVE
                    for i in now.keys() & before.keys()):
                del self._relation_views[k]
                self.verdicts.pop(k, None)
                self.unmet.pop(k, None)
                graph.reconsider(k)
                again.append(k)
        return again

    def verify(self, node: ObjectNode, graph: SceneGraph,
               instances: dict[str, ObjectInstance]) -> bool | None:
        """True or False once decided; None when a room constraint waits for the room type."""
        if node.id in self.verdicts:
            return self.verdicts[node.id]
        info = object_info(node, instances.get(node.id))
        unmet: set[str] = set()
        near = 1.0
        for c in self.goal.constraints:
            if c.kind == "attribute":
                attr = c.relation or "color"
                if attr not in node.attributes or self._better_view(node.id, instances):
                    graph.set_attribute(node.id, attr,
                                        self.reasoner.object_attribute(info, attr).value)
                    inst = instances.get(node.id)
                    self._read_at[node.id] = inst.best_pixels if inst is not None else 0
                if node.attributes[attr] != c.value:
                    unmet.add(c.kind)
                    near *= 0.1
            elif c.kind == "relation":
                others = [o for o in graph.objects.values()
                          if o.category == c.value and o.id != node.id]
                holds = False
                for other in sorted(others, key=lambda o: np.linalg.norm(
                        np.subtract(o.center, node.center))):
                    if self._relation(info, object_info(other, instances.get(other.id)),
                                      c.relation or "near"):
                        graph.relate(node.id, other.id, c.relation or "near")
                        holds = True
                        break
                if not holds and len(others) == 0:
                    return None
                if not holds:
                    unmet.add(c.kind)
                    # The nearer the nearest anchor, the likelier a misjudged relation.
                    d = min(float(np.linalg.norm(np.subtract(o.center, node.center)))
                            for o in others)
                    near *= 0.5 / (1.0 + d)
            elif c.kind == "room":
                room = graph.rooms.get(node.room or "")
                if room is not None:
                    self.typing.settle(graph, room.id)
                if room is None or room.type == "unknown":
                    return None
                # A room's type firms up as its objects turn up: until the room is covered,
                # an unsure type decides nothing, and a mismatch waits for the last word.
                final = room.state == "covered"
                if room.type_confidence < ROOM_SURE and not final:
                    return None
                match = self.reasoner.room_match(room.type, c.value)
                holds = match >= 0.75
                if not holds and not final:
                    return None
                if not holds:
                    unmet.add(c.kind)
                    near *= match
        self.verdicts[node.id] = not unmet
        if unmet:
            self.unmet[node.id] = near
            graph.reject(node.id)
            if unmet == {"relation"}:
                self._relation_views[node.id] = self._relation_view(node, graph)
        return not unmet


def _box(node: ObjectNode) -> np.ndarray:
    c, h = np.asarray(node.center, dtype=float), np.asarray(node.size, dtype=float) / 2
    return np.concatenate([c - h, c + h])


def box_window(grid: GridSpec, node: ObjectNode, pad: float) -> tuple[slice, slice]:
    """Grid rows and columns of the object's box footprint grown by ``pad``, clipped to the
    grid: the only cells the approach searches need to look at."""
    c, half = np.asarray(node.center[:2]), np.asarray(node.size[:2]) / 2 + pad
    r0, c0 = grid.to_index(c - half)
    r1, c1 = grid.to_index(c + half)
    return (slice(max(int(r0), 0), min(int(r1) + 1, grid.rows)),
            slice(max(int(c0), 0), min(int(c1) + 1, grid.cols)))


def window_clearance(occupied: np.ndarray, rows: slice, cols: slice, upto: float,
                     resolution: float) -> np.ndarray:
    """Distance (m) from each cell of the window to the nearest occupied cell, exact wherever
    it is at most ``upto`` (beyond that, no less than ``upto``): the distance transform of
    the window grown by ``upto`` and two cells, not of the whole map."""
    if not occupied.any():
        return (distance_transform(~occupied) * resolution)[rows, cols]
    rows = slice(*rows.indices(occupied.shape[0])[:2])
    cols = slice(*cols.indices(occupied.shape[1])[:2])
    pad = int(np.ceil(upto / resolution)) + 2
    r0, c0 = max(rows.start - pad, 0), max(cols.start - pad, 0)
    r1 = min(rows.stop + pad, occupied.shape[0])
    c1 = min(cols.stop + pad, occupied.shape[1])
    around = occupied[r0:r1, c0:c1]
    inner = (slice(rows.start - r0, rows.stop - r0), slice(cols.start - c0, cols.stop - c0))
    if not around.any():
        return np.full((rows.stop - rows.start, cols.stop - cols.start), np.inf)
    return (distance_transform(~around) * resolution)[inner]


def box_gap(node: ObjectNode, xy: np.ndarray) -> np.ndarray:
    """2D distance from each point (N x 2) to the object's box footprint (0 inside)."""
    lo = np.asarray(node.center[:2]) - np.asarray(node.size[:2]) / 2
    hi = np.asarray(node.center[:2]) + np.asarray(node.size[:2]) / 2
    return np.linalg.norm(np.maximum(0, np.maximum(lo - xy, xy - hi)), axis=-1)


def stop_tolerance(node: ObjectNode, goal: np.ndarray) -> float:
    """How far from an approach pose the robot may stop and still be within ``REACH`` of
    the box, keeping ``BOX_ERROR`` in hand for the estimate: 0.1 m for a pose next to the
    object, 0.05 m for one near the edge of reach (a cup at the back of a deep counter, an
    armchair between two sofas whose fused box is 0.14 m too big at the near corner)."""
    return float(np.clip(REACH - BOX_ERROR - box_gap(node, goal), 0.05, 0.1))


def in_reach(grid: GridSpec, free: np.ndarray, occupied: np.ndarray, top: np.ndarray | None,
             node: ObjectNode, xy: np.ndarray, goal: np.ndarray) -> bool:
    """The robot at ``xy`` is already as near the box as the approach pose ``goal`` and has
    the object in sight: it may stop short of the pose. Coming from the far side, the pose's
    tolerance circle alone would let it stop that much further away."""
    if box_gap(node, xy) > box_gap(node, goal) + 0.03:
        return False
    see = sight_map(grid, free, occupied, top, node)
    return bool(line_of_sight(see, grid, xy[None], np.asarray(node.center[:2])[None],
                              grid.resolution * 0.8)[0])


def sight_map(grid: GridSpec, free: np.ndarray, occupied: np.ndarray, top: np.ndarray | None,
              node: ObjectNode) -> np.ndarray:
    """Cells a line of sight to the object may cross: all but occupied cells that stand in
    the way. The object's own cells (its box grown by one cell, no more, or the wall a
    mirror hangs on would be seen through) do not; nor does furniture lower than the box
    centre the line aims at (the counter under a cup: the camera looks over it, even when
    the cup's box, fused from a far view, sinks into the counter); walls and other tall
    cells (observed top at least ``TALL``) always do, so a mirror on the far side of a wall
    is not "seen" from this side."""
    see = free | ~occupied
    see[box_window(grid, node, grid.resolution)] = True
    if top is not None:
        see |= top < min(node.center[2] + 0.03, TALL)
    return see


def approach_pose(grid: GridSpec, free: np.ndarray, occupied: np.ndarray, node: ObjectNode,
                  robot: np.ndarray, radius: float, top: np.ndarray | None = None,
                  detour: float = DETOUR_WEIGHT, need_sight: bool = True,
                  min_gap: float = 0.0) -> np.ndarray | None:
    """A free cell within ``REACH`` of the object's box footprint, with clearance for the
    robot and line of sight to the box centre (``sight_map``; ``top``: the map's observed
    top height per cell): the one nearest the box, with a small charge (``detour`` per
    metre) for distance from the robot. None when no such cell is mapped (``need_sight``
    off: any cell within reach will do). ``min_gap``: no nearer to the box than this (a
    camera's minimum range).

    Nearest the box rather than nearest the robot, because the box is an estimate: a chair
    half hidden behind a desk is fused 0.3 m off, and a pose at the far edge of reach then
    ends outside it. The clearance is tried comfortable first, then as tight as the local
    planner's squeeze tier still drives (an armchair wedged between a sofa and a cabinet).
    """
    rows, cols = box_window(grid, node, REACH + radius)
    r0, c0 = rows.start, cols.start
    rr, cc = np.nonzero(free[rows, cols])
    if len(rr) == 0:
        return None
    xy = grid.to_world(rr + r0, cc + c0)
    clearance = window_clearance(occupied, rows, cols, radius + max(APPROACH_MARGINS),
                                 grid.resolution)
    room = clearance[rr, cc] - radius
    gap = box_gap(node, xy)
    see = sight_map(grid, free, occupied, top, node)
    for margin in APPROACH_MARGINS:
        ok = (gap <= REACH) & (gap >= min_gap) & (room > margin)
        if not ok.any():
            continue
        pts = xy[ok]
        centre = np.broadcast_to(np.asarray(node.center[:2]), pts.shape)
        keep = line_of_sight(see, grid, pts, centre, grid.resolution * 0.8)
        if not keep.any():
            if need_sight:
                continue
            keep = np.ones(len(pts), dtype=bool)
        score = gap[ok][keep] + detour * np.linalg.norm(pts[keep] - robot, axis=1)
        return pts[keep][int(np.argmin(score))]
    return None


def closer_pose(grid: GridSpec, free: np.ndarray, occupied: np.ndarray, node: ObjectNode,
                robot: np.ndarray, radius: float, top: np.ndarray | None = None,
                seen_from: np.ndarray | None = None, min_gap: float = 0.0
                ) -> np.ndarray | None:
    """Where to go when no approach pose is mapped yet (the object was seen from afar, or
    over a wall): a cell of the approach ring that is not known to be blocked, unknown ones
    included, chosen mostly by nearness to the robot, in sight of the object if any is.
    Driving there maps the floor round the object.

    ``seen_from`` (K x 2): where the object was seen from. Unknown space also lies behind
    the object (outside the building, behind the wall a mirror hangs on); only cells nearer
    one of those places than the object is are offered, which keeps to the seen side."""
    open_ = free | ~occupied
    if seen_from is not None and len(seen_from):
        c = np.asarray(node.center[:2])
        rows, cols = box_window(grid, node, REACH + radius)
        rr, cc = np.mgrid[rows, cols]
        xy = grid.to_world(rr.ravel(), cc.ravel())
        v = np.asarray(seen_from, dtype=float)
        nearer = np.linalg.norm(xy[:, None] - v[None], axis=2) < np.linalg.norm(v - c, axis=1)
        side = np.zeros(grid.shape, dtype=bool)
        side[rows, cols] = nearer.any(axis=1).reshape(rr.shape)
        open_ &= side
    return approach_pose(grid, open_, occupied, node, robot, radius, top, detour=1.0,
                         need_sight=False, min_gap=min_gap)
