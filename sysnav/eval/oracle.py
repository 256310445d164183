"""``OracleReasoner``: an upper bound for ablations that answers from the world's truth.

It lives with the scorer, not with the agent: it reads the world and the episode's targets.
Rooms the agent segmented are matched to world rooms by polygon overlap (or by centroid when
the agent has no polygon yet); objects to world objects by the nearest centre of the same
category. The unexplored part of the building holds the target when a target's world room is
held by none of the rooms in the agent's scene graph (``graph_rooms``, handed over by the
assembler).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from sysnav.eval.episodes import objects_near
from sysnav.reasoning.protocol import (UNEXPLORED, AttributeValue, DecisionLog, EarlyStop,
                                       ObjectInfo, RelationVerdict, RoomChoice, RoomInfo,
                                       RoomType, attribute_question, early_stop_question,
                                       relation_question, room_category_question,
                                       room_query_question)
from sysnav.sim.world import World
from sysnav.types import Goal


class OracleReasoner:
    name = "oracle"

    def __init__(self, world: World, target_ids: list[str],
                 graph_rooms: Callable[[], list[np.ndarray]] | None = None) -> None:
        self.world = world
        self.targets = [o for o in world.objects if o.id in set(target_ids)]
        self.target_rooms = {o.room for o in self.targets}
        self._rooms = world.room_by_id()
        # The outlines of the rooms in the agent's scene graph now; without them the
        # unexplored is judged by the world room at its opening.
        self.graph_rooms = graph_rooms
        self.log = DecisionLog()

    def reset(self, goal: Goal) -> None:
        self.log.clear()

    def world_room(self, room: RoomInfo) -> str | None:
        if room.polygon is not None and len(room.polygon) >= 3:
            mine = Polygon(room.polygon).buffer(0)
            best, area = None, 0.0
            for r in self.world.rooms:
                a = r.shape.intersection(mine).area
                if a > area:
                    best, area = r.id, a
            if best is not None:
                return best
        return self.world.room_at(*room.centroid)

    def _covers(self, area: BaseGeometry, rid: str) -> bool:
        """Whether the agent's floor ``area`` (a shapely geometry) overlaps world room
        ``rid`` by a third of it, or 1 m2."""
        room = self._rooms.get(rid)
        return room is not None and room.shape.intersection(area).area >= min(
            1.0, room.shape.area / 3)

    def _holds_target(self, room: RoomInfo) -> bool:
        """Whether the agent's room covers a target's world room. The agent's polygon is
        free floor: it stops short of a refrigerator against the wall, so testing the
        target's centre against it misses the room the target is in; overlap with the
        world room (a third of it, or 1 m2) does not. The unexplored holds a target that
        lies in a world room the rooms of the agent's graph do not cover."""
        if room.id == UNEXPLORED and self.graph_rooms is not None:
            held = shapely.union_all([Polygon(p).buffer(0) for p in self.graph_rooms()
                                      if p is not None and len(p) >= 3])
            return any(rid in self._rooms and not self._covers(held, rid)
                       for rid in self.target_rooms)
        if room.polygon is not None and len(room.polygon) >= 3:
            mine = Polygon(room.polygon).buffer(0)
            if any(self._covers(mine, rid) for rid in self.target_rooms):
                return True
            return any(mine.buffer(0.3).contains(shapely.Point(o.center[0], o.center[1]))
                       for o in self.targets)
        return self.world_room(room) in self.target_rooms

    def room_match(self, room_type: str, wanted: str) -> float:
        return 1.0 if room_type == wanted else 0.0

    def room_category(self, room: RoomInfo) -> RoomType:
        t0 = time.perf_counter()
        rid = self.world_room(room)
        rtype = self._rooms[rid].type if rid else "unknown"
        ans = RoomType(rtype, 1.0 if rid else 0.0)
        self.log.record("room_category", self.name, room_category_question(room),
                        {"room": room.id}, {"type": rtype}, ans, t0)
        return ans

    def early_stop(self, current: RoomInfo, new: RoomInfo, goal: Goal) -> EarlyStop:
        t0 = time.perf_counter()
        switch = self._holds_target(new) and not self._holds_target(current)
        ans = EarlyStop(switch, "truth")
        self.log.record("early_stop", self.name, early_stop_question(current, new, goal),
                        {"current": current.id, "new": new.id}, {"switch": switch}, ans, t0)
        return ans

    def room_query(self, candidates: list[RoomInfo], goal: Goal,
                   trajectory: np.ndarray | None = None) -> RoomChoice:
        t0 = time.perf_counter()
        holding = [r for r in candidates if self._holds_target(r)]
        pool = holding or candidates
        best = min(pool, key=lambda r: (r.distance, r.id))
        ans = RoomChoice(best.id, "truth")
        self.log.record("room_query", self.name, room_query_question(candidates, goal),
                        {"candidates": [r.id for r in candidates]}, {"room_id": best.id}, ans,
                        t0)
        return ans

    def _match(self, obj: ObjectInfo):
        same = [o for o in self.world.objects if o.category == obj.category] or self.world.objects
        return min(same, key=lambda o: float(np.hypot(o.center[0] - obj.center[0],
                                                      o.center[1] - obj.center[1])))

    def object_attribute(self, obj: ObjectInfo, attribute: str) -> AttributeValue:
        t0 = time.perf_counter()
        w = self._match(obj)
        value = w.color if attribute in ("color", "colour") else w.attributes.get(attribute)
        ans = AttributeValue(str(value) if value is not None else "unknown", 1.0)
        self.log.record("object_attribute", self.name, attribute_question(obj, attribute),
                        {"object": obj.id}, {"value": ans.value}, ans, t0)
        return ans

    def relation(self, a: ObjectInfo, b: ObjectInfo, relation: str,
                 images: list[np.ndarray] | None = None) -> RelationVerdict:
        t0 = time.perf_counter()
        wa, wb = self._match(a), self._match(b)
        if relation == "on":
            holds = wa.support == wb.id
        elif relation in ("near", "next_to"):
            holds = objects_near(wa, wb)
        else:
            holds = False
        ans = RelationVerdict(holds, 1.0)
        question = relation_question(a, b, relation)
        self.log.record("relation", self.name, question, question, {"holds": holds}, ans, t0)
        return ans
