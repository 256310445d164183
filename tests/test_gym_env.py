"""The gymnasium wrapper: spaces, rewards and termination."""

from __future__ import annotations

import numpy as np

from sysnav.sim.gym_env import SysNavEnv
from sysnav.sim.sensors import PanoramaSpec
from sysnav.sim.simulator import SimConfig

from tests.worlds import two_rooms_world


def test_continuous_env_rewards_progress_and_stops():
    env = SysNavEnv(two_rooms_world(), "chair, blue", ["obj_1"], (1.5, 2.5, 0.0),
                    config=SimConfig(panorama=PanoramaSpec(256, 128)))
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["goal"] == "chair, blue"
    total = 0.0
    for _ in range(10):
        obs, r, term, trunc, info = env.step(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32))
        total += r
        assert env.observation_space.contains(obs)
    assert total > 0.3 and not term
    obs, r, term, trunc, info = env.step(np.array([0, 0, 0, 1.0], dtype=np.float32))
    assert term and "success" in info


def test_habitat_env_uses_discrete_actions():
    env = SysNavEnv(two_rooms_world(), "tv_monitor", ["obj_10", "obj_11"], (2.5, 2.5, 0.0),
                    embodiment="habitat")
    obs, _ = env.reset()
    assert env.action_space.n == 4 and obs["rgb"].shape == (480, 640, 3)
    obs, r, term, trunc, info = env.step(0)
    assert not term and env.observation_space.contains(obs)
    obs, r, term, trunc, info = env.step(3)
    assert term
