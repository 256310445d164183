"""The room policy: which rooms are put to the reasoner, how often, and what a verdict does."""

from __future__ import annotations

import numpy as np

from sysnav.planning.room_policy import RoomPolicy, RoomPolicyConfig
from sysnav.reasoning.protocol import UNEXPLORED, EarlyStop, ObjectInfo, RoomChoice, RoomInfo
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
        self.current: list[dict] = []
        self.queried: list[list[str]] = []

    def early_stop(self, current: RoomInfo, new: RoomInfo, goal: Goal) -> EarlyStop:
        self.asked.append((current.id, new.id))
        self.news.append(new.summary())
        self.current.append(current.summary())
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


def test_a_glimpse_of_the_goal_is_news_beyond_the_questions_a_room_is_put_to():
    """A room already weighed as often as ``max_early_stop`` allows is not asked about
    again for a new category or a weak glimpse of the goal, but is for a confident new
    glimpse (building-0040: a book seen on a desk of the start room, at 0.6, after the
    room had been weighed and left)."""
    g = _graph()
    _see(g, "c", "sofa")
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL, RoomPolicyConfig(max_early_stop=1, reask_glimpse=0.5))
    policy.current = "a"
    policy.on_news(g, [], np.zeros(2))
    _see(g, "c", "chair")
    policy.on_news(g, [], np.zeros(2))
    assert [s["id"] for s in reasoner.news] == ["c"], "a new category: not asked again"
    weak = ObjectInfo("obj_7", "toilet", 0.4, (0.0, 0.0, 0.4), (0.5, 0.5, 0.8))
    policy.glimpses = {"c": [weak]}
    policy.on_news(g, [], np.zeros(2))
    assert len(reasoner.news) == 1, "a weak glimpse, mostly a false one: not asked again"
    policy.glimpses = {"c": [weak, ObjectInfo("bearing_0", "toilet", 0.6, (0.0, 0.0, 0.9),
                                              (0.0, 0.0, 0.0))]}
    policy.on_news(g, [], np.zeros(2))
    assert [s["id"] for s in reasoner.news] == ["c", "c"]
    assert reasoner.news[-1]["glimpsed"] == {"toilet": 0.6}
    policy.on_news(g, [], np.zeros(2))
    assert len(reasoner.news) == 2, "the same glimpse is not news twice"
    never = RoomPolicy(reasoner, GOAL, RoomPolicyConfig(max_early_stop=1))
    never.current = "a"
    never._asked = {"c": [frozenset({"sofa"})]}
    never.on_news(g, [], np.zeros(2))
    assert len(reasoner.news) == 2, "off by default"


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


def test_the_current_room_is_weighed_again_as_its_coverage_passes_each_milestone():
    """A room that shows nothing new is still put against the rest once half of what was
    left of it on entry, and again once three quarters, is covered without the target;
    against the nearest unseen room, or the nearest one not half covered when every room
    shows something; told how much it has searched. A room holding a candidate is not."""
    g = _graph()
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL)
    share = {"a": 0.2, "b": 0.6}
    policy.coverage = lambda rid: share.get(rid, 0.0)
    policy.current = "a"
    robot = np.array([2.2, 0.0])
    _see(g, "a", "bed")
    policy.on_news(g, [], robot)
    assert reasoner.asked == [("a", "c")]
    policy.on_news(g, [], robot)
    share["a"] = 0.55
    policy.on_news(g, [], robot)
    assert len(reasoner.asked) == 1, "0.35 of the 0.8 left on entry: not half yet"
    share["a"] = 0.62
    policy.on_news(g, [], robot)
    policy.on_news(g, [], robot)
    assert reasoner.asked == [("a", "c")] * 2
    assert reasoner.current[-1]["covered_fraction"] == 0.52  # 0.42 of the 0.8 left
    _see(g, "b", "sink")
    _see(g, "c", "sink")
    policy.on_news(g, [], robot)
    assert sorted(reasoner.asked[-2:]) == [("a", "b"), ("a", "c")], "news from both"
    reasoner.asked.clear()
    share["a"] = 0.8
    policy.on_news(g, [], robot)
    assert reasoner.asked == [("a", "c")], "b is more than half covered already"
    share["a"] = 0.95
    policy.on_news(g, [], robot)
    assert len(reasoner.asked) == 1, "two milestones, two questions"

    held = RoomPolicy(ScriptedReasoner(switch=False), GOAL)
    held.coverage = lambda rid: share.get(rid, 0.0)
    held.current = "b"
    _see(g, "b", "toilet")
    held.on_news(g, [], robot)
    share["b"] = 1.0
    asked = list(held.reasoner.asked)
    held.on_news(g, [], robot)
    assert held.reasoner.asked == asked, "a candidate is here: nothing to weigh"


