"""Real properties of generated worlds, over many seeds."""

from __future__ import annotations

import json
import math

import networkx as nx
import numpy as np
import pytest
import shapely
from scipy import ndimage

from sysnav.sim.generator import generate_world
from sysnav.sim.generator.catalog import HM3D_CATEGORIES, MP3D_CATEGORIES
from sysnav.sim.raster import draw
from sysnav.sim.truth import traversability
from sysnav.sim.world import World, wall_piece_segments
from sysnav.sim.world_io import world_to_dict, world_warnings

pytestmark = pytest.mark.slow

ROBOT_RADIUS = 0.3


def _door_graph(world: World) -> nx.MultiGraph:
    g = nx.MultiGraph()
    g.add_nodes_from(r.id for r in world.rooms)
    for d in world.doors:
        g.add_edge(d.rooms[0], d.rooms[1])
    return g


def _check_reachability(world: World) -> None:
    trav = traversability(world, ROBOT_RADIUS, resolution=0.05)
    comp = trav.largest_component()
    for room in world.rooms:
        mask = np.zeros(trav.grid.shape, dtype=bool)
        draw(mask, trav.grid, room.shape)
        assert (mask & comp).any(), f"{world.name}: {room.id} unreachable for a 0.3 m robot"
    dist = ndimage.distance_transform_edt(~comp) * 0.05
    for obj in world.objects:
        mask = np.zeros(trav.grid.shape, dtype=bool)
        draw(mask, trav.grid, obj.footprint(), pad=0.025)
        assert mask.any()
        assert dist[mask].min() <= 1.0, f"{world.name}: {obj.id} ({obj.category}) out of reach"


def _boxes_overlap(a, b) -> bool:
    fa, fb = a.footprint(), b.footprint()
    return (fa.intersection(fb).area > 1e-6 and a.bottom < b.top - 1e-6
            and b.bottom < a.top - 1e-6)


def _check_geometry(world: World) -> None:
    rooms = world.room_by_id()
    objs = world.object_by_id()
    for obj in world.objects:
        assert obj.room in rooms
        assert rooms[obj.room].shape.buffer(1e-6).contains(obj.footprint()), \
            f"{world.name}: {obj.id} not inside {obj.room}"
        if obj.support is not None:
            sup = objs[obj.support]
            assert math.isclose(obj.bottom, sup.top, abs_tol=2e-3), f"{obj.id} floats"
            assert sup.footprint().buffer(1e-6).contains(obj.footprint())
        else:
            hung = obj.category in ("picture", "mirror", "towel", "whiteboard", "tv_monitor")
            assert obj.bottom == pytest.approx(0.0, abs=2e-3) or hung
    pieces = []
    for wall in world.walls:
        for a, b, zb, zt in wall_piece_segments(wall, world.doors):
            foot = shapely.buffer(shapely.LineString([a, b]), wall.thickness / 2,
                                  cap_style="flat")
            pieces.append((foot, zb, zt))
    for obj in world.objects:
        f = obj.footprint()
        for foot, zb, zt in pieces:
            if obj.bottom < zt and zb < obj.top:
                assert foot.intersection(f).area < 1e-6, f"{world.name}: {obj.id} in a wall"
    lst = world.objects
    feet = shapely.STRtree([o.footprint() for o in lst])
    for i, o in enumerate(lst):
        for j in feet.query(o.footprint()):
            j = int(j)
            if j <= i:
                continue
            other = lst[j]
            if o.support == other.id or other.support == o.id:
                continue
            assert not _boxes_overlap(o, other), f"{world.name}: {o.id} overlaps {other.id}"


@pytest.mark.xdist_group("generated_worlds")
def test_apartments_are_navigable_and_consistent(apartments):
    for world in apartments:
        assert 3 <= len(world.rooms) <= 10
        assert nx.is_connected(_door_graph(world))
        _check_geometry(world)
        _check_reachability(world)
        assert world_warnings(world) == []


@pytest.mark.xdist_group("generated_worlds")
def test_buildings_are_navigable_and_consistent(buildings):
    for world in buildings:
        assert 20 <= len(world.rooms) <= 60
        g = _door_graph(world)
        assert nx.is_connected(g)
        assert len(nx.cycle_basis(nx.Graph(g))) > 0 or g.number_of_edges() > len(world.rooms)
        if len(world.rooms) >= 40:
            assert world.floor_area() >= 2000.0
        _check_geometry(world)
        _check_reachability(world)
        assert world_warnings(world) == []


