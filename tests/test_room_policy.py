"""The room policy: which rooms are put to the reasoner, how often, and what a verdict does."""

from __future__ import annotations

import numpy as np

from sysnav.planning.room_policy import RoomPolicy, RoomPolicyConfig
from sysnav.reasoning.protocol import EarlyStop, ObjectInfo, RoomChoice, RoomInfo
from sysnav.scene.graph import ObjectNode, RoomNode, SceneGraph
from sysnav.types import Goal

GOAL = Goal("toilet", [], "toilet")


class ScriptedReasoner:
    """Answers every early stop with ``switch`` and every room query with ``pick``; keeps
    what it was asked."""

    def __init__(self, switch: bool, pick: str = "") -> None:
        self.switch, self.pick = switch, pick
        self.asked: list[tuple[str, str]] = []
        self.news: list[dict] = []
        self.queried: list[list[str]] = []

    def early_stop(self, current: RoomInfo, new: RoomInfo, goal: Goal) -> EarlyStop:
        self.asked.append((current.id, new.id))
        self.news.append(new.summary())
        return EarlyStop(self.switch, "scripted")

    def room_query(self, candidates: list[RoomInfo], goal: Goal,
                   trajectory: np.ndarray | None = None) -> RoomChoice:
        self.queried.append([r.id for r in candidates])
        return RoomChoice(self.pick, "scripted", {})


def _graph() -> SceneGraph:
    g = SceneGraph()
    for rid, state in (("a", "exploring"), ("b", "unvisited"), ("c", "unvisited"),
                       ("d", "covered")):
        g.rooms[rid] = RoomNode(rid, np.zeros(0, dtype=np.int64), np.zeros((0, 2)),
                                state=state, centroid=(float(ord(rid) - 97), 0.0))
    return g


def _see(g: SceneGraph, rid: str, category: str) -> None:
    oid = f"obj_{len(g.objects)}"
    g.objects[oid] = ObjectNode(oid, category, 0.9, (0.0, 0.0, 0.5), (0.5, 0.5, 0.5),
                                room=rid)


def test_each_room_is_put_to_the_reasoner_at_most_max_early_stop_times():
    g = _graph()
    for rid in g.rooms:
        _see(g, rid, "sink")
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL, RoomPolicyConfig(max_early_stop=2))
    policy.current = "a"
    for cat in ("towel", "mirror", "bathtub"):
        assert not policy.on_news(g, ["b", "zz"], np.zeros(2))
        _see(g, "b", cat)
    # Never the room the robot is in, a covered room or a room the graph no longer holds;
    # rooms with no news are not asked about twice.
    assert reasoner.asked == [("a", "b"), ("a", "c"), ("a", "b")]


def test_a_switch_makes_the_new_room_current_and_no_early_stop_mode_asks_nothing():
    g = _graph()
    for rid in ("b", "c"):
        _see(g, rid, "sink")
    policy = RoomPolicy(ScriptedReasoner(switch=True), GOAL)
    policy.current = "a"
    assert policy.on_news(g, ["c"], np.zeros(2))
    assert policy.current == "c", "a room new at this update is asked about first"
    off = RoomPolicy(ScriptedReasoner(switch=True), GOAL, RoomPolicyConfig(early_stop=False))
    off.current = "a"
    assert not off.on_news(g, ["b"], np.zeros(2)) and off.current == "a"
    assert off.reasoner.asked == []


def test_the_room_query_offers_only_uncovered_rooms_and_asks_nothing_when_one_is_left():
    g = _graph()
    reasoner = ScriptedReasoner(switch=False, pick="c")
    policy = RoomPolicy(reasoner, GOAL)
    assert policy.choose_next(g, np.zeros(2)) == "c"
    assert reasoner.queried == [["a", "b", "c"]]
    # An answer naming no room of the graph falls back to the first candidate.
    reasoner.pick = "nowhere"
    assert policy.choose_next(g, np.zeros(2)) == "a"
    for rid in ("a", "b"):
        g.rooms[rid].state = "covered"
    assert policy.choose_next(g, np.zeros(2)) == "c" and len(reasoner.queried) == 2
    g.rooms["c"].state = "covered"
    assert policy.choose_next(g, np.zeros(2)) is None


def test_a_room_is_asked_about_once_something_is_seen_in_it_and_again_on_news():
    """An empty new room is not worth a question; the first object seen there is, a second
    category is again, the same categories seen again are not, and ``max_early_stop``
    still bounds it."""
    g = _graph()
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL, RoomPolicyConfig(max_early_stop=2))
    policy.current = "a"
    assert not policy.on_news(g, ["b"], np.zeros(2)) and reasoner.asked == []
    _see(g, "b", "sink")
    policy.on_news(g, [], np.zeros(2))
    policy.on_news(g, [], np.zeros(2))
    assert reasoner.asked == [("a", "b")]
    _see(g, "b", "sink")
    policy.on_news(g, [], np.zeros(2))
    assert reasoner.asked == [("a", "b")]
    _see(g, "b", "towel")
    _see(g, "d", "toilet")
    policy.on_news(g, [], np.zeros(2))
    _see(g, "b", "mirror")
    policy.on_news(g, [], np.zeros(2))
    assert reasoner.asked == [("a", "b"), ("a", "b")], "covered rooms and the budget hold"


def test_a_room_with_only_a_glimpse_of_the_goal_is_asked_about_with_the_glimpse():
    """A goal-category detection not confirmed yet is the only news a far room may offer;
    the reasoner is asked about that room and told of the glimpse, and a second glimpse
    there is news again."""
    g = _graph()
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL, RoomPolicyConfig(max_early_stop=2))
    policy.current = "a"
    glimpse = ObjectInfo("obj_9", "toilet", 0.55, (0.0, 0.0, 0.4), (0.5, 0.5, 0.8))
    policy.glimpses = {"c": [glimpse]}
    policy.on_news(g, [], np.zeros(2))
    policy.on_news(g, [], np.zeros(2))
    seen = reasoner.news
    assert [s["id"] for s in seen] == ["c"] and seen[0]["glimpsed"] == {"toilet": 0.55}
    assert seen[0]["objects"] == {}
    policy.glimpses = {"c": [glimpse, ObjectInfo("obj_10", "toilet", 0.4, (1.0, 0.0, 0.4),
                                                  (0.5, 0.5, 0.8))]}
    policy.on_news(g, [], np.zeros(2))
    assert [s["id"] for s in seen] == ["c", "c"]


def test_a_room_that_shows_something_is_weighed_against_the_nearest_unseen_room():
    """Once the current room shows something, it is put to the reasoner against the
    nearest uncovered room nothing is seen in yet (not a covered one), again when it shows
    more, within ``max_early_stop``; a switch makes the unseen room current."""
    g = _graph()
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL, RoomPolicyConfig(max_early_stop=2))
    policy.current = "a"
    robot = np.array([2.2, 0.0])
    assert not policy.on_news(g, [], robot) and reasoner.asked == []
    _see(g, "a", "bed")
    policy.on_news(g, [], robot)
    policy.on_news(g, [], robot)
    assert reasoner.asked == [("a", "c")], "c is nearer than b; d is covered"
    assert reasoner.news[0]["objects"] == {}
    for cat in ("nightstand", "wardrobe"):
        _see(g, "a", cat)
        policy.on_news(g, [], robot)
    assert reasoner.asked == [("a", "c"), ("a", "c")]
    switching = RoomPolicy(ScriptedReasoner(switch=True), GOAL)
    switching.current = "a"
    assert switching.on_news(g, [], robot) and switching.current == "c"
