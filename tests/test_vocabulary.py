"""One vocabulary for goals and worlds: a world author's words and a user's words meet on the
same category, so the result does not depend on which synonym either of them chose.

A third-party world calls its oven a stove and its bookshelf a bookcase; before the world
loader read categories through the vocabulary, the goals "stove" and "bookcase" (parsed to
``oven`` and ``bookshelf``) could never be detected there, and the robot covered every room
and gave up.
"""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest

from sysnav import vocabulary as V
from sysnav.agents.registry import make_agent
from sysnav.cli.main import main
from sysnav.embodiments import get_embodiment
from sysnav.eval.assemble import Assembled
from sysnav.eval.episodes import Episode, GoalTruth
from sysnav.eval.runner import run_episode
from sysnav.perception.pipeline import Perception
from sysnav.reasoning.goal import GoalParser
from sysnav.reasoning.prior import PriorReasoner
from sysnav.sim.sim_detector import SimDetector
from sysnav.sim.simulator import Simulator, WorldScene
from sysnav.sim.world_io import (
    load_world,
    world_from_dict,
    world_to_dict,
    world_warnings,
)
from sysnav.types import Detection, Goal, Pose

START = (3.5, 2.5, 0.0)


def _walls(w: float, h: float) -> list[dict]:
    c = [[0, 0], [w, 0], [w, h], [0, h]]
    return [{"start": c[i], "end": c[(i + 1) % 4], "thickness": 0.12, "height": 2.6}
            for i in range(4)]


def _object(i: int, category: str, center, size) -> dict:
    return {"id": f"obj_{i}", "category": category, "center": list(center), "size": list(size),
            "yaw": 0.0, "color": "white"}


def third_party_doc(extra: list[dict] | None = None) -> dict:
    """A 7 x 5 m kitchen-living room as another tool would write it: its own words, its own
    case and spacing for the categories."""
    objects = [
        _object(0, "stove", (0.4, 4.5, 0.45), (0.6, 0.6, 0.9)),
        _object(1, "bookcase", (6.75, 2.5, 0.9), (0.35, 0.9, 1.8)),
        _object(2, "Kitchen counter", (2.0, 4.6, 0.45), (1.6, 0.6, 0.9)),
        _object(3, "TV", (3.5, 0.1, 1.1), (1.0, 0.08, 0.6)),
    ] + (extra or [])
    return {"format": "sysnav-world/1", "name": "third party", "wall_height": 2.6,
            "rooms": [{"id": "room_0", "type": "Living Room",
                       "polygon": [[0, 0], [7, 0], [7, 5], [0, 5]]}],
            "walls": _walls(7.0, 5.0), "doors": [], "objects": objects}


def test_words_fold_onto_the_vocabulary_by_case_spacing_plural_synonym_and_head_noun():
    cases = {"tv monitor": "tv_monitor", "TV": "tv_monitor", "tv_monitor": "tv_monitor",
             "Tv-Monitor": "tv_monitor", "TvMonitor": "tv_monitor", "bookcases": "bookshelf",
             "Kitchen counter": "counter", "stove": "oven", "Cooker": "oven",
             "shelves": "shelf", "benches": "bench", "coffee tables": "coffee_table",
             "chest of drawers": "chest_of_drawers", "double bed": "bed",
             "floor lamp": "lamp", "clothes": "clothes", "book shelf": "bookshelf"}
    assert {w: V.canonical(w) for w in cases} == cases
    assert V.canonical("aquarium") is None and V.category("Fish Tank") == "fish_tank"
    assert V.canonical("toilet paper") is None and V.canonical("sewing machine") is None
    rooms = {"Living Room": "living_room", "LivingRoom": "living_room",
             "master bedroom": "bedroom", "bath room": "bathroom", "storage room": "storage",
             "sitting room": "living_room", "balcony": "balcony"}
    assert {w: V.room_type(w) for w in rooms} == rooms
    assert (V.colour("Grey"), V.colour("silver"), V.colour("sparkly")) == ("gray", "gray", None)


def test_the_loader_maps_categories_keeps_the_authors_words_and_writes_them_back():
    doc = third_party_doc()
    doc["objects"][1]["color"] = "Grey"
    world = world_from_dict(doc)
    assert world.objects[1].color == "gray"
    assert [o.category for o in world.objects] == ["oven", "bookshelf", "counter", "tv_monitor"]
    assert [o.name for o in world.objects] == ["stove", "bookcase", "Kitchen counter", "TV"]
    assert world.rooms[0].type == "living_room" and world.rooms[0].label == "Living Room"
    doc = world_to_dict(world)
    assert [o["category"] for o in doc["objects"]] == ["stove", "bookcase", "Kitchen counter",
                                                        "TV"]
    assert doc["rooms"][0]["type"] == "Living Room"
    assert world_warnings(world) == []