@pytest.mark.xdist_group("generated_worlds")
def test_variety_over_seeds(apartments, buildings):
    cats = {o.category for w in apartments + buildings for o in w.objects}
    assert len(cats) >= 40
    assert set(HM3D_CATEGORIES) <= cats
    assert set(MP3D_CATEGORIES) <= cats
    room_types = {r.type for w in apartments for r in w.rooms}
    assert {"living_room", "kitchen", "bedroom", "bathroom", "dining_room", "office",
            "hallway", "laundry"} <= room_types
    btypes = {r.type for w in buildings for r in w.rooms}
    assert {"office", "classroom", "lounge", "pantry", "restroom", "storage",
            "conference_room", "lab", "corridor"} <= btypes
    # Layout features as shares of the apartments (seeds 0 to 49 give 0.74 L-shaped rooms, 0.26
    # open-plan openings, 2.7 rooms with two doors or more and 0.3 loops per apartment).
    n = len(apartments)
    l_shaped = sum(len(r.polygon) == 6 for w in apartments for r in w.rooms)
    open_plan = sum(d.extra.get("kind") == "opening" for w in apartments for d in w.doors)
    assert l_shaped >= 0.1 * n and open_plan >= 0.1 * n
    multi_door = sum(sum(r.id in d.rooms for d in w.doors) >= 2 for w in apartments
                     for r in w.rooms if r.type not in ("living_room", "hallway"))
    assert multi_door >= 0.25 * n
    loops = sum(len(nx.cycle_basis(nx.Graph(_door_graph(w)))) > 0 for w in apartments)
    assert loops >= 0.1 * n
    stacked = {(o.category, w.object_by_id()[o.support].category) for w in apartments
               for o in w.objects if o.support}
    assert {("cup", "table"), ("tv_monitor", "tv_stand"), ("microwave", "counter")} <= stacked
    colours = {o.color for w in apartments for o in w.objects}
    assert len(colours) >= 10 and None not in colours


def test_same_seed_same_bytes_and_seeds_differ():
    a = json.dumps(world_to_dict(generate_world("apartment", 7)))
    b = json.dumps(world_to_dict(generate_world("apartment", 7)))
    c = json.dumps(world_to_dict(generate_world("apartment", 8)))
    assert a == b
    assert a != c


def test_room_count_is_honoured_and_bounded():
    assert len(generate_world("apartment", 3, rooms=10).rooms) == 10
    assert len(generate_world("apartment", 3, rooms=3).rooms) == 3
    with pytest.raises(ValueError):
        generate_world("apartment", 3, rooms=11)
    with pytest.raises(ValueError):
        generate_world("castle", 3)


@pytest.mark.xdist_group("generated_worlds")
def test_realistic_homes_have_a_hallway_of_doors_and_furniture_as_lived_in():
    worlds = [generate_world("apartment", 5000 + k, style="realistic") for k in range(6)]
    bedrooms = []
    for world in worlds:
        assert 5 <= len(world.rooms) <= 10 and world.name.startswith("realistic-")
        assert nx.is_connected(_door_graph(world))
        _check_geometry(world)
        _check_reachability(world)
        assert world_warnings(world) == []
        types = [r.type for r in world.rooms]
        hall = next(r for r in world.rooms if r.type == "hallway")
        # Every room but the living room and the kitchen opens off the hallway.
        assert sum(hall.id in d.rooms for d in world.doors) == len(world.rooms) - 2
        assert {"living_room", "kitchen", "bedroom", "bathroom"} <= set(types)
        living = next(r for r in world.rooms if r.type == "living_room")
        assert len(living.polygon) == 6  # L-shaped round the kitchen
        bedrooms += [world.floor_coverage(r) for r in world.rooms if r.type == "bedroom"]
        for r in world.rooms:
            if r.type == "bedroom":
                assert {"bed", "wardrobe"} <= {o.category for o in world.objects
                                               if o.room == r.id}
    # Real bedrooms: a double bed, wardrobes and nightstands cover a quarter to two fifths.
    assert 0.25 <= float(np.median(bedrooms)) <= 0.45
    procedural = [w.floor_coverage(r) for w in (generate_world("apartment", 5000 + k)
                                                 for k in range(6))
                  for r in w.rooms if r.type == "bedroom"]
    assert len(procedural) >= 3 and np.median(bedrooms) > np.median(procedural)
    again = generate_world("apartment", 5000, style="realistic")
    assert json.dumps(world_to_dict(again)) == json.dumps(world_to_dict(worlds[0]))
    with pytest.raises(ValueError, match="apartments only"):
        generate_world("building", 1, style="realistic")
    with pytest.raises(ValueError, match="unknown style"):
        generate_world("apartment", 1, style="baroque")
