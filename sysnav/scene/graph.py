"""The scene graph core: typed nodes and edges, export, nothing about how it is filled.

Kept apart from the builders (as Spark-DSG keeps its core apart from Hydra's pipeline), so a
real robot's own pipeline can fill the same graph and every consumer reads one structure.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import networkx as nx
import numpy as np

SCENE_GRAPH_FORMAT = "sysnav-scene-graph/1"
ROOM_STATES = ("unvisited", "exploring", "covered")


@dataclass
class RoomNode:
    id: str
    mask: np.ndarray
    polygon: np.ndarray
    type: str = "unknown"
    type_confidence: float = 0.0
    state: str = "unvisited"
    best_view: str | None = None
    best_view_cells: int = 0
    area: float = 0.0
    centroid: tuple[float, float] = (0.0, 0.0)


@dataclass
class ViewpointNode:
    id: str
    position: tuple[float, float, float]
    coverage: np.ndarray
    room: str | None = None
    image: bytes | None = None
    image_id: str = ""


@dataclass
class ObjectNode:
    id: str
    category: str
    confidence: float
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    attributes: dict[str, Any] = field(default_factory=dict)
    room: str | None = None
    rejected: bool = False


@dataclass
class Edge:
    kind: str
    source: str
    target: str
    attrs: dict[str, Any] = field(default_factory=dict)


EDGE_KINDS = ("room-room", "room-viewpoint", "room-object", "viewpoint-object", "object-object")


class SceneGraph:
    """The graph. The builder fills its layers; everything else that changes a node (the
    room's type and exploration state, an object's attributes, relations, rejection) goes
    through the mutation methods, which check that the node exists and the value is one
    the graph allows, and record the node in ``take_changes()``."""

    def __init__(self) -> None:
        self.rooms: dict[str, RoomNode] = {}
        self.viewpoints: dict[str, ViewpointNode] = {}
        self.objects: dict[str, ObjectNode] = {}
        self.room_edges: dict[tuple[str, str], tuple[float, float]] = {}
        self.viewpoint_objects: set[tuple[str, str]] = set()
        self.relations: dict[tuple[str, str], str] = {}
        self.t = 0.0
        self._changed: set[str] = set()

    def _room(self, room_id: str) -> RoomNode:
        if room_id not in self.rooms:
            raise KeyError(f"no room {room_id!r} in the scene graph")
        return self.rooms[room_id]

    def _object(self, object_id: str) -> ObjectNode:
        if object_id not in self.objects:
            raise KeyError(f"no object {object_id!r} in the scene graph")
        return self.objects[object_id]

    def mark(self, *ids: str) -> None:
        """Record nodes the builder added or removed (a room re-segmented in place is not
        recorded: its id, type and state stay)."""
        self._changed.update(ids)

    def take_changes(self) -> set[str]:
        """The ids of the nodes changed since the last call."""
        out, self._changed = self._changed, set()
        return out

    def set_room_state(self, room_id: str, state: str) -> None:
        if state not in ROOM_STATES:
            raise ValueError(f"room state {state!r}; expected one of {', '.join(ROOM_STATES)}")
        room = self._room(room_id)
        if room.state != state:
            room.state = state
            self._changed.add(room_id)

    def set_room_type(self, room_id: str, type_: str, confidence: float) -> None:
        room = self._room(room_id)
        room.type, room.type_confidence = type_, confidence
        self._changed.add(room_id)

    def set_attribute(self, object_id: str, name: str, value: Any) -> None:
        self._object(object_id).attributes[name] = value
        self._changed.add(object_id)

    def reject(self, object_id: str) -> None:
        """Not the goal: kept in the graph (it is still an object there), never a candidate."""
        self._object(object_id).rejected = True
        self._changed.add(object_id)

    def reconsider(self, object_id: str) -> None:
        """A rejected object a candidate again (the best left once the search is over)."""
        self._object(object_id).rejected = False
        self._changed.add(object_id)

    def clear_rejections(self) -> None:
        """Every object a candidate again: rejections answer one goal, and a new goal (a
        robot given its next instruction) asks its own question of the same objects."""
        for obj in self.objects.values():
            if obj.rejected:
                obj.rejected = False
                self._changed.add(obj.id)

    def relate(self, a: str, b: str, relation: str) -> None:
        """An on-demand object-object edge (paper IV-A: inferred only when a goal asks)."""
        self._object(a), self._object(b)
        if a == b or not relation:
            raise ValueError(f"relation {relation!r} from {a} to {b}")
        self.relations[(a, b)] = relation
        self._changed.update((a, b))

    def edges(self) -> list[Edge]:
        """Every edge of the five kinds; room-viewpoint and room-object edges come from the
        nodes' room fields, so each node has at most one room edge by construction."""
        out = [Edge("room-room", a, b, {"door": list(d)})
               for (a, b), d in sorted(self.room_edges.items())]
        out += [Edge("room-viewpoint", v.room, v.id) for v in self.viewpoints.values() if v.room]
        out += [Edge("room-object", o.room, o.id) for o in self.objects.values() if o.room]
        out += [Edge("viewpoint-object", v, o) for v, o in sorted(self.viewpoint_objects)
                if o in self.objects]
        out += [Edge("object-object", a, b, {"relation": r})
                for (a, b), r in sorted(self.relations.items())
                if a in self.objects and b in self.objects]
        return out

    def objects_in(self, room_id: str) -> list[ObjectNode]:
        return [o for o in self.objects.values() if o.room == room_id and not o.rejected]

    def neighbours(self, room_id: str) -> list[str]:
        return sorted({b if a == room_id else a for a, b in self.room_edges if room_id in (a, b)})

    def to_dict(self) -> dict[str, Any]:
        def r3(v) -> list[float]:
            return [round(float(x), 3) for x in v]

        return {
            "format": SCENE_GRAPH_FORMAT, "t": round(self.t, 2),
            "rooms": [{"id": r.id, "type": r.type, "type_confidence": round(r.type_confidence, 3),
                       "polygon": [r3(p) for p in r.polygon], "state": r.state,
                       "area": round(r.area, 2), "best_view": r.best_view}
                      for r in self.rooms.values()],
            "viewpoints": [{"id": v.id, "position": r3(v.position), "room": v.room}
                           for v in self.viewpoints.values()],
            "objects": [{"id": o.id, "category": o.category, "confidence": round(o.confidence, 3),
                         "center": r3(o.center), "size": r3(o.size), "attributes": o.attributes,
                         "room": o.room, **({"rejected": True} if o.rejected else {})}
                        for o in self.objects.values()],
            "edges": [{"kind": e.kind, "source": e.source, "target": e.target, **e.attrs}
                      for e in self.edges()],
        }

    def to_networkx(self) -> nx.MultiDiGraph:
        g = nx.MultiDiGraph()
        for r in self.rooms.values():
            g.add_node(r.id, layer="room", type=r.type, state=r.state)
        for v in self.viewpoints.values():
            g.add_node(v.id, layer="viewpoint", position=v.position)
        for o in self.objects.values():
            g.add_node(o.id, layer="object", category=o.category, confidence=o.confidence)
        for e in self.edges():
            g.add_edge(e.source, e.target, kind=e.kind, **e.attrs)
        return g
