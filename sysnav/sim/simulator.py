"""The embedded simulator: one world, one robot, sensors on a clock.

LiDAR every step (10 Hz at the default ``dt``), the panorama at ``panorama_period``, the pinhole
RGB-D at every step when enabled. The Habitat profile has the pinhole camera alone: no LiDAR
(an empty scan) and no panorama. The simulator keeps the true pose and
the bookkeeping the scorer needs (path length, collisions, trajectory); observations carry the
state estimate only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sysnav.embodiments import Embodiment, get_embodiment
from sysnav.sim.kinematics import CollisionMap, Kinematics, Odometry
from sysnav.sim.mesh import WorldMesh, build_mesh
from sysnav.sim.raycast import RayCaster
from sysnav.sim.sensors import (DEFAULT_CAMERA, Lidar, LidarSpec, PanoramaCamera, PanoramaSpec,
                                PinholeCamera, PinholeSpec, camera)
from sysnav.sim.world import World
from sysnav.types import Command, Observation, Panorama, Pose, RGBDImage


@dataclass(frozen=True)
class SimConfig:
    dt: float = 0.1
    lidar: LidarSpec | None = field(default_factory=LidarSpec)
    panorama: PanoramaSpec | None = field(default_factory=lambda: camera(DEFAULT_CAMERA))
    panorama_period: float = 1.0
    rgbd: PinholeSpec | None = None
    odometry_trans_noise: float = 0.0
    odometry_rot_noise: float = 0.0

    @staticmethod
    def habitat() -> "SimConfig":
        """The Habitat ObjectNav profile: pinhole RGB-D every step, no LiDAR, no panorama. The
        camera's minimum range is the habitat embodiment's, which the agent plans with."""
        near = get_embodiment("habitat").camera_min_range
        return SimConfig(dt=1.0, lidar=None, panorama=None, rgbd=PinholeSpec(min_depth=near))


class WorldScene:
    """What every simulator of one world shares: the mesh and the ray caster.

    Building these costs tens of milliseconds for a building; an evaluation of many episodes
    in one world builds them once.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.mesh: WorldMesh = build_mesh(world)
        self.caster = RayCaster(self.mesh)
        self._collision: dict[str, CollisionMap] = {}

    def collision(self, body: Embodiment) -> CollisionMap:
        key = f"{body.height}:{body.step_height}"
        if key not in self._collision:
            self._collision[key] = CollisionMap.build(self.world, body)
        return self._collision[key]


