"""Robot motion in the simulator: velocity limits, acceleration, collisions, odometry noise.

The robot is a disc. Collisions are checked against a fine clearance field (the distance from
each cell to the nearest obstacle) for this embodiment: walls, and objects the robot cannot
pass under or step onto. A move is split into 2 cm sub-steps and stops at the last free one,
so the robot never enters geometry; a blocked move sets ``bumped``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sysnav.embodiments import Embodiment
from sysnav.grid import GridSpec, distance_transform
from sysnav.sim.raster import draw
from sysnav.sim.truth import obstacle_mask
from sysnav.sim.world import World
from sysnav.types import Command, DiscreteAction, Pose

SUBSTEP = 0.02


@dataclass
class CollisionMap:
    """Clearance and ground height for one embodiment in one world: the obstacles are the
    scorer's (``truth.obstacle_mask``), so the robot collides with what the scorer plans
    around."""

    grid: GridSpec
    clearance: np.ndarray
    ground: np.ndarray
    margin: float

    @staticmethod
    def build(world: World, body: Embodiment, resolution: float = 0.025) -> "CollisionMap":
        xmin, ymin, xmax, ymax = world.bounds()
        grid = GridSpec.covering(xmin, ymin, xmax, ymax, resolution, margin=1.0)
        blocked = obstacle_mask(world, grid, body.height, body.step_height)
        ground = np.zeros(grid.shape, dtype=np.float32)
        for obj in world.objects:
            if obj.bottom <= 0.01 and obj.top <= body.step_height:
                region = np.zeros(grid.shape, dtype=bool)
                draw(region, grid, obj.footprint())
                ground[region] = np.maximum(ground[region], obj.top)
        clearance = (distance_transform(~blocked) * resolution).astype(np.float32)
        return CollisionMap(grid, clearance, ground, margin=resolution)

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        r, c = self.grid.to_index(xy)
        inside = self.grid.contains(r, c)
        out = np.zeros(np.shape(r), dtype=np.float32)
        out[inside] = self.clearance[r[inside], c[inside]]
        return out

    def ground_at(self, x: float, y: float) -> float:
        r, c = self.grid.to_index(np.array([x, y]))
        if not self.grid.contains(r, c):
            return 0.0
        return float(self.ground[r, c])

    def free(self, xy: np.ndarray, radius: float) -> np.ndarray:
        return self.clearance_at(xy) > radius + self.margin


@dataclass
class BaseState:
    pose: Pose
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0


@dataclass
class MoveResult:
    pose: Pose
    bumped: bool
    distance: float


@dataclass
class Kinematics:
    """Integrates commands for one embodiment; holds the true state."""

    body: Embodiment
    collision: CollisionMap
    state: BaseState = field(default_factory=lambda: BaseState(Pose(0.0, 0.0)))

    def reset(self, pose: Pose) -> None:
        z = self.collision.ground_at(pose.x, pose.y)
        self.state = BaseState(Pose(pose.x, pose.y, z, pose.yaw))

    def _limit(self, cmd: Command, dt: float) -> tuple[float, float, float]:
        b = self.body
        vx = float(np.clip(cmd.vx, -b.max_vx_back, b.max_vx))
        vy = float(np.clip(cmd.vy, -b.max_vy, b.max_vy))
        wz = float(np.clip(cmd.wz, -b.max_wz, b.max_wz))
        s = self.state
        dv = b.acc_lin * dt
        vx = s.vx + float(np.clip(vx - s.vx, -dv, dv))
        vy = s.vy + float(np.clip(vy - s.vy, -dv, dv))
        dw = b.acc_ang * dt
        wz = s.wz + float(np.clip(wz - s.wz, -dw, dw))
        return vx, vy, wz

    def _translate(self, start: Pose, dx: float, dy: float, yaw: float) -> MoveResult:
        """Move the disc by (dx, dy) in the world frame, stopping before any obstacle."""
        dist = math.hypot(dx, dy)
        if dist < 1e-9:
            return MoveResult(Pose(start.x, start.y, start.z, yaw), False, 0.0)
        n = max(1, int(math.ceil(dist / SUBSTEP)))
        f = np.arange(1, n + 1) / n
        pts = np.stack([start.x + dx * f, start.y + dy * f], axis=1)
        ok = self.collision.free(pts, self.body.radius)
        if ok.all():
            x, y, moved, bumped = float(pts[-1, 0]), float(pts[-1, 1]), dist, False
        else:
            k = int(np.argmin(ok))
            if k == 0:
                x, y, moved = start.x, start.y, 0.0
            else:
                x, y, moved = float(pts[k - 1, 0]), float(pts[k - 1, 1]), dist * f[k - 1]
            bumped = True
        z = self.collision.ground_at(x, y)
        return MoveResult(Pose(x, y, z, yaw), bumped, moved)

    def step(self, cmd: Command, dt: float) -> MoveResult:
        """Apply a velocity command for ``dt`` seconds (body-frame velocities)."""
        vx, vy, wz = self._limit(cmd, dt)
        p = self.state.pose
        mid_yaw = p.yaw + 0.5 * wz * dt
        c, s = math.cos(mid_yaw), math.sin(mid_yaw)
        dx, dy = (vx * c - vy * s) * dt, (vx * s + vy * c) * dt
        yaw = math.remainder(p.yaw + wz * dt, 2 * math.pi)
        res = self._translate(p, dx, dy, yaw)
        if res.bumped:
            vx = vy = 0.0
        self.state = BaseState(res.pose, vx, vy, wz)
        return res

    def discrete(self, action: DiscreteAction) -> MoveResult:
        """Habitat's actions: forward a fixed step (no sliding), turn a fixed angle."""
        p = self.state.pose
        if action == DiscreteAction.FORWARD:
            d = self.body.forward_step
            res = self._translate(p, d * math.cos(p.yaw), d * math.sin(p.yaw), p.yaw)
        elif action in (DiscreteAction.LEFT, DiscreteAction.RIGHT):
            sign = 1.0 if action == DiscreteAction.LEFT else -1.0
            yaw = math.remainder(p.yaw + sign * self.body.turn_step, 2 * math.pi)
            res = MoveResult(Pose(p.x, p.y, p.z, yaw), False, 0.0)
        else:
            res = MoveResult(p, False, 0.0)
        self.state = BaseState(res.pose)
        return res


