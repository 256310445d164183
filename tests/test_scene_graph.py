"""The scene graph built online from ray-cast data: stable room ids, viewpoint spacing, edges,
export."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sysnav.embodiments import get_embodiment
from sysnav.eval.tour import map_tour, room_tour
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.perception.pipeline import Perception
from sysnav.scene.builder import SceneGraphBuilder
from sysnav.scene.graph import SCENE_GRAPH_FORMAT
from sysnav.sim.raster import draw
from sysnav.sim.sim_detector import SimDetector
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.world import Door, Room, Wall, World
from sysnav.types import Pose
from tests.conftest import cached_world
from tests.worlds import corridor_corner, open_plan_home, two_rooms_world


def _scan(sim, occ, body, pose):
    obs = sim.place(pose)
    occ.update(obs.lidar, np.array([pose.x, pose.y, body.lidar_height]), 0.0, body.radius)
    return obs


def _two_rooms():
    """The simulator in the two-room world with the robot in the living room, an empty
    map and a fresh builder."""
    body = get_embodiment("wheeled")
    sim = Simulator(two_rooms_world(), body, SimConfig(panorama=None))
    sim.reset(Pose(1.5, 2.5, 0.0, 0.0))
    return sim, OccupancyMap(MapConfig.for_body(body)), body, SceneGraphBuilder()


def test_room_ids_stay_put_as_the_map_grows():
    sim, occ, body, builder = _two_rooms()
    for x in np.arange(1.5, 4.0, 0.25):
        _scan(sim, occ, body, Pose(float(x), 2.5, 0.0, 0.0))
    builder.update_rooms(occ, 1.0)
    first = {rid: r.centroid for rid, r in builder.graph.rooms.items()}
    living = min(first, key=lambda rid: abs(first[rid][0] - 2.5))
    for x in np.arange(4.0, 8.5, 0.25):
        _scan(sim, occ, body, Pose(float(x), 2.5, 0.0, 0.0))
        builder.update_rooms(occ, 2.0)
    rooms = builder.graph.rooms
    assert living in rooms and rooms[living].centroid[0] < 5.0
    assert len(rooms) == 2
    bedroom = next(r for r in rooms if r != living)
    assert rooms[bedroom].centroid[0] > 5.0
    (a, b), door = next(iter(builder.graph.room_edges.items()))
    assert {a, b} == {living, bedroom}
    assert abs(door[0] - 5.0) < 0.3 and abs(door[1] - 2.5) < 0.6


@pytest.mark.slow
def test_a_door_beside_a_short_wall_stub_still_splits_two_rooms():
    """The door leaves a 0.55 m stub of wall to the corner: too short to read as a wall run,
    and the upside-down LiDAR sees it no taller than a cabinet. The panorama's depth shows
    it reaching up to the ceiling, so it is a wall and the door cuts the rooms apart."""
    rooms = [Room("room_0", "living_room", [(0, 0), (5, 0), (5, 5), (0, 5)]),
             Room("room_1", "bedroom", [(5, 0), (10, 0), (10, 5), (5, 5)])]
    walls = [Wall((0, 0), (10, 0), 0.12), Wall((10, 0), (10, 5), 0.12),
             Wall((10, 5), (0, 5), 0.12), Wall((0, 5), (0, 0), 0.12),
             Wall((5, 0), (5, 5), 0.12)]
    doors = [Door((5.0, 4.0), 0.9, 2.05, 1.5708, ["room_0", "room_1"])]
    world = World("stub", rooms, walls, doors, [], 2.6)
    body = get_embodiment("wheeled")
    sim = Simulator(world, body, SimConfig(panorama_period=0.1))
    perc = Perception(body, SimDetector(world, sim.scene.mesh, "ideal", seed=0), [])
    builder = SceneGraphBuilder()
    path = [(float(x), 2.0) for x in np.arange(2.5, 4.3, 0.3)] + \
        [(4.3, float(y)) for y in np.arange(2.3, 4.1, 0.3)] + \
        [(float(x), 4.0) for x in np.arange(4.6, 6.0, 0.3)] + \
        [(6.0, float(y)) for y in np.arange(3.7, 1.9, -0.3)] + \
        [(float(x), 2.0) for x in np.arange(6.3, 8.0, 0.3)]
    obs = sim.reset(Pose(*path[0], 0.0, 0.0))
    for x, y in path[1:]:
        perc.update(obs)
        obs = sim.place(Pose(x, y, 0.0, 0.0))
    perc.update(obs)
    builder.update_rooms(perc.map, obs.t)
    g = builder.graph
    assert len(g.rooms) == 2
    xs = sorted(r.centroid[0] for r in g.rooms.values())
    assert xs[0] < 5.0 < xs[1]
    (door,) = g.room_edges.values()
    assert abs(door[0] - 5.0) < 0.3 and abs(door[1] - 4.0) < 0.6


@pytest.mark.slow
def test_a_kitchen_lined_with_counters_is_a_room_of_its_own():
    """Apartment 910's kitchen: counters and appliances along its walls leave 4.3 m2 of floor.
    When every long run of occupied cells counted as wall, the counters walled that floor
    down to nothing that could seed a room, and the dining room next door swallowed the
    kitchen. Runs lower than furniture height no longer count as walls."""
    world = cached_world("apartment", 910)
    builder = SceneGraphBuilder()
    for _, occ, obs in map_tour(world, get_embodiment("wheeled"), 910):
        pass
    builder.update_rooms(occ, obs.t)
    kitchen = next(r for r in world.rooms if r.type == "kitchen")
    truth = np.zeros(occ.grid.shape, dtype=bool)
    draw(truth, occ.grid, kitchen.shape)
    truth &= occ.free()
    ious = [(truth & m).sum() / (truth | m).sum()
            for m in (builder.dense_mask(r.mask) for r in builder.graph.rooms.values())]
    assert max(ious) >= 0.5


@pytest.mark.slow
def test_a_viewpoint_is_added_past_d_cover_and_not_before():
    pts = [(0.0, 0.0), (20.0, 0.0), (20.0, 2.4), (0.0, 2.4)]
    walls = [Wall(pts[i], pts[(i + 1) % 4], 0.12, 2.6) for i in range(4)]
    world = World("corridor", [Room("room_0", "corridor", pts)], walls, [], [], 2.6)
    body = get_embodiment("wheeled")
    sim = Simulator(world, body, SimConfig(panorama_period=0.1))
    occ = OccupancyMap(MapConfig.for_body(body))
    builder = SceneGraphBuilder()
    obs = sim.reset(Pose(2.0, 1.2, 0.0, 0.0))
    added = []
    for x in np.arange(2.0, 12.0, 0.25):
        obs = _scan(sim, occ, body, Pose(float(x), 1.2, 0.0, 0.0))
        if builder.maybe_add_viewpoint(obs.pose, obs.panorama, occ) is not None:
            added.append(float(x))
    d = builder.d_cover
    assert added[0] == 2.0
    gaps = np.diff(added)
    assert len(added) >= 3
    assert (gaps >= 0.8 * d).all() and (gaps <= 1.5 * d).all()
    vp = builder.graph.viewpoints["vp_0"]
    assert vp.image is not None and len(vp.image) < 60_000


@pytest.mark.slow
def test_every_object_node_has_exactly_one_room_edge_and_export_is_valid():
    world = cached_world("apartment", 3)
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    sim = Simulator(scene, body)
    perc = Perception(body, SimDetector(world, scene.mesh, "realistic", seed=2), [])
    builder = SceneGraphBuilder()
    tour = room_tour(world, body, np.random.default_rng(1), spacing=0.12)
    obs = sim.reset(Pose(*tour[0][:2], 0.0, tour[0][2]))
    for x, y, yaw in tour[1:]:
        perc.update(obs)
        if obs.panorama is not None:
            builder.maybe_add_viewpoint(obs.pose, obs.panorama, perc.map)
        if sim.kin.collision.free(np.array([[x, y]]), body.radius)[0]:
            obs = sim.place(Pose(x, y, 0.0, yaw))
    builder.update_rooms(perc.map, obs.t)
    builder.update_objects(perc.fusion.confirmed())
    g = builder.graph
    assert len(g.objects) >= 10 and len(g.rooms) >= 2 and len(g.viewpoints) >= 3
    edges = g.edges()
    for o in g.objects:
        assert sum(e.kind == "room-object" and e.target == o for e in edges) == 1
    for v in g.viewpoints:
        assert sum(e.kind == "room-viewpoint" and e.target == v for e in edges) == 1
    assert any(e.kind == "viewpoint-object" for e in edges)
    assert any(e.kind == "room-room" for e in edges)
    doc = json.loads(json.dumps(g.to_dict()))
    assert doc["format"] == SCENE_GRAPH_FORMAT
    assert {e["kind"] for e in doc["edges"]} >= {"room-room", "room-object", "room-viewpoint",
                                                 "viewpoint-object"}
    nxg = g.to_networkx()
    assert nxg.number_of_nodes() == len(g.rooms) + len(g.viewpoints) + len(g.objects)
    g.relations[(next(iter(g.objects)), list(g.objects)[1])] = "near"
    assert any(e.kind == "object-object" for e in g.edges())


def test_scene_graph_drawing_writes_a_picture(tmp_path):
    from sysnav.scene.graph import ObjectNode, RoomNode, SceneGraph, ViewpointNode
    from sysnav.viz.scene_graph import render_scene_graph
    g = SceneGraph()
    g.rooms["room_0"] = RoomNode("room_0", np.zeros(0, dtype=np.int64),
                                 np.array([[0, 0], [4, 0], [4, 3], [0, 3]]), "kitchen", 0.8,
                                 centroid=(2.0, 1.5))
    g.rooms["room_1"] = RoomNode("room_1", np.zeros(0, dtype=np.int64),
                                 np.array([[4, 0], [8, 0], [8, 3], [4, 3]]), centroid=(6.0, 1.5))
    g.room_edges[("room_0", "room_1")] = (4.0, 1.5)
    g.viewpoints["vp_0"] = ViewpointNode("vp_0", (1.0, 1.0, 1.0), np.zeros(0, dtype=np.int64),
                                         "room_0")
    g.objects["obj_0"] = ObjectNode("obj_0", "refrigerator", 0.9, (0.5, 0.5, 0.9),
                                    (0.8, 0.7, 1.8), room="room_0")
    g.viewpoint_objects.add(("vp_0", "obj_0"))
    out = tmp_path / "g.png"
    render_scene_graph(g, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_room_outlines_follow_their_rooms_as_the_map_grows():
    """Outlines are kept from one update to the next while a room's mask stays the same; as
    the map grows across the door, every update's outlines are those a fresh builder traces
    on the same map, so no outline is left over from an older mask."""
    sim, occ, body, builder = _two_rooms()

    def outlines(b: SceneGraphBuilder) -> list[bytes]:
        return sorted(np.round(r.polygon, 9).tobytes() for r in b.graph.rooms.values())

    changed = 0
    before: list[bytes] = []
    for x in np.arange(1.5, 8.5, 0.5):
        _scan(sim, occ, body, Pose(float(x), 2.5, 0.0, 0.0))
        builder.update_rooms(occ, float(x))
        fresh = SceneGraphBuilder()
        fresh.update_rooms(occ, float(x))
        now = outlines(builder)
        assert now == outlines(fresh)
        changed += now != before
        before = now
    assert len(builder.graph.rooms) == 2 and changed >= 3


def test_room_masks_follow_the_map_when_it_grows():
    """Rooms are segmented on the map of their time; asked for on a grown map, a room's mask
    covers the same world cells (an out-of-date mask once crashed the explorer)."""
    from sysnav.grid import GridSpec
    from sysnav.scene.builder import SceneGraphBuilder

    builder = SceneGraphBuilder()
    builder.grid = GridSpec(0.0, 0.0, 0.05, 10, 10)
    rows, cols = np.array([2, 7]), np.array([3, 9])
    grown = GridSpec(-0.5, -0.25, 0.05, 30, 40)
    m = builder.dense_mask(rows * 10 + cols, grown)
    assert m.shape == grown.shape and m.sum() == 2
    r, c = np.nonzero(m)
    assert np.allclose(grown.to_world(r, c), builder.grid.to_world(rows, cols))


def test_the_graph_guards_its_nodes_and_says_what_changed():
    from sysnav.scene.graph import ObjectNode, RoomNode, SceneGraph

    g = SceneGraph()
    g.rooms["room_0"] = RoomNode("room_0", np.zeros(0, dtype=np.int64), np.zeros((0, 2)))
    for i in (0, 1):
        g.objects[f"obj_{i}"] = ObjectNode(f"obj_{i}", "chair", 0.9, (i, 0.0, 0.4),
                                           (0.5, 0.5, 0.8), room="room_0")
    g.mark("room_0", "obj_0", "obj_1")
    assert g.take_changes() == {"room_0", "obj_0", "obj_1"} and g.take_changes() == set()
    g.set_room_state("room_0", "exploring")
    g.set_room_state("room_0", "exploring")
    g.set_attribute("obj_1", "color", "red")
    assert g.take_changes() == {"room_0", "obj_1"}
    g.relate("obj_0", "obj_1", "near")
    g.reject("obj_0")
    assert g.relations == {("obj_0", "obj_1"): "near"} and g.objects["obj_0"].rejected
    assert [o.id for o in g.objects_in("room_0")] == ["obj_1"]
    assert g.take_changes() == {"obj_0", "obj_1"}
    with pytest.raises(ValueError, match="room state 'done'"):
        g.set_room_state("room_0", "done")
    with pytest.raises(KeyError, match="room_9"):
        g.set_room_type("room_9", "kitchen", 0.8)
    with pytest.raises(KeyError, match="obj_7"):
        g.relate("obj_0", "obj_7", "near")
    with pytest.raises(ValueError):
        g.relate("obj_0", "obj_0", "near")


def test_a_room_extends_over_its_furniture_to_its_walls_but_not_past_them():
    """Two 4 m rooms on a 0.1 m grid, a 0.2 m wall between them with a 0.9 m doorway, and
    in the left room a 2 m bed (low, occupied) against the shared wall: the bed is the left
    room's, though the right room's floor lies 0.2 m behind the wall; each room reaches the
    wall's middle; the free-floor masks stay free floor."""
    from sysnav.grid import GridSpec
    from sysnav.scene.rooms import RoomConfig, segment_rooms

    grid = GridSpec(0.0, 0.0, 0.1, 44, 86)
    occupied = np.zeros(grid.shape, dtype=bool)
    top = np.zeros(grid.shape, dtype=np.float32)
    occupied[[0, 1, -2, -1], :] = occupied[:, [0, 1, -2, -1]] = True
    occupied[:, 42:44] = True
    occupied[18:27, 42:44] = False
    top[occupied] = 2.6
    bed = np.zeros(grid.shape, dtype=bool)
    bed[2:18, 22:42] = True
    occupied |= bed
    top[bed] = 0.5
    free = ~occupied
    seg = segment_rooms(free, occupied, top, grid, RoomConfig())
    left, right = seg.labels[30, 10], seg.labels[30, 70]
    assert left and right and left != right
    assert not (seg.labels[bed]).any()
    assert (seg.extent[bed] == left).all()
    # The wall between them is shared out: each room's extent reaches its middle.
    assert (seg.extent[5:15, 42] == left).all() and (seg.extent[5:15, 43] == right).all()
    assert ((seg.extent == left) & free).sum() == (seg.labels == left).sum()


