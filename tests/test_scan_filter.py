"""Range denoising of real ray-cast scans: walls read where they are, edges and thin posts
stay (``sysnav.perception.scan_filter``)."""

from __future__ import annotations

import numpy as np

from sysnav.perception.scan_filter import denoise_ranges
from sysnav.sim.simulator import SimConfig, Simulator
from sysnav.sim.world import Room, Wall, World, WorldObject
from sysnav.types import Pose

WALL = 0.12


def _room(objects: list[WorldObject], walls: list[Wall] | None = None) -> World:
    pts = [(0.0, 0.0), (6.0, 0.0), (6.0, 3.0), (0.0, 3.0)]
    outer = [Wall(pts[i], pts[(i + 1) % 4], WALL, 2.6) for i in range(4)]
    return World("box", [Room("room_0", "room", pts)], outer + (walls or []), [], objects, 2.6)


def _band_scan(world: World, pose: Pose, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """One scan's points in the obstacle band and the sensor origin."""
    sim = Simulator(world, "wheeled", SimConfig(panorama=None), seed=seed)
    obs = sim.reset(pose)
    pts = obs.lidar.astype(float)
    band = (pts[:, 2] >= 0.3) & (pts[:, 2] <= sim.body.height)
    return pts[band], np.array([pose.x, pose.y, sim.body.lidar_height])


def test_a_wall_beside_the_robot_reads_where_it_is_after_denoising():
    """The nearest of hundreds of noisy points on a wall 0.45 m away sits several
    centimetres in front of it; after denoising, within 2.5 cm."""
    face = WALL / 2
    pose = Pose(3.0, face + 0.45, 0.0, 0.0)
    errors_raw, errors = [], []
    for seed in range(5):
        pts, origin = _band_scan(_room([]), pose, seed)
        side = np.abs(pts[:, 0] - pose.x) < 0.5
        raw = pts[side & (pts[:, 1] < pose.y)]
        den = denoise_ranges(pts, origin)[side & (pts[:, 1] < pose.y)]
        errors_raw.append(raw[:, 1].min() - face)
        errors.append(den[:, 1].min() - face)
    assert np.mean(errors_raw) < -0.03
    assert min(errors) > -0.025
    assert max(abs(e) for e in errors) < abs(np.mean(errors_raw)) / 2


def test_a_thin_post_and_a_door_jamb_keep_their_edges():
    """A 4 cm post in front of a far wall is not smoothed away, and the gap between two wall
    stubs reads no wider than it is, from three places: beams past an edge that hit the far
    wall are another surface and are not mixed in."""
    post = WorldObject("obj_0", "post", (2.0, 1.5, 0.6), (0.04, 0.04, 1.2), 0.0, "grey", {},
                       "room_0")
    gap = 0.8
    stubs = [Wall((4.0, 0.0), (4.0, 1.5 - gap / 2), WALL, 2.6),
             Wall((4.0, 1.5 + gap / 2), (4.0, 3.0), WALL, 2.6)]
    half = gap / 2 - WALL / 2  # the stubs' end caps reach half their thickness past the ends
    for pose in (Pose(3.0, 1.5, 0.0, 0.0), Pose(3.3, 1.2, 0.0, 0.0), Pose(3.5, 2.0, 0.0, 0.0)):
        pts, origin = _band_scan(_room([post], stubs), pose)
        den = denoise_ranges(pts, origin)
        assert (np.abs(den[:, :2] - [2.0, 1.5]).max(axis=1) < 0.04).sum() >= 20
        in_gap = np.abs(den[(den[:, 0] > 3.85) & (den[:, 0] < 4.15), 1] - 1.5)
        assert half - 0.03 <= in_gap.min() <= half + 0.005
