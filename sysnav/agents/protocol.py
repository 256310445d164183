"""The ``Agent`` protocol (DESIGN.md section 3): what every caller of an agent uses.

An evaluation, ``sysnav run``, the benchmark and the ROS 2 node drive an agent through
``reset`` and ``act`` alone and read what it built through ``artifacts()``, so that nothing
outside ``sysnav.agents`` depends on how an agent is put together.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from sysnav.control.base_autonomy import NavStatus
from sysnav.perception.mapping import OccupancyMap
from sysnav.scene.graph import SceneGraph
from sysnav.types import Command, Detection, Goal, Observation


class Mode(StrEnum):
    """The agent's state machine: explore (mid level picks the next viewpoint), approach a
    target candidate, confirm it close up, done (stopped or gave up)."""

    EXPLORE = "explore"
    APPROACH = "approach"
    CONFIRM = "confirm"
    DONE = "done"


class Phase(StrEnum):
    """Where an agent's path and time go (the result line's breakdown): driving to a room
    to search (transit), covering the room it is in (coverage), frontier exploration with no
    room to cover (explore: the baselines, and SysNav once no room has anything left),
    approaching a candidate, confirming it close up."""

    TRANSIT = "transit"
    COVERAGE = "coverage"
    EXPLORE = "explore"
    APPROACH = "approach"
    CONFIRM = "confirm"


class StopReason(StrEnum):
    STOPPED = "stopped"
    GAVE_UP = "gave_up"


@dataclass
class AgentArtifacts:
    """What an agent built in an episode, for pictures, progress lines and result lines."""

    name: str
    mode: Mode
    stop_reason: StopReason | None
    map: OccupancyMap | None
    scene_graph: SceneGraph | None
    target: str | None
    current_room: str | None
    trajectory: np.ndarray
    nav_status: NavStatus
    events: list[tuple[float, str]]
    reasoner_calls: int = 0
    reasoner_fallbacks: int = 0
    timings: dict[str, list[float]] = field(default_factory=dict)
    detections: list[Detection] = field(default_factory=list)
    waypoint: np.ndarray | None = None
    reasoner_calls_by_kind: dict[str, int] = field(default_factory=dict)
    path: np.ndarray | None = None
    path_by_phase: dict[str, float] = field(default_factory=dict)
    time_by_phase: dict[str, float] = field(default_factory=dict)


class Agent(Protocol):
    name: str

    def reset(self, goal: Goal) -> None: ...

    def act(self, observation: Observation) -> Command: ...

    def retarget(self, goal: Goal) -> None:
        """Search for ``goal`` next, keeping the map and scene graph built so far (a robot
        given its next instruction)."""
        ...

    def artifacts(self) -> AgentArtifacts: ...
