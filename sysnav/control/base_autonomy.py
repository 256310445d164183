"""``BaseAutonomy``: reach the waypoint the mid level hands down, safely.

Each step: replan the global path on the robot's map when it is stale or blocked, take a carrot
point on it, let the local planner pick a free primitive toward the carrot, follow it through
the embodiment's motion module. Two named parts judge and recover: the ``ProgressChecker``
(no progress along the path for a while, or standing still) and the ``Recovery`` (back off
and replan; after repeated recoveries report ``stuck``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from sysnav.control.global_planner import PlannerConfig, plan_path
from sysnav.control.local_planner import LocalPlan, LocalPlanner, LocalPlannerConfig
from sysnav.control.motion import motion_module, speed_scale
from sysnav.control.progress import ProgressChecker
from sysnav.control.recovery import Recovery
from sysnav.embodiments import Embodiment
from sysnav.grid import beside
from sysnav.perception.mapping import OccupancyMap
from sysnav.perception.scan_filter import denoise_ranges
from sysnav.perception.scan_memory import BlindMemory
from sysnav.types import Command, Pose


class NavStatus(StrEnum):
    """Where the base autonomy stands with its waypoint."""

    IDLE = "idle"
    MOVING = "moving"
    REACHED = "reached"
    STUCK = "stuck"
    UNREACHABLE = "unreachable"

    @property
    def failed(self) -> bool:
        return self in (NavStatus.STUCK, NavStatus.UNREACHABLE)


@dataclass(frozen=True)
class AutonomyConfig:
    goal_tolerance: float = 0.3
    replan_period: float = 1.0
    carrot_distance: float = 1.8
    lookahead: float = 0.5
    local_window: float = 3.5
    progress_window: float = 6.0
    progress_min: float = 0.3
    max_recoveries: int = 4
    backoff_time: float = 1.0
    plan_attempts: int = 5
    creep_speed: float = 0.15
    creep_lookahead: float = 0.25
    still_window: float = 15.0
    still_radius: float = 0.5
    face_release: float = 0.5
    denoise_radius: float = 1.6


def carrot(path: np.ndarray | None, here: np.ndarray, distance: float, goal: np.ndarray
           ) -> np.ndarray:
    """The first point of a (cell-dense) path, from the one nearest the robot on, at least
    ``distance`` from it; its end when none is; ``goal`` without a path."""
    if path is None or len(path) < 2:
        return goal
    k0 = int(np.argmin(np.linalg.norm(path - here, axis=1)))
    ahead = path[k0:]
    far = np.linalg.norm(ahead - here, axis=1) >= distance
    return ahead[int(np.argmax(far))] if far.any() else ahead[-1]


def point_along(path: np.ndarray | None, here: np.ndarray, distance: float, goal: np.ndarray
                ) -> np.ndarray:
    """The point ``distance`` along a path from its point nearest the robot; its end when
    the path is shorter; ``goal`` without a path. What a base with a local planner of a few
    metres is sent to (the ROS 2 navigator's waypoints)."""
    if path is None or len(path) < 2:
        return goal
    ahead = path[int(np.argmin(np.linalg.norm(path - here, axis=1))):]
    along = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ahead, axis=0), axis=1))])
    i = int(np.searchsorted(along, distance))
    if i >= len(ahead):
        return ahead[-1]
    if i == 0:
        return ahead[0]
    frac = (distance - along[i - 1]) / max(along[i] - along[i - 1], 1e-12)
    return ahead[i - 1] + frac * (ahead[i] - ahead[i - 1])


