"""What no sensor sees: glass stops the robot but no ray cast finds it. The robot bumps,
marks the contact on its map, and goes another way; the result line says where and for how
long it first touched something."""

from __future__ import annotations

import numpy as np
import pytest

from sysnav.agents.registry import make_agent
from sysnav.embodiments import get_embodiment
from sysnav.eval.assemble import Assembled
from sysnav.eval.episodes import Episode
from sysnav.eval.runner import run_episode
from sysnav.reasoning.embedding import shared_encoder
from sysnav.reasoning.goal import GoalParser
from sysnav.reasoning.prior import PriorReasoner
from sysnav.sim.sim_detector import SimDetector
from sysnav.sim.simulator import Simulator, WorldScene
from sysnav.sim.world import Door, Room, Wall, World, WorldObject
from sysnav.types import Command, Pose

pytestmark = pytest.mark.slow

GLASS = WorldObject("obj_9", "glass panel", (6.35, 1.2, 1.0), (0.05, 1.5, 2.0), 0.0, None, {},
                    "room_1", {"transparent": True})


def glass_door_world() -> World:
    """Two 6 x 6 m rooms joined by two doors, at y 1.2 and y 4.8; a glass panel stands just
    past the lower door, closing it. A chair waits in the far room, in line with it."""
    rooms = [Room("room_0", "living_room", [(0, 0), (6, 0), (6, 6), (0, 6)]),
             Room("room_1", "bedroom", [(6, 0), (12, 0), (12, 6), (6, 6)])]
    walls = [Wall((0, 0), (12, 0)), Wall((12, 0), (12, 6)), Wall((12, 6), (0, 6)),
             Wall((0, 6), (0, 0)), Wall((6, 0), (6, 6))]
    doors = [Door((6.0, 1.2), 0.9, 2.05, 1.5708, ["room_0", "room_1"]),
             Door((6.0, 4.8), 0.9, 2.05, 1.5708, ["room_0", "room_1"])]
    chair = WorldObject("obj_0", "chair", (10.0, 1.2, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                        "room_1")
    return World("glass", rooms, walls, doors, [chair, GLASS], 2.6)


def test_glass_stops_the_robot_but_no_sensor_sees_it():
    world = glass_door_world()
    sim = Simulator(world, "wheeled")
    obs = sim.reset(Pose(5.0, 1.2, 0.0, 0.0))
    pts = obs.lidar
    beyond = (pts[:, 0] > 6.5) & (np.abs(pts[:, 1] - 1.2) < 0.4)
    on_glass = (np.abs(pts[:, 0] - 6.35) < 0.1) & (np.abs(pts[:, 1] - 1.2) < 0.7) & \
        (pts[:, 2] > 0.1) & (pts[:, 2] < 1.9)
    assert beyond.any() and not on_glass.any(), "the LiDAR sees through the glass"
    for _ in range(30):
        obs = sim.step(Command(vx=0.5))
    assert sim.true_pose.x < 6.35 - 0.025 - sim.body.radius + 0.03
    assert sim.collisions > 0 and sim.first_contact["steps"] >= 1
    assert 5.5 < sim.first_contact["x"] < 6.1 and abs(sim.first_contact["y"] - 1.2) < 0.05


def test_the_robot_bumps_the_glass_once_marks_it_and_reaches_the_goal_the_other_way():
    world = glass_door_world()
    scene = WorldScene(world)
    body = get_embodiment("wheeled")
    reasoner = PriorReasoner(shared_encoder(), rooms="home")
    agent = make_agent("sysnav", body, SimDetector(world, scene.mesh, "ideal", seed=1),
                       reasoner, seed=1)
    goal = GoalParser(shared_encoder()).parse("chair")
    run = run_episode(Assembled(scene, body, goal, agent, reasoner),
                      Episode("g", "w", (3.0, 1.2, 0.0), "chair", ["obj_0"], 150.0), seed=1)
    res = run.result
    assert res.success, res
    assert res.first_contact is not None, "the way through the lower door was tried"
    assert res.collisions < 10 and res.first_contact["steps"] < 10, res
    traj = np.asarray(run.sim.trajectory)
    crossed = traj[np.argmax(traj[:, 1] > 6.5)]
    assert crossed[2] > 3.5, "it went through the upper door"
    occ = agent.artifacts().map
    r, c = occ.grid.to_index(np.array([[6.3, 1.2]]))
    assert occ.blocked(body)[r, c].all(), "the glass is on the robot's map"
