"""What the reasoner is told of the scene graph: object and room nodes as the protocol's
``ObjectInfo`` and ``RoomInfo`` (the graph's own nodes never cross into the reasoner)."""

from __future__ import annotations

import numpy as np

from sysnav.perception.instances import ObjectInstance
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
