"""The Habitat profile end to end: one pinhole RGB-D camera, no LiDAR, discrete actions.

The pinhole frame stands in for the panorama and the scan (``sysnav.perception.pinhole``);
these tests hold that stand-in to the simulator's own panorama camera and the room's walls,
and run the SysNav agent in it."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from sysnav.agents.config import SysNavConfig
from sysnav.agents.registry import make_agent
from sysnav.control.motion import as_discrete
from sysnav.embodiments import get_embodiment
from sysnav.eval.assemble import Assembled
from sysnav.eval.episodes import Episode, load_episodes
from sysnav.eval.runner import run_episode
from sysnav.eval.suites import SUITES, materialise
from sysnav.grid import GridSpec
from sysnav.perception.pinhole import pinhole_panorama, pinhole_points
from sysnav.reasoning.embedding import shared_encoder
from sysnav.reasoning.goal import GoalParser
from sysnav.reasoning.prior import PriorReasoner
from sysnav.scene.builder import coverage_cells
from sysnav.sim.sensors import PanoramaCamera, PanoramaSpec
from sysnav.sim.sim_detector import SimDetector
from sysnav.sim.simulator import Simulator, WorldScene
from sysnav.sim.world import WorldObject
from sysnav.types import Command, DiscreteAction, Pose
from tests.worlds import box_room

pytestmark = pytest.mark.slow


def _frame(world, pose: Pose):
    sim = Simulator(world, "habitat")
    return sim, sim.reset(pose)


def test_the_habitat_profile_senses_with_the_pinhole_camera_alone():
    sim, obs = _frame(box_room(6.0, 4.0), Pose(2.0, 2.0, 0.0, 0.3))
    assert len(obs.lidar) == 0 and obs.panorama is None and obs.rgbd is not None
    assert obs.rgbd.depth.shape == (480, 640)


def test_the_partial_panorama_matches_the_panorama_camera_inside_the_view_only():
    world = box_room(6.0, 4.0)
    pose = Pose(2.0, 1.7, 0.0, 0.4)
    sim, obs = _frame(world, pose)
    part = pinhole_panorama(obs.rgbd)
    assert math.isclose(part.fov, math.radians(79.0))
    cam = PanoramaCamera(sim.scene.mesh, PanoramaSpec())
    z = sim.body.camera_height
    _, depth, tag = cam.capture(np.array([pose.x, pose.y, z]), pose.yaw)
    filled = part.depth > 0
    # 79 by 63 degrees of 360 by 180 is 7.7% of the panorama; the 0.5-5 m depth window
    # leaves a little of it empty.
    assert 0.06 < filled.mean() < 0.078
    err = np.abs(part.depth[filled] - depth[filled])
    assert np.percentile(err, 95) < 0.05
    assert (part.instance[filled] == tag[filled]).mean() > 0.97
    h, w = part.depth.shape
    az = math.pi - 2 * math.pi * (np.nonzero(filled)[1] + 0.5) / w
    assert np.abs(az).max() <= part.fov / 2 + 2 * math.pi / w
    assert (part.instance[~filled] == -1).all()


def test_the_pseudo_scan_lies_on_the_walls_floor_and_ceiling_in_front_of_the_camera():
    world = box_room(6.0, 4.0, 2.6, 0.12)
    pose = Pose(2.0, 2.0, 0.0, 0.0)
    _, obs = _frame(world, pose)
    pts = pinhole_points(obs.rgbd).astype(float)
    assert len(pts) > 1000
    half = 0.06
    planes = np.stack([np.abs(pts[:, 0] - (6 - half)), np.abs(pts[:, 1] - half),
                       np.abs(pts[:, 1] - (4 - half)), np.abs(pts[:, 2]),
                       np.abs(pts[:, 2] - 2.6)], axis=1)
    assert np.percentile(planes.min(axis=1), 99) < 0.03
    assert (pts[:, 0] > pose.x).all()


def test_a_narrow_camera_covers_the_sector_it_faces():
    grid = GridSpec(0.0, 0.0, 0.1, 60, 60)
    occ = np.zeros(grid.shape, dtype=bool)
    full = coverage_cells(grid, occ, (3.0, 3.0), 2.5, 360)
    ahead = coverage_cells(grid, occ, (3.0, 3.0), 2.5, 360, heading=0.0, fov=math.pi / 2)
    assert set(ahead) < set(full)
    r, c = np.divmod(ahead, grid.cols)
    xy = grid.to_world(r, c) - 3.0
    far = np.linalg.norm(xy, axis=1) > 0.3
    assert (np.abs(np.arctan2(xy[far, 1], xy[far, 0])) < math.pi / 4 + 0.1).all()
    assert 0.2 < len(ahead) / len(full) < 0.3


def test_velocity_commands_become_habitat_actions():
    body = get_embodiment("habitat")
    assert as_discrete(Command(vx=0.2), body).action == DiscreteAction.FORWARD
    assert as_discrete(Command(wz=-0.3), body).action == DiscreteAction.RIGHT
    assert as_discrete(Command(), body).action == DiscreteAction.LEFT
    assert as_discrete(Command.halt(), body).stop
    wheeled = get_embodiment("wheeled")
    assert as_discrete(Command(vx=0.2, wz=0.1), wheeled) == Command(vx=0.2, wz=0.1)


def _run(agent_name: str, goal_text: str, targets: list[str], objects, start, limit: float,
         config: SysNavConfig = SysNavConfig()):
    world = box_room(8.0, 5.0, objects=objects)
    body = get_embodiment("habitat")
    scene = WorldScene(world)
    reasoner = PriorReasoner(rooms="home")
    agent = make_agent(agent_name, body, SimDetector(world, scene.mesh, "ideal", seed=2),
                       reasoner, config, seed=2)
    goal = GoalParser(shared_encoder()).parse(goal_text)
    run = run_episode(Assembled(scene, body, goal, agent, reasoner),
                      Episode("h", "w", start, goal_text, targets, limit), seed=2)
    return run, agent.artifacts()


def test_sysnav_looks_round_and_finds_a_chair_behind_it_with_discrete_actions():
    chair = WorldObject("obj_0", "chair", (6.5, 2.5, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                        "room_0")
    run, agent = _run("sysnav", "chair", ["obj_0"], [chair], (1.5, 2.5, math.pi), 150.0)
    events = [e for _, e in agent.events]
    assert run.result.success, (run.result, events)
    assert run.result.collisions == 0
    assert run.result.steps <= 150
    turned = np.unwrap([p[3] for p in run.sim.trajectory])
    assert turned.max() - turned.min() > math.radians(150)


def test_pacing_changes_nothing_where_every_step_brings_a_frame(tmp_path):
    """Paced, a plan that falls due on a step that already did heavy work waits for a
    quieter step; in the Habitat profile every step brings a camera frame, there is no
    quieter step, and a plan put off after the scene graph's update waited a whole frame (a
    second): paced and unpaced, the robot makes the same moves in a generated home."""
    from sysnav.eval.assemble import EvalSettings, assemble
    from sysnav.sim.world_io import load_world

    small = replace(SUITES["habitat-profile"], name="tiny-habitat", worlds=1, episodes=2)
    path = materialise(small, tmp_path)
    for ep in load_episodes(path)[:1]:
        ep = replace(ep, time_limit_s=60.0)
        scene = WorldScene(load_world(path.parent / ep.world))
        moves = []
        for pace in ("true", "false"):
            cfg = SysNavConfig().with_overrides([f"agent.pace={pace}"])
            settings = EvalSettings(room_vocabulary="home", embodiment="habitat", config=cfg)
            moves.append(run_episode(assemble(scene, ep, settings, 0), ep, seed=0)
                         .sim.trajectory)
        assert len(moves[0]) > 20 and moves[0] == moves[1], ep.id


def test_the_frontier_baseline_runs_the_habitat_profile_too():
    chair = WorldObject("obj_0", "chair", (6.5, 1.0, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                        "room_0")
    run, _ = _run("frontier", "chair", ["obj_0"], [chair], (1.5, 2.5, 0.0), 150.0)
    assert run.result.stop_reason != "error", run.result
    assert run.result.success, run.result


def test_the_habitat_suite_is_habitat_objectnav(tmp_path):
    suite = SUITES["habitat-profile"]
    assert suite.embodiment == "habitat" and suite.time_limit_s == 500.0
    small = replace(suite, name="tiny-habitat", worlds=2, episodes=4)
    eps = load_episodes(materialise(small, tmp_path))
    assert len(eps) == 4 and all(ep.time_limit_s == 500.0 for ep in eps)
    assert {ep.goal for ep in eps} <= set(suite.categories)


def test_a_first_frame_with_no_depth_does_not_stop_the_agent():
    # Facing the west wall from 0.34 m, inside the camera's 0.5 m minimum depth: the first
    # frame holds no point, and the map must start all the same.
    chair = WorldObject("obj_0", "chair", (6.5, 2.5, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                        "room_0")
    run, agent = _run("sysnav", "chair", ["obj_0"], [chair], (0.4, 2.5, math.pi), 60.0)
    assert run.result.stop_reason != "error", run.result.traceback
    assert run.result.success, run.result


def test_a_habitat_viewpoint_keeps_the_camera_view_as_its_image():
    from sysnav.perception.mapping import MapConfig, OccupancyMap
    from sysnav.scene.builder import SceneGraphBuilder, decode_image

    sim, obs = _frame(box_room(6.0, 4.0), Pose(2.0, 2.0, 0.0, 0.0))
    occ = OccupancyMap(MapConfig.for_body(sim.body))
    occ.update(pinhole_points(obs.rgbd), np.array([2.0, 2.0, sim.body.camera_height]))
    node = SceneGraphBuilder().maybe_add_viewpoint(obs.pose, pinhole_panorama(obs.rgbd), occ)
    assert node is not None
    img = decode_image(node.image)
    # 79 by 63 degrees: wider than tall, and no black margins round the view.
    assert 1.1 < img.shape[1] / img.shape[0] < 1.6
    assert img.mean(axis=2)[:, :3].mean() > 20 and img.mean(axis=2)[:, -3:].mean() > 20


def test_a_bump_into_what_the_camera_cannot_see_is_mapped_and_driven_round():
    # A low crate 0.3 m ahead: nearer than the depth camera's 0.5 m and below its view, so
    # only the bump tells the robot it is there.
    crate = WorldObject("obj_1", "box", (1.55, 2.5, 0.1), (0.2, 0.8, 0.2), 0.0, "brown", {},
                        "room_0")
    chair = WorldObject("obj_0", "chair", (6.5, 2.5, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                        "room_0")
    run, agent = _run("sysnav", "chair", ["obj_0"], [crate, chair], (1.1, 2.5, 0.0), 120.0)
    assert run.result.success, (run.result, agent.events)
    assert 1 <= run.result.collisions <= 3, run.result
    occ = agent.map
    r, c = occ.grid.to_index(np.column_stack([np.linspace(1.28, 1.65, 8), np.full(8, 2.5)]))
    assert occ.blocked(get_embodiment("habitat"))[r, c].any()


def test_a_target_between_two_reachable_headings_gets_a_step_not_endless_turns():
    from sysnav.control.motion import DiscreteAdapter

    body = get_embodiment("habitat")
    adapter = DiscreteAdapter(body)
    left = np.array([math.cos(0.27), math.sin(0.27)])    # 15.5 degrees to the left
    right = np.array([math.cos(-0.27), math.sin(-0.27)])
    assert adapter.command(left, 1.0, False).action == DiscreteAction.LEFT
    # After that turn the target reads 15.5 degrees to the right: undoing the turn would
    # bring back the first reading, so the robot steps toward it.
    assert adapter.command(right, 1.0, False).action == DiscreteAction.FORWARD
    assert adapter.command(right, 1.0, False).action == DiscreteAction.RIGHT
    far_left = np.array([math.cos(1.2), math.sin(1.2)])
    assert adapter.command(far_left, 1.0, False).action == DiscreteAction.LEFT