def test_a_room_half_covered_without_the_target_reads_as_a_poorer_bet():
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner, uncovered_odds

    assert uncovered_odds(0.0) == 1.0 and uncovered_odds(1.0) == 0.0
    assert abs(uncovered_odds(0.5) - 2 / 3) < 1e-9
    prior = PriorReasoner(shared_encoder(), rooms="home")
    goal = Goal("toilet", [], "toilet")
    objs = [ObjectInfo(f"o{i}", c, 0.9, (0.0, 0.0, 0.5), (0.5, 0.5, 0.5))
            for i, c in enumerate(("sink", "towel"))]
    fresh = prior.relevance(RoomInfo("r", objects=objs), goal)
    half = prior.relevance(RoomInfo("r", objects=objs, coverage=0.5), goal)
    assert fresh > 0 and abs(half - fresh * 2 / 3) < 1e-6
    found = [*objs, ObjectInfo("o9", "toilet", 0.9, (0.0, 0.0, 0.4), (0.5, 0.5, 0.8))]
    assert prior.relevance(RoomInfo("r", objects=found, coverage=0.9), goal) > 1.0, \
        "a room where the goal is seen stays the place to be"


def test_a_room_left_halfway_is_told_of_as_half_searched():
    """Once the robot switches out of a room it has searched halfway, a question about that
    room says so, as it did while the room was the current one."""
    g = _graph()
    reasoner = ScriptedReasoner(switch=True)
    policy = RoomPolicy(reasoner, GOAL)
    share = {"a": 0.0}
    policy.coverage = lambda rid: share.get(rid, 0.0)
    policy.current = "a"
    robot = np.array([2.2, 0.0])
    policy.on_news(g, [], robot)
    share["a"] = 0.6
    assert policy.on_news(g, [], robot) and policy.current == "c"
    assert reasoner.current[-1]["covered_fraction"] == 0.6
    _see(g, "a", "bed")
    policy.on_news(g, [], robot)
    assert reasoner.asked[-1] == ("c", "a") and reasoner.news[-1]["covered_fraction"] == 0.6


def test_with_no_room_unseen_the_unexplored_stands_for_one():
    """Once every uncovered room shows something, a room that shows something new is
    weighed against the unexplored part of the building (a room with nothing seen in it
    where the map opens onto unknown space), a switch makes the unexplored current, and the
    room query offers it beside the rooms; with nothing left unexplored nothing changes."""
    g = _graph()
    for rid in ("b", "c"):
        _see(g, rid, "sofa")
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL)
    opening = np.array([9.0, 4.0])
    policy.beyond = lambda robot: opening
    policy.current = "a"
    assert not policy.on_news(g, [], np.zeros(2))
    assert reasoner.asked == [("a", "b"), ("a", "c")], "nothing in a yet: no news of it"
    reasoner.switch = True
    _see(g, "a", "bed")
    assert policy.on_news(g, [], np.zeros(2))
    assert reasoner.asked[-1] == ("a", UNEXPLORED) and policy.current == UNEXPLORED
    told = reasoner.news[-1]
    assert told["objects"] == {} and told["distance_m"] == round(float(np.hypot(9, 4)), 1)
    reasoner.pick = UNEXPLORED
    assert policy.choose_next(g, np.zeros(2)) == UNEXPLORED
    assert reasoner.queried[-1] == ["a", "b", "c", UNEXPLORED]
    policy.beyond = lambda robot: None
    reasoner.pick = "b"
    assert policy.choose_next(g, np.zeros(2)) == "b"
    assert reasoner.queried[-1] == ["a", "b", "c"]
    from sysnav.agents.config import SysNavConfig

    cfg = SysNavConfig().with_overrides(["room_policy.unexplored=false"]).room_policy
    off = RoomPolicy(reasoner, GOAL, cfg)
    off.beyond = lambda robot: opening
    assert off.choose_next(g, np.zeros(2)) == "b"
    assert reasoner.queried[-1] == ["a", "b", "c"], "switched off, it is never offered"


def _into_the_unexplored(reasoner: ScriptedReasoner) -> RoomPolicy:
    """A policy heading into the unexplored, which opens 5 m away."""
    policy = RoomPolicy(reasoner, GOAL)
    policy.beyond = lambda robot: np.array([5.0, 0.0])
    policy.current = UNEXPLORED
    return policy