def test_an_open_kitchen_and_a_narrow_hallway_are_rooms_of_their_own():
    """No wall divides a kitchen open to the living room, and a 1.2 m hallway holds no floor
    half a door's width from its walls; both were shared out among their neighbours. The
    floor plan's line across the opening between the wall stubs parts the kitchen, the
    hallway's long strip of floor seeds it, and the walls between the rooms either side of
    the hallway, which line up across it, draw no line across it (they end in T-junctions)."""
    import shapely
    from shapely.geometry import Polygon

    from sysnav.scene.builder import SceneConfig
    from sysnav.scene.rooms import RoomConfig

    world = open_plan_home()
    builder = SceneGraphBuilder(SceneConfig(rooms=RoomConfig(open_plan_lines=True,
                                                             hallway_seeds=True)))
    for _, occ, obs in map_tour(world, get_embodiment("wheeled"), 0):
        pass
    builder.update_rooms(occ, obs.t)
    g = builder.graph
    outlines = {rid: shapely.make_valid(Polygon(n.polygon)) for rid, n in g.rooms.items()}
    found = {}
    for room in world.rooms:
        iou, rid = max((room.shape.intersection(p).area / room.shape.union(p).area, rid)
                       for rid, p in outlines.items())
        assert iou >= 0.5, (room.type, iou)
        found[room.id] = rid
    assert len(set(found.values())) == len(world.rooms) == len(g.rooms)
    for d in world.doors:
        a, b = sorted(found[r] for r in d.rooms)
        assert (a, b) in g.room_edges, d.rooms


