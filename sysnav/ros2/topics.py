"""The topic names of the CMU autonomy stack's interface, each one remappable.

A remap is ``NAME:=TOPIC`` where NAME is a field below (``scan``) or the default topic
(``/registered_scan``), as ROS 2's own ``-r from:=to`` reads.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from sysnav.errors import SysNavInputError


@dataclass(frozen=True)
class Topics:
    scan: str = "/registered_scan"
    odometry: str = "/state_estimation"
    image: str = "/camera/image"
    compressed: str = "/camera/image/compressed"
    # The simulator's panorama depth (32FC1) and instance ids (32SC1), stamped as the image:
    # what the simulated detector reads; a real robot publishes neither.
    depth: str = "/camera/depth"
    instance: str = "/camera/instance"
    instruction: str = "/target_object_instruction"
    way_point: str = "/way_point"
    boundary: str = "/navigation_boundary"
    cmd_vel: str = "/cmd_vel"
    scene_graph: str = "/sysnav/scene_graph"
    status: str = "/sysnav/status"
    answer: str = "/target_object_answer"
    clock: str = "/clock"

    def remapped(self, remaps: list[str]) -> "Topics":
        by_topic = {getattr(self, f.name): f.name for f in fields(self)}
        names = {f.name for f in fields(self)}
        changes: dict[str, str] = {}
        for text in remaps:
            name, sep, topic = text.partition(":=")
            if not sep or not name or not topic:
                raise SysNavInputError(f"remap {text!r}: expected NAME:=TOPIC, e.g. "
                                       f"scan:=/velodyne_points")
            key = name if name in names else by_topic.get(name)
            if key is None:
                raise SysNavInputError(f"remap {text!r}: no topic {name!r}; remappable: "
                                       f"{', '.join(sorted(names))}")
            changes[key] = topic if topic.startswith("/") else "/" + topic
        return replace(self, **changes)