def test_heading_into_the_unexplored_the_robot_turns_into_a_room_unless_told_to_go_on():
    """While the unexplored is current, a room that shows something new is put as the room
    to search against going on: kept when the reasoner would stay, passed by when it would
    switch; each room once per news, within ``max_early_stop``."""
    g = _graph()
    _see(g, "b", "sink")
    staying = ScriptedReasoner(switch=False)
    policy = _into_the_unexplored(staying)
    assert policy.on_news(g, ["b"], np.zeros(2)) and policy.current == "b"
    assert staying.asked == [("b", UNEXPLORED)]
    going = ScriptedReasoner(switch=True)
    on = _into_the_unexplored(going)
    assert not on.on_news(g, ["b"], np.zeros(2)) and on.current == UNEXPLORED
    assert not on.on_news(g, ["b"], np.zeros(2)) and going.asked == [("b", UNEXPLORED)]


def test_a_verdict_against_the_unexplored_is_not_asked_again_the_other_way_round():
    """A room just left for the unexplored is not put to the reasoner again as the robot
    heads there, nor is a room just entered from the unexplored weighed against it again on
    the same news: each was the same question the other way round, a second later."""
    g = _graph()
    for rid in ("b", "c"):
        _see(g, rid, "sofa")
    reasoner = ScriptedReasoner(switch=False)
    policy = RoomPolicy(reasoner, GOAL)
    policy.beyond = lambda robot: np.array([9.0, 4.0])
    policy.current = "a"
    policy.on_news(g, [], np.zeros(2))
    reasoner.switch = True
    _see(g, "a", "bed")
    assert policy.on_news(g, [], np.zeros(2)) and policy.current == UNEXPLORED
    asked = len(reasoner.asked)
    assert not policy.on_news(g, [], np.array([1.0, 0.0]))
    assert len(reasoner.asked) == asked and policy.current == UNEXPLORED

    g = _graph()
    for rid in ("a", "c"):
        g.rooms[rid].state = "covered"
    _see(g, "b", "sink")
    staying = ScriptedReasoner(switch=False)
    entering = _into_the_unexplored(staying)
    assert entering.on_news(g, ["b"], np.zeros(2)) and entering.current == "b"
    assert staying.asked == [("b", UNEXPLORED)]
    assert not entering.on_news(g, [], np.array([1.0, 0.0]))
    assert staying.asked == [("b", UNEXPLORED)], "b was just chosen over the unexplored"
    _see(g, "b", "towel")
    entering.on_news(g, [], np.array([1.0, 0.0]))
    assert staying.asked == [("b", UNEXPLORED)], "within max_early_stop"


def test_in_a_building_the_unexplored_outscores_an_unpromising_room_seen_through_its_door():
    """The unexplored part of a building stands for the rooms down the corridor, so the
    offline reasoner scores it above one room unseen (``BUILDING_UNEXPLORED``); heading
    into it for a mirror, an office seen through its doorway (a chair, a desk, a monitor)
    is passed by where the same reasoner without the bonus turned the robot into it, and a
    room unseen in the graph scores as before. In homes nothing changes (b10702-0004: the
    robot searched office after office on its way to the restrooms)."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import BUILDING_UNEXPLORED, PriorReasoner

    enc = shared_encoder()
    building = PriorReasoner(enc, rooms="building")
    flat = PriorReasoner(enc, rooms="building", unexplored_bonus=0.0)
    goal = Goal("mirror", [], "mirror")
    beyond = RoomInfo(UNEXPLORED, distance=2.0)
    assert abs(building.relevance(beyond, goal) - flat.relevance(beyond, goal) -
               BUILDING_UNEXPLORED) < 1e-9
    unseen = RoomInfo("room_9", distance=2.0)
    assert building.relevance(unseen, goal) == flat.relevance(unseen, goal)
    office = RoomInfo("room_2", objects=[
        ObjectInfo(f"o{i}", c, 0.9, (0.0, 0.0, 0.5), (0.5, 0.5, 0.5))
        for i, c in enumerate(("chair", "desk", "tv_monitor"))], distance=3.0)
    assert building.early_stop(office, beyond, goal).switch, "goes on down the corridor"
    assert not flat.early_stop(office, beyond, goal).switch, "turned into the office"
    assert PriorReasoner(enc, rooms="home").unexplored_bonus == 0.0
    assert PriorReasoner(enc, rooms="any").unexplored_bonus == 0.0