def test_corridors_meeting_at_a_corner_stay_one_room():
    """A ring building's corridors meet at corners through openings between wall stubs, as
    an open kitchen meets its living room. Behind such an opening the corridor's walls run
    on, so no line is drawn: without that check (``corridor_depth`` 0) the corridors come
    out as two, and the default draws no line at all."""
    from sysnav.scene.builder import SceneConfig
    from sysnav.scene.rooms import RoomConfig

    world = corridor_corner()
    for _, occ, obs in map_tour(world, get_embodiment("wheeled"), 0):
        pass
    counts = {}
    for depth in (RoomConfig().corridor_depth, 0.0):
        rooms = RoomConfig(open_plan_lines=True, hallway_seeds=True, corridor_depth=depth)
        builder = SceneGraphBuilder(SceneConfig(rooms=rooms))
        builder.update_rooms(occ, obs.t)
        counts[depth] = len(builder.graph.rooms)
        if depth:
            (room,) = builder.graph.rooms.values()
            mask = builder.dense_mask(room.mask)
            for arm in world.rooms:
                floor = np.zeros(occ.grid.shape, dtype=bool)
                draw(floor, occ.grid, arm.shape)
                floor &= occ.free()
                assert (mask & floor).sum() >= 0.9 * floor.sum() > 0
    assert counts == {RoomConfig().corridor_depth: 1, 0.0: 2}
    builder = SceneGraphBuilder()
    builder.update_rooms(occ, obs.t)
    assert len(builder.graph.rooms) == 1


