"""What the reasoner is told of the scene graph: object and room nodes as the protocol's
``ObjectInfo`` and ``RoomInfo`` (the graph's own nodes never cross into the reasoner)."""

from __future__ import annotations

import numpy as np

from sysnav.perception.instances import ObjectInstance
from sysnav.planning.frontiers import Frontier
from sysnav.reasoning.protocol import ObjectInfo, RoomInfo
from sysnav.scene.graph import ObjectNode, RoomNode, SceneGraph


def object_info(node: ObjectNode, inst: ObjectInstance | None = None) -> ObjectInfo:
    """An object node, with its best view when the instance is given."""
    image = inst.best_view if inst is not None else None
    return ObjectInfo(node.id, node.category, node.confidence, node.center, node.size,
                      dict(node.attributes), image)


def room_info(graph: SceneGraph, room: RoomNode, robot: np.ndarray,
              glimpses: list[ObjectInfo] | None = None, coverage: float | None = None
              ) -> RoomInfo:
    """A room node with its objects, its distance from ``robot``, the goal's glimpses there
    and how much of it has been covered."""
    objs = [object_info(o) for o in graph.objects_in(room.id)]
    return RoomInfo(room.id, room.type, room.type_confidence, objs,
                    float(np.linalg.norm(np.asarray(room.centroid) - robot)), room.area,
                    room.state, room.centroid, room.polygon, glimpses=list(glimpses or []),
                    coverage=coverage)


# Objects within this distance of a frontier's centroid describe what lies beyond it.
FRONTIER_CONTEXT = 3.0


def frontier_infos(frontiers: list[Frontier], objects: list[ObjectNode],
                   glimpses: list[ObjectInfo], cell_area: float,
                   context: float = FRONTIER_CONTEXT) -> list[RoomInfo]:
    """Frontiers as the reasoner's candidates (``frontier_<id>``, of unknown type): each
    described by the objects seen within ``context`` of it, the goal's glimpses there, its
    geodesic distance and its size. A frontier is not a room, but what is seen round an
    opening is what a room beyond it is judged by."""
    centres = np.array([o.center[:2] for o in objects]).reshape(-1, 2)
    at = np.array([o.center[:2] for o in glimpses]).reshape(-1, 2)
    out = []
    for f in frontiers:
        near = np.linalg.norm(centres - f.centroid, axis=1) < context
        seen = np.linalg.norm(at - f.centroid, axis=1) < context
        out.append(RoomInfo(f"frontier_{f.id}", "unknown", 0.0,
                            [object_info(o) for o, n in zip(objects, near) if n], f.distance,
                            float(f.size) * cell_area, "unvisited", tuple(f.centroid),
                            glimpses=[o for o, n in zip(glimpses, seen) if n]))
    return out
