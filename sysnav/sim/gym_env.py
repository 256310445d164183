"""A ``gymnasium.Env`` over the simulator, for users who train or test policies with Gymnasium.

Observation (a ``Dict``):

- ``pose``: Box(4) float32, the state estimate x, y, z (m), yaw (rad).
- ``lidar``: Box(max_points, 3) float32, the registered scan in the map frame, zero-padded
  (not in the Habitat profile, which has no LiDAR).
- ``lidar_count``: Box(1) int32, how many rows of ``lidar`` are real points.
- ``panorama_rgb`` / ``panorama_depth`` (continuous profile): the last 360 degree image
  (H x W x 3 uint8; H x W float32 range in metres, 0 for no hit); refreshed at the
  panorama rate and repeated between refreshes.
- ``rgb`` / ``depth`` (Habitat profile): the pinhole RGB-D image (480 x 640).
- ``bumped``: Discrete(2).

The goal text is in ``info["goal"]`` (Gymnasium spaces carry no free text well).

Actions: continuous embodiments take Box(4) = (vx, vy, wz, stop) in the base frame, stop > 0.5
ending the episode; the Habitat profile takes Discrete(4) = forward, left, right, stop.

Reward: the decrease of the geodesic distance to the nearest success pose, plus 2.5 on a
successful stop (Habitat's ObjectNav reward). ``terminated`` on stop; ``truncated`` at the time
limit. The instance channel is not exposed.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sysnav.sim.scoring import EpisodeScorer
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.world import World
from sysnav.types import Command, DiscreteAction, Observation, Pose

_ACTIONS = [DiscreteAction.FORWARD, DiscreteAction.LEFT, DiscreteAction.RIGHT, DiscreteAction.STOP]


class SysNavEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(self, world: World, goal: str, target_ids: list[str],
                 start: tuple[float, float, float], embodiment: str = "wheeled",
                 time_limit_s: float = 240.0, config: SimConfig | None = None,
                 seed: int = 0) -> None:
        self.scene = WorldScene(world)
        self.sim = Simulator(self.scene, embodiment, config, seed)
        self.goal = goal
        self.start = start
        self.time_limit_s = time_limit_s
        self.scorer = EpisodeScorer(self.scene, self.sim.body, target_ids)
        cfg = self.sim.config
        obs: dict[str, spaces.Space] = {
            "pose": spaces.Box(-np.inf, np.inf, (4,), np.float32),
            "bumped": spaces.Discrete(2),
        }
        if cfg.lidar is not None:
            n = cfg.lidar.points
            obs["lidar"] = spaces.Box(-np.inf, np.inf, (n, 3), np.float32)
            obs["lidar_count"] = spaces.Box(0, n, (1,), np.int32)
        if cfg.panorama is not None:
            h, w = cfg.panorama.height, cfg.panorama.width
            obs["panorama_rgb"] = spaces.Box(0, 255, (h, w, 3), np.uint8)
            obs["panorama_depth"] = spaces.Box(0, np.inf, (h, w), np.float32)
        if cfg.rgbd is not None:
            h, w = cfg.rgbd.height, cfg.rgbd.width
            obs["rgb"] = spaces.Box(0, 255, (h, w, 3), np.uint8)
            obs["depth"] = spaces.Box(0, np.inf, (h, w), np.float32)
        self.observation_space = spaces.Dict(obs)
        b = self.sim.body
        if b.discrete:
            self.action_space: spaces.Space = spaces.Discrete(4)
        else:
            self.action_space = spaces.Box(np.array([-b.max_vx_back, -b.max_vy, -b.max_wz, 0.0],
                                                    dtype=np.float32),
                                           np.array([b.max_vx, b.max_vy, b.max_wz, 1.0],
                                                    dtype=np.float32))
        self._last_pano: tuple[np.ndarray, np.ndarray] | None = None
        self._dist = 0.0

    def _convert(self, o: Observation) -> dict[str, Any]:
        out: dict[str, Any] = {
            "pose": np.array([o.pose.x, o.pose.y, o.pose.z, o.pose.yaw], dtype=np.float32),
            "bumped": int(o.bumped)}
        if self.sim.config.lidar is not None:
            n = self.sim.config.lidar.points
            lidar = np.zeros((n, 3), dtype=np.float32)
            k = min(n, len(o.lidar))
            lidar[:k] = o.lidar[:k]
            out["lidar"], out["lidar_count"] = lidar, np.array([k], dtype=np.int32)
        if "panorama_rgb" in self.observation_space.spaces:
            if o.panorama is not None:
                self._last_pano = (np.ascontiguousarray(o.panorama.rgb), o.panorama.depth)
            assert self._last_pano is not None
            out["panorama_rgb"], out["panorama_depth"] = self._last_pano
        if o.rgbd is not None:
            out["rgb"], out["depth"] = o.rgbd.rgb, o.rgbd.depth
        return out

    def _geodesic(self) -> float:
        d = self.scorer.shortest_path(self.sim.true_pose)
        return d if math.isfinite(d) else 0.0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.sim.seed = seed
        o = self.sim.reset(Pose(self.start[0], self.start[1], 0.0, self.start[2]))
        self._dist = self._geodesic()
        return self._convert(o), {"goal": self.goal, "t": o.t}

    def step(self, action):
        if self.sim.body.discrete:
            act = _ACTIONS[int(action)]
            stop = act == DiscreteAction.STOP
            cmd = Command(action=act)
        else:
            a = np.asarray(action, dtype=float)
            stop = bool(a[3] > 0.5)
            cmd = Command() if stop else Command(vx=float(a[0]), vy=float(a[1]), wz=float(a[2]))
        o = self.sim.step(cmd)
        dist = self._geodesic()
        reward = self._dist - dist
        self._dist = dist
        info: dict[str, Any] = {"goal": self.goal, "t": o.t}
        if stop:
            check = self.scorer.check(self.sim.true_pose)
            info["success"] = check.success
            reward += 2.5 if check.success else 0.0
        truncated = not stop and o.t >= self.time_limit_s
        return self._convert(o), float(reward), stop, truncated, info