def _opening_map(behind: str) -> tuple[np.ndarray, np.ndarray]:
    """A 0.1 m map of a room whose wall (row 20) has a 1.8 m opening between free wall ends
    (columns 20 to 37); behind it a channel as wide, its walls (columns 16 and 41) and floor
    as ``behind`` says: ``corridor`` (8 m on, all seen), ``half-seen`` (a corridor seen for
    its first metre), ``kitchen`` (a back wall 2.5 m in), ``kitchen-row`` (the same, with
    the next room's walls running on in line behind the back wall)."""
    free = np.zeros((110, 60), dtype=bool)
    walls = np.zeros_like(free)
    free[:20] = True
    walls[20] = True
    walls[20, 20:38] = False
    free[20, 20:38] = True
    end = {"corridor": 100, "half-seen": 30, "kitchen": 45, "kitchen-row": 45}[behind]
    walls[21:end, 16] = walls[21:end, 41] = True
    free[21:end, 17:41] = True
    if behind.startswith("kitchen"):
        walls[end, 16:42] = True
        free[end:, :] = False
    if behind == "kitchen-row":
        walls[end:100, 16] = walls[end:100, 41] = True
        free[end + 1:100, 17:41] = True
    return walls, free


@pytest.mark.parametrize("behind, line", [("corridor", False), ("half-seen", False),
                                          ("kitchen", True), ("kitchen-row", True)])