@dataclass
class Odometry:
    """A drifting state estimate: noise grows with distance travelled and angle turned."""

    rng: np.random.Generator
    trans_noise: float = 0.0
    rot_noise: float = 0.0
    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0

    def update(self, moved: float, turned: float) -> None:
        if self.trans_noise > 0 and moved > 0:
            self.dx += float(self.rng.normal(0, self.trans_noise * moved))
            self.dy += float(self.rng.normal(0, self.trans_noise * moved))
        if self.rot_noise > 0 and turned != 0:
            self.dyaw += float(self.rng.normal(0, self.rot_noise * abs(turned)))

    def estimate(self, true: Pose) -> Pose:
        return Pose(true.x + self.dx, true.y + self.dy, true.z, true.yaw + self.dyaw)

    def to_estimate_frame(self, true: Pose, points: np.ndarray) -> np.ndarray:
        """Re-express world points as the robot believes them (its estimate's frame)."""
        if self.dx == 0 and self.dy == 0 and self.dyaw == 0:
            return points
        c, s = math.cos(self.dyaw), math.sin(self.dyaw)
        rel = points[:, :2] - np.array([true.x, true.y], dtype=np.float32)
        out = points.copy()
        out[:, 0] = true.x + self.dx + c * rel[:, 0] - s * rel[:, 1]
        out[:, 1] = true.y + self.dy + s * rel[:, 0] + c * rel[:, 1]
        return out