class BaseAutonomy:
    def __init__(self, body: Embodiment, config: AutonomyConfig = AutonomyConfig(),
                 planner: PlannerConfig = PlannerConfig(),
                 local: LocalPlannerConfig = LocalPlannerConfig()) -> None:
        self.body = body
        self.config = config
        self.planner_config = planner
        self.local = LocalPlanner(body, local)
        self.motion = motion_module(body)
        self.waypoint: np.ndarray | None = None
        self.tolerance = config.goal_tolerance
        self.status = NavStatus.IDLE
        self.local_ms: list[float] = []
        self.path: np.ndarray | None = None
        self._planned_at = -1e9
        self.progress = ProgressChecker(config.progress_window, config.progress_min,
                                        config.still_window, config.still_radius)
        self.recovery = Recovery(body, config.max_recoveries, config.backoff_time)
        self.local_plan = None
        self._near: np.ndarray | None = None
        self._far: np.ndarray | None = None
        self.memory = BlindMemory(body)
        self._failed_plans = 0
        self._scan_turn = 0.0
        self._facing = False

    def set_waypoint(self, xy: np.ndarray | tuple[float, float] | None,
                     tolerance: float | None = None) -> None:
        """Head for ``xy``; ``reached`` within ``tolerance`` (the configured goal tolerance
        by default; an approach to a target asks for less, to stay inside the success
        distance)."""
        self.tolerance = self.config.goal_tolerance if tolerance is None else tolerance
        if xy is None:
            self.waypoint, self.status = None, NavStatus.IDLE
            return
        xy = np.asarray(xy, dtype=float)
        if self.waypoint is not None and np.linalg.norm(xy - self.waypoint) < 0.05 and \
                self.status is NavStatus.MOVING:
            return
        self.waypoint = xy
        self.status = NavStatus.MOVING
        self.path = None
        self._planned_at = -1e9
        self.progress.reset()
        self.recovery.reset()
        self._failed_plans = 0
        self._scan_turn = 0.0
        self._facing = False

    def _sense(self, scan: np.ndarray | None, occ: OccupancyMap, pose: Pose) -> None:
        """Split the latest scan's obstacle-band points into the near ones, range-denoised
        (within ``denoise_radius``, where gaps are judged: the raw nearest point lies 6 cm in
        front of a wall), and the far ones, and let the blind memory take in the near ones."""
        if scan is None or not len(scan):
            self._near = self._far = None
            return
        rel_z = scan[:, 2] - pose.z
        band = (rel_z >= occ.config.band_low) & (rel_z <= self.body.height)
        # Two column differences in float64, as the subtraction of [x, y] gave, without a
        # strided reduction over the scan.
        off = np.maximum(np.abs(scan[:, 0] - np.float64(pose.x)),
                         np.abs(scan[:, 1] - np.float64(pose.y)))
        close = band & (off <= self.config.denoise_radius)
        self._far = scan[band & (off > self.config.denoise_radius)
                         & (off <= self.config.local_window), :2]
        origin = np.array([pose.x, pose.y, pose.z + self.body.lidar_height])
        self._near = denoise_ranges(scan[close], origin)
        self.memory.update(self._near, pose)

    def _obstacles(self, occ: OccupancyMap, pose: Pose) -> np.ndarray:
        """Obstacle points near the robot: the latest scan's points in the obstacle band,
        map cells that hold a step this body cannot climb, and the remembered points now
        under every beam (``BlindMemory``: a humanoid closing in on a coffee table loses it
        from the scan)."""
        sub, sl = occ.window((pose.x, pose.y), self.config.local_window)
        if self._near is not None:
            # A wall's foot is a "step" too: its low returns, spread by range noise, fill
            # the cell in front of it, 5 cm nearer than its face. The scan's band points
            # already stand for anything tall, so only steps with no tall cell among their
            # eight neighbours count (looked up for the few step cells alone).
            r, c = np.nonzero(occ.step[sl] > self.body.step_height)
            tall = beside(occ.top[sl] >= occ.config.band_low, r, c)
            r, c = r[~tall], c[~tall]
            return np.vstack([self._near[:, :2], self._far, sub.to_world(r, c),
                              self.memory.blind_points()[:, :2]])
        r, c = np.nonzero(occ.blocked(self.body)[sl])
        return sub.to_world(r, c)

    def _replan(self, occ: OccupancyMap, pose: Pose, t: float) -> None:
        self._planned_at = t
        blocked = occ.blocked(self.body)
        before = self._remaining(pose) if self.path is not None else None
        self.path = plan_path(occ.grid, blocked, occ.free(), np.array([pose.x, pose.y]),
                              self.waypoint, self.body.radius, self.planner_config)
        if before is not None and self.path is not None and \
                self._remaining(pose) > before + self.config.progress_min:
            # The map showed the old route longer or closed: the distance still to go grew
            # because of what was learnt, not for want of progress, so the progress check
            # measures against the new route from here. Otherwise a slow robot (the humanoid,
            # 0.15 m/s in tight rooms) meeting two such replans in its window would back off
            # and replan until it was reported stuck while walking.
            # The still check still catches a robot rocking between routes.
            self.progress.reset()

    def _carrot(self, pose: Pose) -> np.ndarray:
        return carrot(self.path, np.array([pose.x, pose.y]), self.config.carrot_distance,
                      self.waypoint)

    def _guide(self, pose: Pose) -> np.ndarray | None:
        """The global path from the point nearest the robot onward."""
        if self.path is None or len(self.path) < 2:
            return None
        here = np.array([pose.x, pose.y])
        k0 = int(np.argmin(np.linalg.norm(self.path - here, axis=1)))
        return np.vstack([here, self.path[k0 + 1:]]) if k0 + 1 < len(self.path) else None

    def _remaining(self, pose: Pose) -> float:
        """Distance still to go: along the global path when there is one (a path that leads
        away from the waypoint first, through a door, is progress all the same)."""
        here = np.array([pose.x, pose.y])
        if self.path is None or len(self.path) < 2:
            return float(np.linalg.norm(self.waypoint - here))
        k0 = int(np.argmin(np.linalg.norm(self.path - here, axis=1)))
        rest = self.path[k0:]
        return float(np.linalg.norm(rest[0] - here) +
                     np.linalg.norm(np.diff(rest, axis=0), axis=1).sum())

    def step(self, pose: Pose, occ: OccupancyMap, t: float, bumped: bool = False,
             scan: np.ndarray | None = None, replan_wait: float = 0.0) -> Command:
        """One control step toward the waypoint (a zero command when idle, reached or stuck).

        ``scan`` (the latest registered LiDAR points) makes the local check as precise as the
        sensor; without it the map's occupied cells are used. ``replan_wait``: how long past
        its time a periodic replan may wait (a new waypoint is planned at once)."""
        self._sense(scan, occ, pose)
        if self.waypoint is None or self.status in (NavStatus.IDLE, NavStatus.REACHED,
                                                    NavStatus.STUCK):
            self.progress.release()
            return Command()
        here = np.array([pose.x, pose.y])
        if np.linalg.norm(self.waypoint - here) <= self.tolerance:
            self.status = NavStatus.REACHED
            self.progress.release()
            return Command()
        if self.progress.still(here, t):
            self.status = NavStatus.STUCK
            return Command()
        self.recovery.note(bumped)
        if self.recovery.backing_off(t):
            return self._backoff(pose, occ)
        if self.recovery.bumped_out or self.progress.no_progress(
                t, self._remaining(pose) if self.path is not None and len(self.path) >= 2
                else None):
            return self._recover(pose, occ, t)
        if self.path is None or t - self._planned_at >= self.config.replan_period + replan_wait:
            self._replan(occ, pose, t)
            if self.path is None:
                self._failed_plans += 1
                if self._failed_plans >= self.config.plan_attempts:
                    self.status = NavStatus.UNREACHABLE
                    return Command()
                return self._turn(math.pi / 2)
            self._failed_plans = 0
        obstacles = self._obstacles(occ, pose)
        carrot = self._carrot(pose)
        bearing = math.remainder(math.atan2(carrot[1] - pose.y, carrot[0] - pose.x) - pose.yaw,
                                 2 * math.pi)
        t0 = time.perf_counter()
        plan = self.local.plan(obstacles, here, pose.yaw, carrot, self._guide(pose))
        self.local_ms.append((time.perf_counter() - t0) * 1000)
        self.local_plan = plan
        if not self.body.holonomic and self._face_carrot(bearing, plan):
            return self._turn(bearing)
        if plan is None:
            self._replan(occ, pose, t)
            if not self.body.holonomic:
                # Look for a free heading by turning one way until a path is free: the way
                # chosen afresh each step flips as the carrot's bearing crosses 0.2 rad, and
                # the robot swings a few degrees to and fro.
                if self._scan_turn == 0.0:
                    self._scan_turn = math.copysign(1.0, bearing) if abs(bearing) > 0.2 else 1.0
                return self._turn(self._scan_turn * math.pi / 2)
            return self._backoff(pose, occ)
        self._scan_turn = 0.0
        final = float(np.linalg.norm(self.waypoint - here)) < 1.0
        scale = speed_scale(plan.clearance, self.body)
        if plan.squeeze:
            target = self.local.safe_target(plan.path, self.config.creep_lookahead, True,
                                            plan.margin)
            scale = min(scale, self.config.creep_speed / self.body.max_vx)
            cmd = self.motion.command(target, scale, final, align=0.15)
        else:
            target = self.local.safe_target(plan.path, self.config.lookahead, False)
            cmd = self.motion.command(target, scale, final)
        if self.body.holonomic:
            # Body-frame velocity carried through a turn swings sideways in the world; a
            # holonomic base need not face its way, so it turns less the tighter the space.
            cmd = replace(cmd, wz=cmd.wz * (0.0 if plan.squeeze else scale))
        return cmd

    def _face_carrot(self, bearing: float, plan: LocalPlan | None) -> bool:
        """Whether a robot that cannot move sideways should turn in place to its carrot.

        Its primitives fan only forward, so a carrot more than 90 degrees off is turned to
        first, and once begun the turn goes on until the carrot is within ``face_release``:
        stopping at 90 degrees hands over to a primitive pointing the other way, whose
        follower turns back past 90 degrees, and the robot swings to and fro. Not when the
        global path itself was taken: the follower turns to it in place, and turning to the
        carrot as well swings a robot whose path bends one way while its carrot lies the
        other between the two."""
        if plan is not None and plan.index < 0:
            self._facing = False
            return False
        if abs(bearing) > math.pi / 2:
            self._facing = True
        if self._facing and abs(bearing) > self.config.face_release:
            return True
        self._facing = False
        return False

    def _turn(self, bearing: float) -> Command:
        """Turn in place toward a bearing (robots that cannot move sideways)."""
        if self.body.discrete:
            return self.motion.command(np.array([math.cos(bearing), math.sin(bearing)]), 1.0,
                                       False)
        return Command(wz=float(np.clip(1.5 * bearing, -self.body.max_wz, self.body.max_wz)))

    def _recover(self, pose: Pose, occ: OccupancyMap, t: float) -> Command:
        ok = self.recovery.begin(t)
        self.progress.reset()
        if not ok:
            self.status = NavStatus.STUCK
            return Command()
        self.path = None
        return self._backoff(pose, occ)

    def _backoff(self, pose: Pose, occ: OccupancyMap) -> Command:
        return self.recovery.backoff(self._obstacles(occ, pose), pose)
