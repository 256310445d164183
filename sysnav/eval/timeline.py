"""``TargetTimeline``: when a target was first in view, glimpsed and confirmed, and its room.

Where an episode's time went between those moments tells the losses apart: a target in view
for a minute before the detector reported it is the detector's; one reported long before an
object node stood on it is fusion's; one confirmed long before the robot stopped is the
approach's; one first in view late is the search's. It is the harness's record (it reads
the truth: the simulated detector's views, the targets' footprints), never the agent's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sysnav.agents.protocol import Agent
from sysnav.sim.scoring import on_a_target
from sysnav.sim.world import World

CONFIRM_PERIOD = 1.0


class TargetTimeline:
    def __init__(self, world: World, detector: Any, target_ids: list[str], category: str
                 ) -> None:
        objects = world.object_by_id()
        self.targets = [objects[t] for t in target_ids if t in objects]
        self.ids = [t.id for t in self.targets]
        self.detector = detector
        self.category = category
        rooms = world.room_by_id()
        self._room_type = {t.id: rooms[t.room].type if t.room in rooms else None
                           for t in self.targets}
        self.seen_s: float | None = None
        self.glimpsed_s: float | None = None
        self.confirmed_s: float | None = None
        self._glimpsed_id: str | None = None
        self._checked = -np.inf

    def step(self, t: float, agent: Agent) -> None:
        """After a step at time ``t``: what is new since the last."""
        det = self.detector
        if self.seen_s is None and hasattr(det, "in_view") and det.in_view(self.ids):
            self.seen_s = t
        reported = getattr(det, "reported", None)
        if self.glimpsed_s is None and reported is not None:
            hit = next((i for i in self.ids if self.category in reported.get(i, ())), None)
            if hit is not None:
                self.glimpsed_s, self._glimpsed_id = t, hit
        if self.confirmed_s is None and self.glimpsed_s is not None and \
                t - self._checked >= CONFIRM_PERIOD:
            self._checked = t
            graph = agent.artifacts().scene_graph
            if graph is not None and any(on_a_target(self.targets, o.center) for o in
                                         graph.objects.values()
                                         if o.category == self.category):
                self.confirmed_s = t

    def as_dict(self, start: tuple[float, float]) -> dict[str, Any]:
        """The result line's ``target`` field; the room is that of the target first
        glimpsed, else of the one nearest the start."""
        if not self.targets:
            return {}
        tid = self._glimpsed_id or min(self.ids, key=lambda i: float(np.hypot(
            *np.subtract(self.targets[self.ids.index(i)].center[:2], start))))
        return {"room": self._room_type[tid], "seen_s": self.seen_s,
                "glimpsed_s": self.glimpsed_s, "confirmed_s": self.confirmed_s}
