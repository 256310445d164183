"""Target approach on hand-drawn maps: a pose is found within reach of objects the robot
cannot get close to, it hugs the estimated box rather than the robot's side, and a candidate
with no way to it is put off a few times before it is rejected."""

from __future__ import annotations

import numpy as np

from sysnav.grid import GridSpec
from sysnav.planning.exploration import line_of_sight
from sysnav.planning.targets import (MAX_DEFERS, REACH, TargetManager, approach_pose,
                                     box_gap, closer_pose, in_reach, sight_map, stop_tolerance)
from sysnav.scene.graph import ObjectNode, SceneGraph
from sysnav.types import Goal

RADIUS = 0.3


def _map(boxes: list[tuple[float, float, float, float, float]], w: float = 6.0,
         h: float = 4.0, margin: float = 0.3
         ) -> tuple[GridSpec, np.ndarray, np.ndarray, np.ndarray]:
    """A fully mapped w x h room with 2.4 m walls and the given occupied boxes (x0, x1, y0,
    y1, observed top): (grid, free, occupied, top)."""
    grid = GridSpec.covering(0.0, 0.0, w, h, 0.05, margin=margin)
    rr, cc = np.indices(grid.shape)
    xy = grid.to_world(rr.ravel(), cc.ravel()).reshape(grid.shape + (2,))
    x, y = xy[..., 0], xy[..., 1]
    occ = ~((x > 0) & (x < w) & (y > 0) & (y < h))
    top = np.where(occ, 2.4, 0.0).astype(np.float32)
    for x0, x1, y0, y1, z in boxes:
        box = (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        occ |= box
        top[box] = z
    return grid, ~occ, occ, top


def _node(center: tuple[float, float, float], size: tuple[float, float, float]) -> ObjectNode:
    return ObjectNode("obj_1", "cup", 0.9, center, size)


def test_a_cup_at_the_back_of_a_deep_counter_still_gets_a_pose_within_reach():
    """A 0.63 m counter along the wall, the cup 0.45 m in from its front edge: with the
    robot's clearance no cell is within 0.75 m of the cup, but one is within reach."""
    grid, free, occ, top = _map([(5.37, 6.0, 0.5, 2.5, 0.92)])
    cup = _node((5.82, 1.5, 0.96), (0.09, 0.09, 0.09))
    goal = approach_pose(grid, free, occ, cup, np.array([1.0, 1.0]), RADIUS, top)
    assert goal is not None
    gap = float(box_gap(cup, goal[None])[0])
    assert 0.75 < gap <= REACH
    assert gap + stop_tolerance(cup, goal) <= REACH + 1e-9
    assert abs(goal[1] - 1.5) < 0.3, "straight in front of the cup, not off to one side"


def test_the_pose_hugs_the_box_rather_than_the_robots_side():
    """A chair in the open, the robot 3 m to its left: the pose may cost a few steps more
    but stands next to the box, so a box estimated 0.3 m off still leaves it within reach."""
    grid, free, occ, top = _map([(3.8, 4.2, 1.8, 2.2, 0.9)])
    chair = _node((4.0, 2.0, 0.45), (0.5, 0.5, 0.9))
    robot = np.array([1.0, 2.0])
    goal = approach_pose(grid, free, occ, chair, robot, RADIUS, top)
    assert goal is not None
    assert float(box_gap(chair, goal[None])[0]) < 0.45
    assert goal[0] < 4.0, "on the robot's side of the chair"
    assert line_of_sight(free, grid, goal[None], np.array([[3.7, 2.0]]), 0.04)[0]


def test_a_mirror_on_the_far_side_of_a_wall_is_approached_from_its_own_side():
    """A wall at x = 3 with a doorway at the top, the mirror hung on its east face: a pose
    west of the wall is nearer the robot and within reach, but the mirror is not in sight
    from there. With the east room unmapped there is no approach pose yet, and the closer
    pose lies east of the wall."""
    grid, free, occ, top = _map([(2.9, 3.1, 0.0, 3.0, 2.4)])
    mirror = _node((3.13, 1.5, 1.5), (0.04, 0.6, 0.7))
    robot = np.array([1.0, 1.5])
    goal = approach_pose(grid, free, occ, mirror, robot, RADIUS, top)
    assert goal is not None and goal[0] > 3.1
    behind, further = np.array([2.55, 1.5]), goal + [0.35, 0.0]
    assert float(box_gap(mirror, behind[None])[0]) < float(box_gap(mirror, further[None])[0])
    assert not in_reach(grid, free, occ, top, mirror, behind, further), "near, out of sight"
    assert in_reach(grid, free, occ, top, mirror, goal + [0.0, 0.02], goal)
    rr, cc = np.indices(grid.shape)
    east = grid.to_world(rr.ravel(), cc.ravel())[:, 0].reshape(grid.shape) > 3.1
    free, occ = free & ~east, occ & ~east
    assert approach_pose(grid, free, occ, mirror, robot, RADIUS, top) is None
    closer = closer_pose(grid, free, occ, mirror, robot, RADIUS, top)
    assert closer is not None and closer[0] > 3.1


def test_the_closer_pose_stays_on_the_side_the_object_was_seen_from():
    """A mirror on the outer wall above a long low sofa, seen from inside: no floor inside
    is within reach, and the unknown space behind the half-mapped wall is. The closer pose
    must not send the robot round the outside of the building."""
    grid, free, occ, top = _map([(1.0, 5.0, 2.9, 4.0, 0.5)], margin=1.5)
    rr, cc = np.indices(grid.shape)
    behind = grid.to_world(rr.ravel(), cc.ravel())[:, 1].reshape(grid.shape) > 4.0
    free, occ = free & ~behind, occ & ~behind
    mirror = _node((3.0, 3.98, 1.5), (0.6, 0.04, 0.7))
    robot = np.array([3.0, 1.5])
    outside = closer_pose(grid, free, occ, mirror, robot, RADIUS, top)
    assert outside is not None and outside[1] > 4.0, "the trap this test is about"
    inside = closer_pose(grid, free, occ, mirror, robot, RADIUS, top, np.array([[2.0, 1.0]]))
    assert inside is None or inside[1] < 4.0


def test_a_candidate_with_no_way_to_it_is_put_off_then_rejected():
    graph = SceneGraph()
    node = _node((1.0, 1.0, 0.5), (0.1, 0.1, 0.1))
    graph.objects[node.id] = node
    targets = TargetManager(reasoner=None, goal=Goal("cup", text="cup"))
    assert not targets.release(0.0), "nothing put off yet"
    for k in range(MAX_DEFERS - 1):
        assert targets.defer(graph, node, t=10.0 * k)
        assert targets.candidates(graph, 10.0 * k + 1.0) == [], "put off for a while"
        assert targets.candidates(graph, 10.0 * k + 9.0) == [node], "then tried again"
    targets.defer(graph, node, t=50.0)
    assert targets.release(51.0), "nothing else left to do: try it now"
    assert targets.candidates(graph, 51.0) == [node]
    assert not targets.defer(graph, node, t=100.0)
    assert node.rejected and targets.candidates(graph, 1e9) == []


def test_window_clearance_is_the_whole_maps_distance_wherever_it_matters():
    """Up to ``upto`` the window's distances are the whole map's to the bit; beyond it they
    may differ, but stay beyond it (so every threshold below ``upto`` falls the same way)."""
    from scipy import ndimage

    from sysnav.planning.targets import window_clearance

    rng = np.random.default_rng(3)
    for trial in range(20):
        occ = rng.random((120, 150)) < rng.choice([0.0005, 0.003, 0.02])
        full = ndimage.distance_transform_edt(~occ) * 0.05
        r0, c0 = rng.integers(0, 100), rng.integers(0, 130)
        rows, cols = slice(r0, r0 + rng.integers(1, 40)), slice(c0, c0 + rng.integers(1, 40))
        got = window_clearance(occ, rows, cols, 0.38, 0.05)
        want = full[rows, cols]
        assert got.shape == want.shape
        close = want <= 0.38
        assert np.array_equal(got[close], want[close]), trial
        assert (got[~close] > 0.38).all(), trial


def test_a_room_constraint_waits_for_a_sure_type_and_rejects_only_a_covered_room():
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.scene.graph import RoomNode, SceneGraph
    from sysnav.types import Constraint, Goal

    def case(type_: str, confidence: float, state: str) -> bool | None:
        g = SceneGraph()
        g.rooms["room_0"] = RoomNode("room_0", np.zeros(0, dtype=np.int64), np.zeros((0, 2)),
                                     type=type_, type_confidence=confidence, state=state)
        g.objects["obj_0"] = ObjectNode("obj_0", "plant", 0.9, (1.0, 1.0, 0.5),
                                        (0.4, 0.4, 1.0), room="room_0")
        goal = Goal("plant", [Constraint("room", "living_room")], "plant, in the living room")
        manager = TargetManager(PriorReasoner(shared_encoder()), goal)
        verdict = manager.verify(g.objects["obj_0"], g, {})
        assert g.objects["obj_0"].rejected == (verdict is False)
        return verdict

    assert case("living_room", 0.9, "exploring") is True
    # An unsure type (two objects seen so far) decides nothing until the room is covered.
    assert case("living_room", 0.4, "exploring") is None
    assert case("living_room", 0.4, "covered") is True
    # A mismatch while the room is still being explored may be a type that has not firmed
    # up (a living room read as a dining room before its sofa is seen): it waits.
    assert case("dining_room", 0.9, "exploring") is None
    assert case("dining_room", 0.9, "covered") is False


def test_once_nothing_is_left_the_nearest_miss_is_reconsidered_once():
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.scene.graph import RoomNode, SceneGraph
    from sysnav.types import Constraint, Goal

    g = SceneGraph()
    for rid, type_ in (("room_0", "bathroom"), ("room_1", "dining_room")):
        g.rooms[rid] = RoomNode(rid, np.zeros(0, dtype=np.int64), np.zeros((0, 2)),
                                type=type_, type_confidence=0.9, state="covered")
    for oid, rid in (("obj_0", "room_0"), ("obj_1", "room_1")):
        g.objects[oid] = ObjectNode(oid, "plant", 0.9, (1.0, 1.0, 0.5), (0.4, 0.4, 1.0),
                                    room=rid)
    goal = Goal("plant", [Constraint("room", "living_room")], "plant, in the living room")
    manager = TargetManager(PriorReasoner(shared_encoder()), goal)
    assert manager.fallback(g) is None
    assert [manager.verify(o, g, {}) for o in g.objects.values()] == [False, False]
    assert manager.candidates(g) == []
    # A dining room is nearer a living room than a bathroom is.
    best = manager.fallback(g)
    assert best is not None and best.id == "obj_1" and not best.rejected
    assert manager.verify(best, g, {}) is True and manager.candidates(g) == [best]
    assert manager.fallback(g).id == "obj_0"
    assert manager.fallback(g) is None


def test_a_relation_rejected_on_a_partial_view_is_asked_again_once_the_anchor_grows():
    """Constraints episode 0047, "cushion, on the armchair": the armchair was first fused
    from a glimpse of its back, its seat too low for the cushion to be on it, and the
    cushion was rejected for good; the robot stopped at a cushion on the sofa. Once the
    armchair's box has grown (or a new armchair turns up) the verdict is asked again; a box
    that merely jitters by less than ``RECHECK_MOVE`` asks nothing."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.types import Constraint

    g = SceneGraph()
    g.objects["obj_0"] = ObjectNode("obj_0", "cushion", 0.9, (0.45, 4.46, 0.99),
                                    (0.4, 0.4, 0.12))
    g.objects["obj_1"] = ObjectNode("obj_1", "armchair", 0.9, (0.6, 4.7, 0.3),
                                    (0.9, 1.0, 0.5))
    goal = Goal("cushion", [Constraint("relation", "armchair", "on")],
                "cushion, on the armchair")
    reasoner = PriorReasoner(shared_encoder())
    manager = TargetManager(reasoner, goal)
    cushion = g.objects["obj_0"]
    assert manager.verify(cushion, g, {}) is False and manager.candidates(g) == []
    calls = reasoner.log.calls
    g.objects["obj_1"].center = (0.6, 4.7, 0.32)
    assert manager.recheck(g) == [] and manager.candidates(g) == []
    assert reasoner.log.calls == calls
    g.objects["obj_1"].center, g.objects["obj_1"].size = (0.6, 4.7, 0.46), (0.9, 1.0, 0.85)
    assert manager.recheck(g) == ["obj_0"] and manager.candidates(g) == [cushion]
    assert manager.verify(cushion, g, {}) is True
    # A cushion rejected by its colour as well is not asked again.
    goal2 = Goal("cushion", [Constraint("attribute", "purple", "color"),
                             Constraint("relation", "armchair", "on")],
                 "purple cushion, on the armchair")
    g.objects["obj_1"].center = (0.6, 4.7, 0.3)
    cushion.attributes["color"] = "white"
    cushion.rejected = False
    other = TargetManager(reasoner, goal2)
    assert other.verify(cushion, g, {}) is False
    g.objects["obj_1"].center = (0.6, 4.7, 0.46)
    assert other.recheck(g) == []


def test_a_relation_is_asked_of_anchors_within_reach_once_a_pair_until_a_box_moves():
    """A book and three pictures: one on the wall beside it, two across the home. Only the
    near one is asked about; when a new picture turns up nearby and the book is checked
    again, the unchanged pair is not asked again, the new one is."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.types import Constraint

    g = SceneGraph()
    g.objects["obj_0"] = ObjectNode("obj_0", "book", 0.9, (1.0, 1.0, 0.8), (0.24, 0.17, 0.04))
    for oid, xy in (("obj_1", (2.5, 1.0)), ("obj_2", (7.0, 5.0)), ("obj_3", (9.0, 1.0))):
        g.objects[oid] = ObjectNode(oid, "picture", 0.9, (*xy, 1.5), (0.05, 0.6, 0.4))
    goal = Goal("book", [Constraint("relation", "picture", "near")], "book, near the picture")
    reasoner = PriorReasoner(shared_encoder())
    manager = TargetManager(reasoner, goal)
    book = g.objects["obj_0"]
    assert manager.verify(book, g, {}) is False
    asked = [r.context for r in reasoner.log.records if r.kind == "relation"]
    assert [c["b"] for c in asked] == ["obj_1"]
    g.objects["obj_4"] = ObjectNode("obj_4", "picture", 0.9, (1.0, 2.6, 1.5), (0.6, 0.05, 0.4))
    assert manager.recheck(g) == ["obj_0"]
    assert manager.verify(book, g, {}) is False
    asked = [r.context for r in reasoner.log.records if r.kind == "relation"]
    assert [c["b"] for c in asked] == ["obj_1", "obj_4"]
    g.objects["obj_4"].center = (1.0, 2.2, 1.5)
    assert manager.recheck(g) == ["obj_0"] and manager.verify(book, g, {}) is True
    assert [r.context["b"] for r in reasoner.log.records if r.kind == "relation"] == \
        ["obj_1", "obj_4", "obj_4"]


def test_an_attribute_read_from_a_far_first_view_is_read_again_from_a_better_one():
    """Constraints episode 0004, "cushion, gray": seen first from across the room, the
    cushion's few pixels read green and it was rejected; the robot later stopped at another
    cushion. Once its best view has twice the pixels, the colour is read again."""
    from sysnav.perception.instances import ObjectInstance
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.types import Constraint

    def view(rgb: tuple[int, int, int], side: int) -> np.ndarray:
        out = np.zeros((side, side, 4), dtype=np.uint8)
        out[..., :3], out[..., 3] = rgb, 255
        return out

    g = SceneGraph()
    g.objects["obj_0"] = ObjectNode("obj_0", "cushion", 0.9, (1.0, 1.0, 0.5), (0.4, 0.4, 0.15))
    inst = ObjectInstance("obj_0", {"cushion": 0.9}, np.array([[0.8, 0.8, 0.45],
                                                               [1.2, 1.2, 0.55]]), 0.9)
    inst.best_view, inst.best_pixels = view((60, 150, 60), 4), 16
    goal = Goal("cushion", [Constraint("attribute", "gray", "color")], "cushion, gray")
    reasoner = PriorReasoner(shared_encoder())
    manager = TargetManager(reasoner, goal)
    cushion = g.objects["obj_0"]
    assert manager.verify(cushion, g, {"obj_0": inst}) is False
    inst.best_view, inst.best_pixels = view((128, 128, 128), 5), 25
    assert manager.recheck(g, {"obj_0": inst}) == []
    inst.best_view, inst.best_pixels = view((128, 128, 128), 8), 64
    assert manager.recheck(g, {"obj_0": inst}) == ["obj_0"]
    assert manager.candidates(g) == [cushion]
    assert manager.verify(cushion, g, {"obj_0": inst}) is True
    assert cushion.attributes["color"] == "gray"


def test_a_keyboard_whose_far_fused_box_sank_into_its_desk_still_has_an_approach_pose():
    """Constraints episode 0019 with the 3840x1920 camera: the white keyboard was fused from
    a far view, its box 3 cm into the 0.755 m desk it lies on; aiming over furniture lower
    than the box's bottom, every line of sight crossed the desk and the keyboard was put off
    for want of an approach pose until rejected. The line aims at the box centre."""
    grid, free, occ, top = _map([(2.5, 3.8, 2.4, 3.2, 0.755)])
    node = _node((3.0, 2.85, 0.75), (0.45, 0.15, 0.06))
    node.category = "keyboard"
    pose = approach_pose(grid, free, occ, node, np.array([3.0, 1.0]), RADIUS, top)
    assert pose is not None and pose[1] < 2.4
    # A chair behind the same desk, its centre below the desk top, stays out of sight.
    chair = _node((3.0, 3.6, 0.45), (0.5, 0.5, 0.9))
    grid, free, occ, top = _map([(2.5, 3.8, 2.4, 3.2, 0.755)], h=5.0)
    see = sight_map(grid, free, occ, top, chair)
    r, c = grid.to_index(np.array([3.0, 2.8]))
    assert not see[r, c]