def test_an_opening_gets_a_line_only_when_what_lies_behind_is_seen_to_be_a_room(behind, line):
    """Before the corridor's walls behind an opening are seen, a line across the opening
    would part the corridor, so unseen floor behind an opening counts as corridor; a
    kitchen's back wall ends the channel, however the walls of the rooms behind it run on
    (the previous rule drew a line over the half-seen corridor and none for that kitchen)."""
    from sysnav.scene.rooms import RoomConfig, opening_lines

    walls, free = _opening_map(behind)
    drawn = opening_lines(walls, free, walls, 0.1, RoomConfig(open_plan_lines=True))
    assert drawn[20, 20:38].all() == line
    assert drawn.sum() == (18 if line else 0)


def test_a_room_behind_a_door_too_narrow_for_the_tours_margin_is_still_toured():
    """The scene-graph measure's tours keep 10 cm more clearance than the robot needs; a
    room behind a door that leaves less (a bathroom behind a narrow door) was never
    visited, so its rooms counted as missed by the segmentation. Such a room is now toured
    as close as the robot fits: the robot stands in both rooms, and both are found."""
    world = two_rooms_world(door_width=0.75)
    body = get_embodiment("wheeled")
    xs = []
    for _, occ, obs in map_tour(world, body, 0):
        xs.append(obs.pose.x)
    assert min(xs) < 4.5 and max(xs) > 5.5
    builder = SceneGraphBuilder()
    builder.update_rooms(occ, obs.t)
    assert len(builder.graph.rooms) == 2


