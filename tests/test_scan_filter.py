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


def _kd_tree_reference(points: np.ndarray, origin: np.ndarray, k: int = 24, rho: float = 0.05,
                       gate: float = 0.1) -> np.ndarray:
    """The same filter through a KD-tree, written plainly: the compiled grid search must pick
    the same neighbours."""
    from scipy.spatial import cKDTree

    rel = points - origin
    r = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
    u = rel / r[:, None]
    d, i = cKDTree(u).query(u, k=min(k, len(u)), distance_upper_bound=rho)
    ok = np.isfinite(d)
    near = r[np.where(ok, i, 0)]
    ok &= np.abs(near - r[:, None]) < gate
    near = np.sort(np.where(ok, near, np.inf), axis=1)
    median = np.take_along_axis(near, ((ok.sum(axis=1) - 1) // 2)[:, None], axis=1)[:, 0]
    return origin + u * median[:, None]


def test_the_grid_search_finds_the_kd_trees_neighbours_on_real_scans():
    """Scans across a furnished apartment, near walls, in the open, by furniture legs: the
    kernel's result equals the KD-tree filter's to the bit, also for small and odd inputs."""
    from sysnav.sim.generator import generate_world
    from sysnav.sim.truth import body_traversability

    world = generate_world("apartment", 11, 7)
    sim = Simulator(world, "wheeled", SimConfig(panorama=None), seed=4)
    trav = body_traversability(world, sim.body)
    roomy = trav.largest_component() & (trav.clearance > sim.body.radius + 0.1)
    rows, cols = np.nonzero(roomy)
    rng = np.random.default_rng(0)
    for n in rng.choice(len(rows), 12, replace=False):
        x, y = trav.grid.to_world(rows[n:n + 1], cols[n:n + 1])[0]
        obs = sim.reset(Pose(float(x), float(y), 0.0, float(rng.uniform(-3, 3))))
        origin = np.array([x, y, sim.body.lidar_height])
        near = obs.lidar[np.abs(obs.lidar[:, :2] - [x, y]).max(axis=1) <= 2.0].astype(float)
        assert len(near) > 1000
        assert np.array_equal(denoise_ranges(near, origin), _kd_tree_reference(near, origin))
    few = rng.normal(size=(5, 3))
    assert np.array_equal(denoise_ranges(few, np.zeros(3)), _kd_tree_reference(few, np.zeros(3)))
    assert len(denoise_ranges(few[:1], np.zeros(3))) == 1


def test_beams_equally_far_at_the_kth_distance_are_taken_in_their_order():
    """Thirty returns along one beam (a repeated direction, as a non-repetitive pattern can
    give): all at distance 0 from each other, so the 24 nearest are a choice; the first 24 are
    taken, and each point's range becomes their lower median."""
    ranges = 1.0 + 0.001 * np.arange(30)
    u = np.array([0.6, 0.8, 0.0])
    points = ranges[:, None] * u
    out = denoise_ranges(points, np.zeros(3))
    assert np.allclose(np.linalg.norm(out, axis=1), ranges[11])
    assert np.allclose(out / np.linalg.norm(out, axis=1)[:, None], u)
