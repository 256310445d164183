"""``RoomPolicy``: rooms as the unit of decision (paper Sec. IV-B).

Early-stop mode: while room i is explored and something is seen in another uncovered room j,
the reasoner says stay or switch (each room is put to it at most ``max_early_stop`` times);
what room i shows is also weighed against the nearest uncovered room nothing is seen in yet,
so that a room that reads as a poor place for the goal is left for the unseen building, and
again as the share of room i searched since it became current passes each milestone (half,
three quarters), the reasoner told that share: a large classroom covered desk by desk for a
printer was, halfway through, a poorer bet than the unseen office next door.
Room-query mode: when room i is covered without the target, the reasoner picks among the
uncovered rooms. The contexts are built from the scene graph only.

Where no room is unseen, the unexplored part of the building stands for one (``UNEXPLORED``:
a room with nothing seen in it, at the nearest edge of the map that opens onto unknown
space): a building's rooms appear only as the robot comes near them, so once the rooms
round the start all show something, a poor one among them (a restroom, for a microwave)
was otherwise weighed only against the others, and the robot covered them one by one
while the pantry lay unseen down the corridor.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from sysnav.planning.contexts import room_info
from sysnav.reasoning.protocol import UNEXPLORED, ObjectInfo, Reasoner, RoomInfo
from sysnav.scene.graph import RoomNode, SceneGraph
from sysnav.types import Goal


@dataclass(frozen=True)
class RoomPolicyConfig:
    """``max_early_stop``: questions a room is put to, each when it shows new categories.
    One: of 91 second questions over 50 ``constraints`` episodes, 5 switched rooms, and
    without them SR was the same and SPL 0.002 lower (0.7 fewer calls an episode); in
    ``house-21`` SPL went up 0.005."""

    early_stop: bool = True
    max_early_stop: int = 1
    # A new glimpse of the goal at least this confident is news beyond ``max_early_stop``
    # (None: never), measured with the fusion's bearings (0.5).
    reask_glimpse: float | None = None
    # The current room is weighed against the rest again as the share of it searched since
    # it became current (``RoomPolicy.searched``) passes each of these, whatever it shows: a
    # room searched halfway without the target is a poorer bet than it looked on entry.
    coverage_milestones: tuple[float, ...] = (0.5, 0.75)
    # Where no room is unseen, the unexplored part of the building stands for one
    # (``UNEXPLORED``). Off: 949c0f7's policy, which weighed the rooms of the graph alone.
    unexplored: bool = True
    # Walking into the unexplored, which opening: the reasoner's choice among the open
    # frontiers, each described by what is seen round it (asked when the walk begins and
    # when the chosen opening is gone), or the nearest (False).
    opening_query: bool = False
    # Corridors and hallways (``sysnav.scene.rooms.is_passage``) are walked through on the way
    # to rooms, not searched: they are never the room to cover or to choose. Off: every room
    # of the graph is searched alike, as up to this option.
    passages: bool = True


class RoomPolicy:
    def __init__(self, reasoner: Reasoner, goal: Goal,
                 config: RoomPolicyConfig = RoomPolicyConfig()) -> None:
        self.reasoner = reasoner
        self.goal = goal
        self.config = config
        self.current: str | None = None
        # Per room, the glimpses of the goal: detections not confirmed yet (set by the agent).
        self.glimpses: dict[str, list[ObjectInfo]] = {}
        # Per room, the categories seen there at each early-stop question put about it.
        self._asked: dict[str, list[frozenset[str]]] = {}
        # Per current room, what it showed each time it was weighed against an unseen room.
        self._asked_unseen: dict[str, list[frozenset[str]]] = {}
        # Per current room, the coverage milestones it was weighed at, and its covered share
        # when it first was the current room.
        self._milestones: dict[str, int] = {}
        self._entry: dict[str, float] = {}
        # A room's covered share (set by the mid level that tracks coverage).
        self.coverage: Callable[[str], float] | None = None
        # Where the map opens onto unknown space nearest the robot (set by the mid level;
        # None when nothing is left unexplored).
        self.beyond: Callable[[np.ndarray], np.ndarray | None] | None = None

    def _info(self, graph: SceneGraph, room: RoomNode, robot: np.ndarray) -> RoomInfo:
        """The room as the reasoner is told of it; a room that has been the current one
        with the share of it searched since (the current room and one left halfway alike,
        or the robot is sent back and forth between two half-searched rooms, each reading
        the better bet while the other is the one being searched)."""
        searched = self.searched(room.id) if room.id in self._entry or \
            room.id == self.current else None
        return room_info(graph, room, robot, self.glimpses.get(room.id), searched)

    def _unexplored(self, robot: np.ndarray) -> RoomInfo | None:
        """The unexplored part of the building as a room with nothing seen in it, at the
        nearest place the map opens onto unknown space (None when there is none)."""
        if not self.config.unexplored or self.beyond is None:
            return None
        at = self.beyond(robot)
        if at is None:
            return None
        return RoomInfo(UNEXPLORED, distance=float(np.linalg.norm(np.asarray(at) - robot)),
                        centroid=(float(at[0]), float(at[1])))

    def searched(self, rid: str) -> float | None:
        """The share of the room covered since it first became the current room, of what
        was left then. What a glance from the doorway or the start covered does not count:
        a small object is missed from across a room (an office seen 89% covered from the
        start, its trash can found only once the robot moved), and counting the glance
        made the robot leave it."""
        if self.coverage is None:
            return None
        f = self.coverage(rid)
        f0 = self._entry.setdefault(rid, f)
        return 0.0 if f0 >= 1.0 else float(np.clip((f - f0) / (1.0 - f0), 0.0, 1.0))

    def on_news(self, graph: SceneGraph, new_rooms: list[str], robot: np.ndarray) -> bool:
        """Early stop, when there is something to judge a room by; returns True when the
        policy switched. An uncovered room other than the current one is put to the reasoner
        once an object has been seen in it (a room is almost always empty when it first
        appears, a doorway glimpsed from across the current room, and a question then would
        be about nothing), and again when new categories turn up there, up to
        ``max_early_stop`` times; rooms that appeared at this update (``new_rooms``) are
        asked about first."""
        if not self.config.early_stop:
            return False
        if self.current == UNEXPLORED:
            return self._from_the_unexplored(graph, new_rooms, robot)
        if self.current not in graph.rooms:
            return False
        cur = graph.rooms[self.current]
        for room in self._with_news(graph, new_rooms):
            verdict = self.reasoner.early_stop(self._info(graph, cur, robot),
                                               self._info(graph, room, robot), self.goal)
            if verdict.switch:
                self.current = room.id
                return True
        return self._against_the_unseen(graph, robot)

    def _with_news(self, graph: SceneGraph, new_rooms: list[str]) -> Iterator[RoomNode]:
        """The uncovered rooms other than the current one that show something new since
        they were last put to the reasoner (within ``max_early_stop``), those new at this
        update first; each is counted as asked about as it is handed out."""
        for rid in dict.fromkeys(list(new_rooms) + sorted(graph.rooms)):
            room = graph.rooms.get(rid)
            asked = self._asked.get(rid, [])
            if room is None or room.state == "covered" or rid == self.current:
                continue
            cats = self._seen(graph, rid)
            if not cats or (asked and asked[-1] == cats):
                continue
            if len(asked) >= self.config.max_early_stop and not self._new_glimpse(rid, asked):
                continue
            self._asked[rid] = asked + [cats]
            yield room

    def _against_the_unseen(self, graph: SceneGraph, robot: np.ndarray) -> bool:
        """Early stop against the nearest room nothing has been seen in yet (where there is
        none, against the unexplored part of the building, ``_unexplored``), asked when
        what the current room shows changes (``max_early_stop`` times a room), and when the
        share of it searched passes a milestone while it holds no candidate (against the
        nearest room not half covered when every room shows something and nothing is left
        unexplored). Only rooms with
        something seen in them were put to the reasoner before, so a room that read as a
        poor place for the goal on entry was still covered in full whenever the rest of the
        building was unseen."""
        cur = graph.rooms[self.current]
        cats = self._seen(graph, self.current)
        asked = self._asked_unseen.get(self.current, [])
        news = bool(cats) and len(asked) < self.config.max_early_stop and \
            not (asked and asked[-1] == cats)
        stage = self._stage(self.current)
        staged = stage > self._milestones.get(self.current, 0) and not any(
            o.category == self.goal.category for o in graph.objects_in(self.current))
        if not news and not staged:
            return False
        others = [r for r in graph.rooms.values() if r.state != "covered" and
                  r.id != self.current]
        unseen = [r for r in others if not self._seen(graph, r.id)]
        # Against a room mostly covered already the question is about nothing.
        fresh = [r for r in others if self.coverage is None or
                 self.coverage(r.id) < self.config.coverage_milestones[0]]
        beyond = self._unexplored(robot) if not unseen else None
        if news and unseen:
            pool = unseen
        elif beyond is not None:
            pool = []
        elif staged:
            pool = [r for r in unseen if r in fresh] or fresh
        else:
            pool = []
        if not pool and beyond is None:
            return False
        if news:
            self._asked_unseen[self.current] = asked + [cats]
        self._milestones[self.current] = max(stage, self._milestones.get(self.current, 0))
        if pool:
            room = min(pool, key=lambda r: (float(np.linalg.norm(np.asarray(r.centroid) -
                                                                 robot)), r.id))
            there = self._info(graph, room, robot)
        else:
            there = beyond
        verdict = self.reasoner.early_stop(self._info(graph, cur, robot), there, self.goal)
        if verdict.switch:
            self.current = there.id
            if there.id == UNEXPLORED:
                # Heading there, the room just left would be put as the room to search
                # against going on: the same question the other way round.
                self._asked[cur.id] = self._asked.get(cur.id, []) + [cats]
        return verdict.switch

    def _from_the_unexplored(self, graph: SceneGraph, new_rooms: list[str],
                             robot: np.ndarray) -> bool:
        """While the robot heads into the unexplored, a room that shows something new (once
        each, up to ``max_early_stop`` times) is put to the reasoner as the room to search,
        the unexplored as the room to switch to: the robot turns into the room unless the
        reasoner would rather go on. A room first seen through its doorway shows a thing or
        two, which read a little poorer than a room unseen, and asked the other way round
        the robot drove past every room of a building without searching one."""
        cur = self._unexplored(robot)
        if cur is None:
            return False
        for room in self._with_news(graph, new_rooms):
            verdict = self.reasoner.early_stop(self._info(graph, room, robot), cur, self.goal)
            if not verdict.switch:
                self.current = room.id
                # Chosen over the unexplored: what it shows now is not news against it.
                self._asked_unseen[room.id] = self._asked_unseen.get(room.id, []) + \
                    [self._seen(graph, room.id)]
                return True
        return False

    def _stage(self, rid: str) -> int:
        """How many coverage milestones the room has passed (by ``searched``)."""
        f = self.searched(rid)
        return 0 if f is None else sum(f >= m for m in self.config.coverage_milestones)

    def _new_glimpse(self, rid: str, asked: list[frozenset[str]]) -> bool:
        """Whether the room shows a glimpse of the goal at least ``reask_glimpse``
        confident that it did not show when last asked about: news put to the reasoner
        beyond ``max_early_stop``, since a room weighed and left before the goal was
        glimpsed in it would otherwise never be weighed again. Weaker glimpses are mostly
        false ones (``PriorReasoner.glimpse_weight``)."""
        floor = self.config.reask_glimpse
        if floor is None or not asked:
            return False
        strong = {f"glimpsed {o.id}" for o in self.glimpses.get(rid, [])
                  if o.confidence >= floor}
        return bool(strong - asked[-1])

    def _seen(self, graph: SceneGraph, rid: str) -> frozenset[str]:
        """What a room shows: the categories of its objects and its glimpses."""
        return frozenset([o.category for o in graph.objects_in(rid)] +
                         [f"glimpsed {o.id}" for o in self.glimpses.get(rid, [])])

    def choose_next(self, graph: SceneGraph, robot: np.ndarray,
                    trajectory: np.ndarray | None = None) -> str | None:
        """Room query over the uncovered rooms and, when no room is unseen, the unexplored
        (None when every room is covered)."""
        cands = [r for r in graph.rooms.values() if r.state != "covered"]
        if not cands:
            return None
        infos = [self._info(graph, r, robot) for r in cands]
        beyond = self._unexplored(robot) if all(self._seen(graph, r.id) for r in cands) \
            else None
        if beyond is not None:
            infos.append(beyond)
        if len(infos) == 1:
            self.current = cands[0].id
            return self.current
        choice = self.reasoner.room_query(infos, self.goal, trajectory)
        known = choice.room_id in graph.rooms or (beyond is not None and
                                                  choice.room_id == UNEXPLORED)
        self.current = choice.room_id if known else cands[0].id
        return self.current
