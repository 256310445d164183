"""Approaching a target candidate and confirming it close up, as outcomes for the agent.

``TargetApproach.step`` drives the base autonomy to an approach pose (or, while the floor
round the object is unmapped, closer to it) and says how it went: still moving, arrived (in
reach and in sight), or put off with a reason. ``TargetConfirm`` then holds the robot for up
to ``confirm_views`` panoramas and says whether the instance was detected again and still
reads as the goal: a picture taken for a mirror from across the room is seen for what it is
from here (labels are fused per instance); a false detection on a bare wall is not detected
again. Neither calls back into the agent: the agent turns an outcome into its next mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from sysnav.control.base_autonomy import BaseAutonomy, NavStatus
from sysnav.embodiments import Embodiment
from sysnav.perception.instances import ObjectInstance
from sysnav.perception.mapping import OccupancyMap
from sysnav.planning.targets import (approach_pose, box_gap, closer_pose, in_reach,
                                     stop_tolerance)
from sysnav.scene.graph import ObjectNode, SceneGraph
from sysnav.types import Command, Observation, Pose


class Outcome(StrEnum):
    MOVING = "moving"
    ARRIVED = "arrived"
    PUT_OFF = "put_off"
    HOLD = "hold"
    CONFIRMED = "confirmed"
    REJECTED = "rejected"


@dataclass
class Step:
    outcome: Outcome
    command: Command
    why: str = ""


@dataclass
class PlanClock:
    """When the agent last planned; shared by exploring and approaching, so that a plan
    made in one mode holds for ``plan_period`` in the next. ``busy`` marks a step that
    already did heavy work (a panorama, the scene graph): a plan that merely fell due then
    waits, at most ``max_wait`` past its time, so that periodic jobs do not pile onto one
    step; an expired plan (an event asked for it) does not wait. Where every step brings a
    panorama (a camera's frame each step, the Habitat profile) nothing is spread: there is
    no quieter step to move to."""

    at: float = -1e9
    pace: bool = False
    max_wait: float = 0.3
    busy: bool = False
    _heavy_before: bool = False
    _every_step: bool = False

    def wait(self) -> float:
        """How long past its time a job that falls due now may wait."""
        return self.max_wait if self.busy else 0.0

    def due(self, t: float, period: float) -> bool:
        return self.at == -1e9 or t - self.at >= period + self.wait()

    def new_step(self, heavy: bool) -> None:
        self._every_step = heavy and self._heavy_before
        self.busy = self.pace and heavy and not self._heavy_before
        self._heavy_before = heavy

    def heavy(self) -> None:
        """This step did heavy work: what merely falls due waits for the next (not where
        every step is heavy: a plan put off there waited a whole frame, a second in the
        Habitat profile)."""
        self.busy = self.pace and not self._every_step

    def planned(self, t: float) -> None:
        self.at = t
        self.heavy()

    def expire(self) -> None:
        self.at = -1e9


class TargetApproach:
    def __init__(self, body: Embodiment, plan_period: float, patience: float) -> None:
        self.body = body
        self.plan_period = plan_period
        self.patience = patience
        self.goal: np.ndarray | None = None
        self.final = True
        self._closest = (np.inf, 0.0)

    def start(self, t: float) -> None:
        self.goal = None
        self._closest = (np.inf, t)

    def step(self, obs: Observation, here: np.ndarray, node: ObjectNode, graph: SceneGraph,
             occ: OccupancyMap, nav: BaseAutonomy, scan: np.ndarray, clock: PlanClock
             ) -> Step:
        if self.goal is None or clock.due(obs.t, self.plan_period):
            clock.planned(obs.t)
            near = self.body.camera_min_range
            goal = approach_pose(occ.grid, occ.free(), occ.occupied(), node, here,
                                 self.body.radius, occ.top, min_gap=near)
            self.final = goal is not None
            if goal is None:
                # Seen from afar, the floor round the object is not mapped yet: head for
                # its unmapped surroundings and look again.
                seen = [graph.viewpoints[v].position[:2] for v, o in graph.viewpoint_objects
                        if o == node.id and v in graph.viewpoints]
                goal = closer_pose(occ.grid, occ.free(), occ.occupied(), node, here,
                                   self.body.radius, occ.top, np.array(seen).reshape(-1, 2),
                                   near)
                if goal is None or np.linalg.norm(goal - here) < 0.5:
                    return Step(Outcome.PUT_OFF, Command(), "no approach pose")
            self.goal = goal
            nav.set_waypoint(goal, stop_tolerance(node, goal) if self.final else None)
        gap = float(box_gap(node, here[None])[0])
        if gap < self._closest[0] - 0.2:
            self._closest = (gap, obs.t)
        elif obs.t - self._closest[1] > self.patience:
            return Step(Outcome.PUT_OFF, Command(), "no progress")
        cmd = nav.step(obs.pose, occ, obs.t, obs.bumped, scan, replan_wait=clock.wait())
        if nav.status is NavStatus.REACHED and not self.final:
            clock.expire()
            return Step(Outcome.MOVING, Command())
        if nav.status is NavStatus.REACHED or (
                self.final and in_reach(occ.grid, occ.free(), occ.occupied(), occ.top, node,
                                        here, self.goal)):
            return Step(Outcome.ARRIVED, Command())
        if nav.status.failed:
            return Step(Outcome.PUT_OFF, Command(), str(nav.status))
        return Step(Outcome.MOVING, cmd)


class TargetConfirm:
    def __init__(self, body: Embodiment, category: str, views: int) -> None:
        self.body = body
        self.category = category
        self.views = views
        self._from: tuple[int, float] = (0, 0.0)

    def start(self, panoramas: int, t: float) -> None:
        self._from = (panoramas, t)

    def step(self, obs: Observation, node: ObjectNode, inst: ObjectInstance | None,
             panoramas: int) -> Step:
        start_views, start_t = self._from
        if inst is not None and inst.category != self.category:
            return Step(Outcome.REJECTED, Command(), f"seen close up as {inst.category}")
        if inst is None or inst.last_seen < start_t:
            if panoramas - start_views < self.views and obs.t - start_t < 3.0 * self.views:
                return Step(Outcome.HOLD, self.hold(obs.pose, node))
            return Step(Outcome.REJECTED, Command(), "not seen again close up")
        return Step(Outcome.CONFIRMED, Command.halt())

    def hold(self, pose: Pose, node: ObjectNode) -> Command:
        """Stand still; a robot that cannot (Habitat's actions all move) turns toward the
        object instead, so that its narrow camera keeps it in view."""
        if not self.body.discrete:
            return Command()
        bearing = math.remainder(math.atan2(node.center[1] - pose.y, node.center[0] - pose.x)
                                 - pose.yaw, 2 * math.pi)
        return Command(wz=-1.0 if bearing < 0 else 1.0)