class Simulator:
    def __init__(self, scene: WorldScene | World, embodiment: str | Embodiment = "wheeled",
                 config: SimConfig | None = None, seed: int = 0) -> None:
        self.scene = scene if isinstance(scene, WorldScene) else WorldScene(scene)
        self.body = get_embodiment(embodiment) if isinstance(embodiment, str) else embodiment
        self.config = config or (SimConfig.habitat() if self.body.discrete else SimConfig())
        self.seed = seed
        self.kin = Kinematics(self.body, self.scene.collision(self.body))
        self.lidar = (Lidar(self.scene.caster, self.config.lidar, self.body.lidar_inverted)
                      if self.config.lidar else None)
        self.panorama_camera = (PanoramaCamera(self.scene.mesh, self.config.panorama)
                                if self.config.panorama else None)
        self.rgbd_camera = (PinholeCamera(self.scene.mesh, self.config.rgbd)
                            if self.config.rgbd else None)
        self.rng = np.random.default_rng(seed)
        self.t = 0.0
        self.steps = 0
        self.path_length = 0.0
        self.collisions = 0
        self.first_contact: dict[str, float] | None = None
        self._touching = False
        self.trajectory: list[tuple[float, float, float, float]] = []
        self._next_panorama = 0.0
        self.odometry = Odometry(self.rng)

    @property
    def world(self) -> World:
        return self.scene.world

    @property
    def true_pose(self) -> Pose:
        return self.kin.state.pose

    def reset(self, start: Pose) -> Observation:
        self.rng = np.random.default_rng(self.seed)
        self.odometry = Odometry(self.rng, self.config.odometry_trans_noise,
                                 self.config.odometry_rot_noise)
        self.kin.reset(start)
        if not self.kin.collision.free(np.array([[start.x, start.y]]), self.body.radius)[0]:
            raise ValueError(f"start ({start.x:.2f}, {start.y:.2f}) is inside an obstacle for "
                             f"a {self.body.radius} m robot")
        self.t = 0.0
        self.steps = 0
        self.path_length = 0.0
        self.collisions = 0
        self.first_contact = None
        self._touching = False
        p = self.true_pose
        self.trajectory = [(0.0, p.x, p.y, p.yaw)]
        self._next_panorama = 0.0
        return self._observe(bumped=False)

    def step(self, cmd: Command) -> Observation:
        """Advance one step. A ``stop`` command ends nothing here: the episode runner decides."""
        before = self.true_pose
        dt = self.config.dt
        if self.body.discrete:
            if cmd.action is None:
                raise ValueError("the Habitat profile takes discrete actions, not velocities")
            res = self.kin.discrete(cmd.action)
        else:
            res = self.kin.step(cmd, dt)
        return self._advance(before, res.distance, dt, res.bumped)

    def _advance(self, before: Pose, moved: float, dt: float, bumped: bool) -> Observation:
        """Bookkeeping after a motion (clock, path, collisions, odometry), then observe."""
        self.t = round(self.t + dt, 9)
        self.steps += 1
        self.path_length += moved
        p = self.true_pose
        if bumped:
            self.collisions += 1
            if self.first_contact is None:
                self.first_contact = {"t": self.t, "x": round(p.x, 2), "y": round(p.y, 2),
                                      "steps": 0}
                self._touching = True
            if self._touching:
                self.first_contact["steps"] += 1
        else:
            self._touching = False
        self.odometry.update(moved, math.remainder(p.yaw - before.yaw, 2 * math.pi))
        self.trajectory.append((self.t, p.x, p.y, p.yaw))
        return self._observe(bumped)

    def place(self, pose: Pose, dt: float | None = None) -> Observation:
        """Move the robot to ``pose`` as a scripted tour does (no dynamics, but never into
        geometry), advance the clock one step and observe."""
        if not self.kin.collision.free(np.array([[pose.x, pose.y]]), self.body.radius)[0]:
            raise ValueError(f"({pose.x:.2f}, {pose.y:.2f}) is inside an obstacle")
        before = self.true_pose
        self.kin.reset(pose)
        moved = math.hypot(pose.x - before.x, pose.y - before.y)
        return self._advance(before, moved, dt or self.config.dt, False)

    def _observe(self, bumped: bool) -> Observation:
        p = self.true_pose
        est = self.odometry.estimate(p)
        lidar_origin = np.array([p.x, p.y, p.z + self.body.lidar_height])
        points = np.zeros((0, 3), dtype=np.float32)
        if self.lidar is not None:
            points = self.odometry.to_estimate_frame(
                p, self.lidar.scan(lidar_origin, p.yaw, self.rng))
        cam = np.array([p.x, p.y, p.z + self.body.camera_height])
        pano = None
        if self.panorama_camera is not None and self.t + 1e-9 >= self._next_panorama:
            rgb, depth, inst = self.panorama_camera.capture(cam, p.yaw)
            cam_pose = Pose(est.x, est.y, p.z + self.body.camera_height, est.yaw)
            pano = Panorama(rgb, depth, cam_pose, inst, image_id=f"pano_{self.steps}",
                            full=self.panorama_camera.full_image(cam, p.yaw))
            self._next_panorama += self.config.panorama_period
        rgbd = None
        if self.rgbd_camera is not None:
            rgb, depth, inst = self.rgbd_camera.capture(cam, p.yaw)
            cam_pose = Pose(est.x, est.y, p.z + self.body.camera_height, est.yaw)
            rgbd = RGBDImage(rgb, depth, cam_pose, self.rgbd_camera.spec.hfov, inst,
                             image_id=f"rgbd_{self.steps}")
        return Observation(self.t, est, points, pano, rgbd, bumped)

    def instance_id(self, tag: int) -> str | None:
        """The world id a rendered instance value stands for (for the simulated detector)."""
        if tag < 0 or tag >= len(self.scene.mesh.tags):
            return None
        return self.scene.mesh.tags[tag]
