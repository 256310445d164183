"""Room types are asked of the reasoner when a decision needs them and the evidence is new:
on demand from a room constraint, again once the room is covered or its kinds of object have
doubled, never twice for the same evidence."""

from __future__ import annotations

import numpy as np

from sysnav.planning.room_typing import RoomTyping
from sysnav.planning.targets import TargetManager
from sysnav.reasoning.embedding import shared_encoder
from sysnav.reasoning.prior import PriorReasoner
from sysnav.scene.graph import ObjectNode, RoomNode, SceneGraph
from sysnav.types import Constraint, Goal


def _room(g: SceneGraph, rid: str, **kw) -> None:
    g.rooms[rid] = RoomNode(rid, np.zeros(0, dtype=np.int64), np.zeros((0, 2)), **kw)


def _add(g: SceneGraph, rid: str, *categories: str) -> None:
    for c in categories:
        oid = f"obj_{len(g.objects)}"
        g.objects[oid] = ObjectNode(oid, c, 0.9, (1.0, 1.0, 0.5), (0.4, 0.4, 0.8), room=rid)


def _asked(reasoner: PriorReasoner) -> int:
    return sum(r.kind == "room_category" for r in reasoner.log.records)


def test_a_room_is_typed_again_only_on_new_evidence():
    reasoner = PriorReasoner(shared_encoder(), rooms="home")
    typing = RoomTyping(reasoner)
    g = SceneGraph()
    _room(g, "room_0")
    assert not typing.settle(g, "room_0"), "nothing seen there: nothing to ask"
    _add(g, "room_0", "wardrobe")
    assert typing.settle(g, "room_0") and g.rooms["room_0"].type != "unknown"
    assert not typing.settle(g, "room_0"), "the same evidence, the same answer"
    _add(g, "room_0", "wardrobe")
    assert not typing.settle(g, "room_0"), "one more of a kind already seen says nothing new"
    _add(g, "room_0", "bed")
    assert typing.settle(g, "room_0"), "two kinds where one was: asked again"
    _add(g, "room_0", "nightstand")
    assert not typing.settle(g, "room_0"), "three kinds where two were: not yet"
    g.set_room_state("room_0", "covered")
    assert typing.settle(g, "room_0"), "covered: all it shows, asked once more"
    assert g.rooms["room_0"].type == "bedroom"
    _add(g, "room_0", "lamp", "picture")
    assert not typing.settle(g, "room_0")
    _add(g, "room_0", "mirror", "cushion", "plant")
    assert typing.settle(g, "room_0"), "eight kinds where three were"
    assert _asked(reasoner) == 4


def test_a_room_constraint_asks_the_type_of_the_candidates_room_on_demand():
    reasoner = PriorReasoner(shared_encoder(), rooms="home")
    g = SceneGraph()
    _room(g, "room_0", state="exploring")
    _room(g, "room_1", state="exploring")
    _add(g, "room_0", "plant", "sink", "toilet", "shower")
    _add(g, "room_1", "bed", "wardrobe")
    goal = Goal("plant", [Constraint("room", "bathroom")], "plant, in the bathroom")
    manager = TargetManager(reasoner, goal)
    assert manager.verify(g.objects["obj_0"], g, {}) is True
    assert g.rooms["room_0"].type == "bathroom"
    assert g.rooms["room_1"].type == "unknown", "no decision needed the bedroom's type"
    assert _asked(reasoner) == 1
