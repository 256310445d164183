"""``Recovery``: what the base autonomy does when it is not getting anywhere (as Nav2 names
its recoveries): back away from the nearest obstacle for ``backoff_time`` and replan; after
``max_recoveries`` in a row for one waypoint, give up on it. Repeated bumps start one too.
"""

from __future__ import annotations

import math

import numpy as np

from sysnav.embodiments import Embodiment
from sysnav.types import Command, Pose

BUMPS = 3


class Recovery:
    def __init__(self, body: Embodiment, max_recoveries: int, backoff_time: float) -> None:
        self.body = body
        self.max_recoveries = max_recoveries
        self.backoff_time = backoff_time
        self.count = 0
        self.bumps = 0
        self.until = -1.0

    def reset(self) -> None:
        """A new waypoint: its recoveries are counted afresh."""
        self.count = 0

    def note(self, bumped: bool) -> None:
        self.bumps = self.bumps + 1 if bumped else max(0, self.bumps - 1)

    @property
    def bumped_out(self) -> bool:
        return self.bumps >= BUMPS

    def backing_off(self, t: float) -> bool:
        return t < self.until

    def begin(self, t: float) -> bool:
        """Start a recovery at ``t``; False (give up) when this waypoint has had its share."""
        self.count += 1
        self.bumps = 0
        if self.count > self.max_recoveries:
            return False
        self.until = t + self.backoff_time
        return True

    def backoff(self, obstacles: np.ndarray, pose: Pose) -> Command:
        """Move away from the nearest obstacle, slowly."""
        here = np.array([pose.x, pose.y])
        if len(obstacles) == 0:
            return Command()
        rel = obstacles - here
        nearest = rel[int(np.argmin(np.linalg.norm(rel, axis=1)))]
        away = -nearest / max(np.linalg.norm(nearest), 1e-6)
        c, s = math.cos(-pose.yaw), math.sin(-pose.yaw)
        body = np.array([c * away[0] - s * away[1], s * away[0] + c * away[1]])
        if self.body.discrete:
            return Command()
        v = 0.25
        vy = float(np.clip(v * body[1], -self.body.max_vy, self.body.max_vy))
        vx = float(np.clip(v * body[0], -self.body.max_vx_back, self.body.max_vx))
        return Command(vx=vx, vy=vy)
