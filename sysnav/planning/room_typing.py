"""``RoomTyping``: a room's type asked of the reasoner when a decision needs it.

Room types are room-level knowledge (paper Sec. IV-A, a room node's category), and each
question costs a VLM user seconds and money. Typing every room whenever a new kind of object
turned up in it asked 12 times an episode in 3.7 rooms (``house-21``), most of them about
rooms half seen through a doorway, whose answers the next object overturned, and no decision
read them: the early-stop and room-query questions show a room's objects. So a room is typed
when a room constraint is checked against a candidate in it, and asked again only once it
has been covered since the last answer or its kinds of object have doubled.
"""

from __future__ import annotations

import numpy as np

from sysnav.planning.contexts import room_info
from sysnav.reasoning.protocol import Reasoner
from sysnav.scene.graph import SceneGraph


class RoomTyping:
    def __init__(self, reasoner: Reasoner) -> None:
        self.reasoner = reasoner
        # Per room: the kinds of object it held and whether it was covered, at the last answer.
        self._asked: dict[str, tuple[frozenset[str], bool]] = {}

    def settle(self, graph: SceneGraph, room_id: str) -> bool:
        """Ask the room's type when its evidence is new enough; True when it was asked. A
        room typed before this typing began (by an earlier goal's search, or given with the
        map) keeps its type until its evidence changes."""
        room = graph.rooms.get(room_id)
        if room is None:
            return False
        kinds = frozenset(o.category for o in graph.objects_in(room_id))
        covered = room.state == "covered"
        last = self._asked.get(room_id)
        if last is None and room.type != "unknown":
            self._asked[room_id] = last = (kinds, covered)
        if not due(kinds, covered, last):
            return False
        ans = self.reasoner.room_category(room_info(graph, room, np.zeros(2)))
        graph.set_room_type(room_id, ans.type, ans.confidence)
        self._asked[room_id] = (kinds, covered)
        return True


def due(kinds: frozenset[str], covered: bool, last: tuple[frozenset[str], bool] | None
        ) -> bool:
    """Whether a room holding ``kinds`` of object should be typed, given what it held and
    whether it was covered at the last answer (``last``)."""
    if not kinds:
        return False
    if last is None:
        return True
    before, was_covered = last
    if kinds == before:
        return False
    return (covered and not was_covered) or len(kinds) >= 2 * len(before)
