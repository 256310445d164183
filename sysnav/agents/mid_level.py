"""The mid level as a plug-in: what the agent asks of whatever decides where to look next.

SysNav's room-based planning (``sysnav.agents.rooms``) and the two frontier baselines
(``sysnav.agents.frontier``) implement ``MidLevel`` and are composed into the one agent, so
an evaluation swaps the mid level and nothing else: the same perception, scene graph,
target approach and base autonomy run under each. ``AgentParts`` is what a mid level may
read: the episode's modules, built by the agent at ``reset``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from sysnav.agents.config import SysNavConfig
from sysnav.agents.protocol import Phase
from sysnav.control.base_autonomy import BaseAutonomy
from sysnav.embodiments import Embodiment
from sysnav.perception.pipeline import Perception
from sysnav.planning.targets import TargetManager
from sysnav.reasoning.protocol import ObjectInfo, Reasoner
from sysnav.scene.builder import SceneGraphBuilder
from sysnav.scene.graph import ObjectNode
from sysnav.types import Detection, Goal, Observation


class Track:
    """The robot's positions so far, in an array that grows by doubling: the whole track is
    read at every step on a robot (the navigator reads ``artifacts()`` a scan), so it is
    never rebuilt from a list. Rows already written never change, so a view is safe."""

    def __init__(self) -> None:
        self._xy = np.zeros((256, 2))
        self._n = 0

    def append(self, x: float, y: float) -> None:
        if self._n == len(self._xy):
            self._xy = np.vstack([self._xy, np.zeros_like(self._xy)])
        self._xy[self._n] = (x, y)
        self._n += 1

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, key: slice) -> np.ndarray:
        return self._xy[:self._n][key]

    def array(self) -> np.ndarray:
        return self._xy[:self._n]


@dataclass
class AgentParts:
    body: Embodiment
    goal: Goal
    reasoner: Reasoner
    config: SysNavConfig
    seed: int
    perception: Perception
    builder: SceneGraphBuilder
    nav: BaseAutonomy
    targets: TargetManager
    trajectory: Track = field(default_factory=Track)
    events: list[tuple[float, str]] = field(default_factory=list)
    timings: dict[str, list[float]] = field(default_factory=dict)
    detections: list[Detection] = field(default_factory=list)

    def event(self, t: float, text: str) -> None:
        self.events.append((round(t, 1), text))

    @contextmanager
    def timed(self, name: str) -> Iterator[None]:
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.timings.setdefault(name, []).append((time.perf_counter() - t0) * 1000)

    def glimpses(self) -> list[ObjectInfo]:
        """Instances of the goal category detected but not confirmed yet. The detector
        reports a shelf across the building once, at the edge of its range, and fusion waits
        for a second view before it makes an object node; until then the glimpse is
        evidence for where to look. So are the goal's bearings, detections too small or far
        to place in 3D (``Bearing``)."""
        fusion = self.perception.fusion
        seen = [ObjectInfo(inst.id, inst.category, float(inst.confidence),
                           tuple(float(v) for v in inst.center),
                           tuple(float(v) for v in inst.size))
                for inst in fusion.instances.values()
                if inst.category == self.goal.category and not inst.confirmed(fusion.config)]
        occ = self.perception.map
        for b in self.perception.bearings:
            at = b.point(occ) if b.category == self.goal.category else None
            if at is not None:
                seen.append(ObjectInfo(b.id, b.category, b.confidence,
                                       tuple(float(v) for v in at), (0.0, 0.0, 0.0)))
        return seen

    def nearest_first(self, nodes: list[ObjectNode], here: np.ndarray) -> list[ObjectNode]:
        return sorted(nodes, key=lambda o: np.linalg.norm(np.asarray(o.center[:2]) - here))

    def verified_target(self, t: float, here: np.ndarray) -> tuple[ObjectNode, str] | None:
        """The nearest candidate whose constraints hold (checked on demand, paper IV-A)."""
        g = self.builder.graph
        insts = self.perception.fusion.instances
        self.targets.recheck(g, insts)
        for node in self.nearest_first(self.targets.candidates(g, t), here):
            if self.targets.verify(node, g, insts):
                return node, f"target candidate {node.id} ({node.category})"
        return None


class MidLevel(Protocol):
    """Where to look next. Called by the agent in this order each step: ``on_panorama``
    at panorama rate, ``on_graph`` and ``choose_target`` once the scene graph is updated,
    ``reached``/``failed`` for the waypoint the base autonomy finished with, and
    ``next_waypoint`` when a new one is due."""

    name: str

    def reset(self, parts: AgentParts) -> None: ...

    def on_panorama(self, obs: Observation) -> None: ...

    def on_graph(self, t: float, new_rooms: list[str], here: np.ndarray,
                 exploring: bool) -> bool:
        """Take in the updated scene graph; True when the plan must be made again now."""
        ...

    def choose_target(self, t: float, here: np.ndarray) -> tuple[ObjectNode, str] | None:
        """A candidate to approach, with the event that says why, or None."""
        ...

    def reached(self, waypoint: np.ndarray) -> None: ...

    def failed(self, waypoint: np.ndarray) -> None: ...

    def next_waypoint(self, t: float, here: np.ndarray) -> np.ndarray | None: ...

    def phase(self, here: np.ndarray) -> Phase:
        """What exploring from ``here`` toward the current waypoint is for."""
        ...

    @property
    def current_room(self) -> str | None: ...
