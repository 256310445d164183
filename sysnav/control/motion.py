"""Path following and one motion module per embodiment.

The follower picks a look-ahead point on the chosen local path; the motion module turns it into
a command within the embodiment's limits: holonomic bases (wheeled mecanum, quadruped) move
straight toward it while turning to face it; the humanoid turns in place first and keeps its
lateral velocity within its small limit; the Habitat adapter turns the same intent into
discrete actions. Speed falls near obstacles.
"""

from __future__ import annotations

import math

import numpy as np

from sysnav.embodiments import Embodiment
from sysnav.types import Command, DiscreteAction


def speed_scale(clearance: float, body: Embodiment, floor_speed: float = 0.25) -> float:
    """Share of top speed: 1 with half a metre to spare, down to a quarter when brushing
    past, but never below ``floor_speed`` m/s. A quarter of a humanoid's 0.6 m/s is 0.15 m/s,
    and a table or a door is always within half a metre, so it would walk whole apartments at
    that pace; a quarter of the wheeled and quadruped top speeds is already at or above the
    floor."""
    floor = min(1.0, max(0.25, floor_speed / body.max_vx))
    return float(np.clip((clearance - body.radius) / 0.5, floor, 1.0))


class MotionModule:
    def __init__(self, body: Embodiment) -> None:
        self.body = body

    def command(self, target: np.ndarray, scale: float, final: bool, align: float = 0.5
                ) -> Command:
        """Velocity toward a robot-frame ``target``; ``final`` slows for arrival. A robot that
        cannot move sideways turns in place while the target is more than ``align`` radians
        off its heading (tighter in tight passages, where driving off-line touches)."""
        b = self.body
        dist = float(np.linalg.norm(target))
        angle = math.atan2(target[1], target[0])
        v = min(b.max_vx * scale, (0.8 * dist + 0.05) if final else b.max_vx * scale)
        wz = float(np.clip(1.5 * angle, -b.max_wz, b.max_wz))
        if b.holonomic:
            direction = target / max(dist, 1e-6)
            vx, vy = v * direction[0], v * direction[1]
            if vx < 0:
                vx = max(vx, -b.max_vx_back)
            return Command(vx=float(vx), vy=float(np.clip(vy, -b.max_vy, b.max_vy)), wz=wz)
        if abs(angle) > align:
            return Command(vx=0.0, vy=0.0, wz=wz)
        vx = v * math.cos(angle)
        vy = float(np.clip(v * math.sin(angle), -b.max_vy, b.max_vy))
        return Command(vx=float(vx), vy=vy, wz=wz)


class DiscreteAdapter:
    """Habitat's actions for a robot-frame target: turn toward it, then step forward.

    A turn that would undo the last one, toward a target within one turn step, is a step
    forward instead. The local planner's paths are laid out in the robot's frame, so the
    target it offers moves with the heading: with the way ahead half-way between two of
    the headings the turns can reach, the robot would turn left and right in place for
    ever."""

    def __init__(self, body: Embodiment) -> None:
        self.body = body
        self._last_turn: DiscreteAction | None = None

    def command(self, target: np.ndarray, scale: float, final: bool, align: float = 0.5
                ) -> Command:
        """``align`` is the continuous modules' (a discrete body always turns in place, by
        its own fixed step, until the target is within half a step of its heading)."""
        angle = math.atan2(target[1], target[0])
        turn = DiscreteAction.LEFT if angle > 0 else DiscreteAction.RIGHT
        undo = self._last_turn is not None and turn != self._last_turn
        if abs(angle) > self.body.turn_step / 2 and not (
                undo and abs(angle) <= self.body.turn_step):
            self._last_turn = turn
            return Command(action=turn)
        self._last_turn = None
        return Command(action=DiscreteAction.FORWARD)


def as_discrete(cmd: Command, body: Embodiment) -> Command:
    """A command in the body's own terms: for a discrete body, the action nearest a velocity
    command: a step for a straight move forward, else a turn its way. Habitat has neither
    "wait" nor "back up": a robot told to hold still or to back off turns left, which at least
    shows it more of the room."""
    if not body.discrete or cmd.stop or cmd.action is not None:
        return cmd
    if cmd.vx > 1e-6 and abs(cmd.wz) < 1e-6:
        return Command(action=DiscreteAction.FORWARD)
    return Command(action=DiscreteAction.RIGHT if cmd.wz < 0 else DiscreteAction.LEFT)


def motion_module(body: Embodiment) -> MotionModule | DiscreteAdapter:
    return DiscreteAdapter(body) if body.discrete else MotionModule(body)