@pytest.mark.slow
@pytest.mark.parametrize("goal", ["oven", "stove", "bookshelf", "bookcase", "counter", "tv"])
def test_every_synonym_of_a_goal_finds_the_object_the_world_calls_by_another(goal, encoder,
                                                                              tmp_path):
    path = tmp_path / "world.json"
    path.write_text(json.dumps(third_party_doc()))
    world = load_world(path)
    parsed = GoalParser(encoder).parse(goal)
    targets = GoalTruth(world).targets(parsed)
    assert len(targets) == 1, (goal, parsed)
    result = _episode(world, parsed, targets)
    assert result["success"], result
    assert result["stop_reason"] == "success"


def _episode(world, goal: Goal, targets: list[str]) -> dict:
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    reasoner = PriorReasoner(rooms="home")
    agent = make_agent("sysnav", body, SimDetector(world, scene.mesh, "ideal", seed=5),
                       reasoner, seed=5)
    run = run_episode(Assembled(scene, body, goal, agent, reasoner),
                      Episode("t", "w", START, goal.text, targets, 90.0), seed=5)
    return run.result.to_dict()


def test_an_unknown_category_loads_with_one_warning_and_is_found_as_written(encoder, tmp_path,
                                                                            caplog):
    doc = third_party_doc([_object(4, "aquarium", (6.6, 0.6, 0.5), (0.5, 1.0, 1.0)),
                           _object(5, "Aquarium", (0.5, 0.5, 0.5), (0.5, 0.5, 1.0))])
    path = tmp_path / "world.json"
    path.write_text(json.dumps(doc))
    with caplog.at_level(logging.WARNING, logger="sysnav.world"):
        world = load_world(path)
    lines = [r.getMessage() for r in caplog.records if "vocabulary" in r.getMessage()]
    assert len(lines) == 1 and "aquarium (1)" in lines[0] and "Aquarium (1)" in lines[0], lines
    assert {o.category for o in world.objects if o.category not in V.OBJECTS} == {"aquarium"}
    goal = GoalParser(encoder).parse("aquarium")
    assert goal.category == "aquarium"
    targets = GoalTruth(world).targets(goal)
    assert sorted(targets) == ["obj_4", "obj_5"]
    assert _episode(world, goal, targets)["success"]


class Recording:
    """A stand-in for a real open-vocabulary detector: it answers with the prompt string it
    matched, as YOLO-World does, and records the prompts it was given."""

    def __init__(self, answer: str) -> None:
        self.answer = answer
        self.prompts: list[str] = []

    def detect(self, rgb, prompts, image_id="", instance=None, depth=None,
               full=None) -> list[Detection]:
        self.prompts = list(prompts)
        mask = np.zeros(rgb.shape[:2], dtype=bool)
        mask[200:260, 500:540] = True
        return [Detection(self.answer, 0.8, mask, image_id)]


def test_a_real_detector_is_prompted_with_the_users_word_and_the_vocabularys(encoder):
    """The user's "stove" and the vocabulary's "oven" both go to the detector; what it finds
    under either is an oven to the rest of the agent."""
    goal = GoalParser(encoder).parse("find the stove")
    assert (goal.category, goal.word, goal.names) == ("oven", "stove", ("oven", "stove"))
    world = world_from_dict(third_party_doc())
    body = get_embodiment("wheeled")
    sim = Simulator(WorldScene(world), body, seed=1)
    obs = sim.reset(Pose(*START[:2], 0.0, START[2]))
    for answer in ("stove", "oven"):
        det = Recording(answer)
        perc = Perception(body, det, [goal.category], aliases={"stove": "oven"})
        update = perc.update(obs)
        assert det.prompts[:2] == ["oven", "stove"] and "tv_monitor" in det.prompts
        assert [d.category for d in update.detections] == ["oven"]
    same = GoalParser(encoder).parse("oven")
    assert same.word == "" and same.names == ("oven",)


def test_world_check_lists_the_words_the_vocabulary_does_not_know(tmp_path, capsys):
    doc = third_party_doc([_object(4, "aquarium", (6.6, 0.6, 0.5), (0.5, 1.0, 1.0))])
    path = tmp_path / "world.json"
    path.write_text(json.dumps(doc))
    assert main(["world", "check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "aquarium (1)" in out and "stove" not in out
    path.write_text(json.dumps(third_party_doc()))
    assert main(["world", "check", str(path)]) == 0
    assert "no problems" in capsys.readouterr().out
