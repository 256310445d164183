"""The sysnav-world/1 reader: precise errors, tolerant warnings, faithful round trips."""

from __future__ import annotations

import copy
import json
import math

import pytest

from sysnav.errors import FormatError
from sysnav.sim.generator import generate_world
from sysnav.sim.world_io import (load_world, save_world, world_from_dict, world_to_dict,
                                 world_warnings)


def _doc() -> dict:
    return {
        "format": "sysnav-world/1", "name": "two rooms", "wall_height": 2.6,
        "rooms": [{"id": "room_0", "type": "kitchen", "polygon": [[0, 0], [4, 0], [4, 4], [0, 4]]},
                  {"id": "room_1", "type": "bedroom", "polygon": [[4, 0], [8, 0], [8, 4], [4, 4]]}],
        "walls": [{"start": [0, 0], "end": [8, 0], "thickness": 0.12, "height": 2.6},
                  {"start": [8, 0], "end": [8, 4], "thickness": 0.12, "height": 2.6},
                  {"start": [8, 4], "end": [0, 4], "thickness": 0.12, "height": 2.6},
                  {"start": [0, 4], "end": [0, 0], "thickness": 0.12, "height": 2.6},
                  {"start": [4, 0], "end": [4, 4], "thickness": 0.12, "height": 2.6}],
        "doors": [{"center": [4, 2], "width": 0.9, "height": 2.05, "yaw": 1.5708,
                   "rooms": ["room_0", "room_1"]}],
        "objects": [{"id": "obj_0", "category": "refrigerator", "center": [0.5, 0.5, 0.9],
                     "size": [0.8, 0.7, 1.8], "yaw": 0.0, "color": "white",
                     "attributes": {"material": "metal"}, "room": "room_0"}],
    }


def _error(doc) -> str:
    with pytest.raises(FormatError) as exc:
        world_from_dict(doc, "w.json")
    return str(exc.value)


def test_valid_document_loads_with_no_warnings():
    world = world_from_dict(_doc(), "w.json")
    assert [r.id for r in world.rooms] == ["room_0", "room_1"]
    assert world_warnings(world) == []


@pytest.mark.parametrize("mutate, expected", [
    (lambda d: d.update(format="sysnav-world/2"), "$.format: unsupported format version"),
    (lambda d: d.pop("format"), "$.format: missing"),
    (lambda d: d.pop("rooms"), "$.rooms: missing required field"),
    (lambda d: d["objects"][0].pop("category"), "$.objects[0].category: missing required field"),
    (lambda d: d["rooms"][1].update(polygon=[[0, 0], [1, 1]]),
     "$.rooms[1].polygon: needs at least 3 points, has 2"),
    (lambda d: d["rooms"][0].update(polygon=[[0, 0], [4, 4], [4, 0], [0, 4]]),
     "$.rooms[0].polygon: is self-intersecting"),
    (lambda d: d["objects"][0]["size"].__setitem__(1, -0.7),
     "$.objects[0].size[1]: must be positive"),
    (lambda d: d["objects"][0]["center"].__setitem__(2, math.nan), "$.objects[0].center[2]: is NaN"),
    (lambda d: d["walls"][2].update(thickness=math.inf), "$.walls[2].thickness: is infinite"),
    (lambda d: d["rooms"][1].update(id="room_0"), "$.rooms[1].id: duplicate id 'room_0'"),
    (lambda d: d["objects"][0].update(id="room_1"), "$.objects[0].id: duplicate id 'room_1'"),
    (lambda d: d["doors"][0]["rooms"].__setitem__(1, "room_9"),
     "$.doors[0].rooms[1]: refers to unknown room 'room_9'"),
    (lambda d: d["objects"][0].update(room="attic"), "$.objects[0].room: refers to unknown room"),
    (lambda d: d["walls"][0].update(end=[0, 0]), "$.walls[0]: has zero length"),
    (lambda d: d["objects"][0].update(size=[1, 2]), "$.objects[0].size: expected a list of 3"),
])
def test_errors_name_the_first_problem(mutate, expected):
    doc = _doc()
    mutate(doc)
    msg = _error(doc)
    assert msg.startswith("w.json: ")
    assert expected in msg


def test_not_json_and_missing_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{\"format\": ")
    with pytest.raises(FormatError, match=r"bad.json: not valid JSON \(line 1"):
        load_world(bad)
    with pytest.raises(FormatError, match="no such file"):
        load_world(tmp_path / "none.json")


def test_unusual_worlds_load_with_warnings():
    doc = _doc()
    doc["doors"].append({"center": [2, 2], "width": 0.9, "rooms": ["room_0"]})
    doc["objects"] += [
        {"id": "obj_1", "category": "table", "center": [2, 2.5, 0.375], "size": [1.2, 0.8, 0.75]},
        {"id": "obj_2", "category": "chair", "center": [2, 2.9, 0.45], "size": [0.5, 0.5, 0.9]},
        {"id": "obj_3", "category": "cabinet", "center": [4.0, 3.0, 0.45],
         "size": [0.6, 0.5, 0.9]},
        {"id": "obj_4", "category": "plant", "center": [12, 12, 0.4], "size": [0.4, 0.4, 0.8]},
    ]
    world = world_from_dict(doc, "w.json")
    warnings = world_warnings(world)
    assert any("doors[1]" in w and "on no wall" in w for w in warnings)
    assert any("obj_2" in w and "overlaps" in w or "obj_1" in w and "overlaps" in w
               for w in warnings)
    assert any("obj_3" in w and "crosses a wall" in w for w in warnings)
    assert any("obj_4" in w and "outside every room" in w for w in warnings)
    assert world.object_by_id()["obj_1"].room == "room_0"
    assert world.object_by_id()["obj_4"].room is None


def test_stacked_objects_are_not_overlaps():
    doc = _doc()
    doc["objects"] += [
        {"id": "obj_1", "category": "table", "center": [2, 2.5, 0.375], "size": [1.2, 0.8, 0.75]},
        {"id": "obj_2", "category": "cup", "center": [2, 2.5, 0.8], "size": [0.08, 0.08, 0.1],
         "support": "obj_1"},
    ]
    assert world_warnings(world_from_dict(doc, "w.json")) == []


def test_round_trip_keeps_unknown_keys(tmp_path):
    doc = _doc()
    doc["levels"] = 1
    doc["rooms"][0]["floor_material"] = "tile"
    doc["objects"][0]["attributes"]["state"] = "closed"
    doc["objects"][0]["mesh"] = "fridge.glb"
    world = world_from_dict(copy.deepcopy(doc), "w.json")
    out = world_to_dict(world)
    assert out["levels"] == 1
    assert out["rooms"][0]["floor_material"] == "tile"
    assert out["objects"][0]["mesh"] == "fridge.glb"
    assert out["objects"][0]["attributes"] == {"material": "metal", "state": "closed"}
    generated = generate_world("apartment", 11)
    path = tmp_path / "g.json"
    save_world(generated, path)
    again = load_world(path)
    assert world_to_dict(again) == world_to_dict(generated)
    assert json.loads(path.read_text())["format"] == "sysnav-world/1"