@pytest.mark.slow
def test_corridors_and_hallways_are_passages_and_rooms_are_not(buildings):
    """On the robot's own map of a 20-room building and of a home with a hallway: the rooms
    whose outline best matches a corridor or the hallway are passages (narrow, long, onto
    three rooms or more), and no other room is, however narrow its free floor runs between
    its furniture; a strip as narrow with one door is not."""
    import shapely
    from shapely.geometry import Polygon

    from sysnav.scene.builder import SceneConfig
    from sysnav.scene.rooms import RoomConfig, is_passage, room_width

    homes = SceneConfig(rooms=RoomConfig(open_plan_lines=True, hallway_seeds=True))
    for world, config in ((buildings[0], SceneConfig()), (open_plan_home(), homes)):
        for _, occ, obs in map_tour(world, get_embodiment("wheeled"), 0):
            pass
        builder = SceneGraphBuilder(config)
        builder.update_rooms(occ, obs.t)
        g = builder.graph
        kinds = {}
        for rid, node in g.rooms.items():
            outline = shapely.make_valid(Polygon(node.polygon))
            _, truth = max((r.shape.intersection(outline).area / r.shape.union(outline).area,
                            r.type) for r in world.rooms)
            kinds[rid] = (truth in ("corridor", "hallway"),
                          is_passage(node.polygon, len(g.neighbours(rid))))
        assert any(p for p, _ in kinds.values()), world.name
        assert all(p == q for p, q in kinds.values()), (world.name, kinds)
    strip = np.array([(0.0, 0.0), (12.0, 0.0), (12.0, 2.4), (0.0, 2.4)])
    assert room_width(strip) == pytest.approx(2.4, abs=0.15)
    assert is_passage(strip, 3) and not is_passage(strip, 1)
    assert not is_passage(np.array([(0.0, 0.0), (8.0, 0.0), (8.0, 6.0), (0.0, 6.0)]), 4)
