"""The simulator against geometry we can compute by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from sysnav.embodiments import get_embodiment
from sysnav.sim.sensors import PanoramaSpec, panorama_angles, panorama_pixel
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.truth import geodesic_field, traversability
from sysnav.sim.world import WorldObject, solid_wall_footprints
from sysnav.types import Command, DiscreteAction, Pose

from tests.conftest import cached_world
from tests.worlds import box_room, l_corridor


def test_lidar_ranges_match_a_box_room():
    world = box_room(6.0, 4.0, 2.6, 0.12)
    sim = Simulator(world, "wheeled", SimConfig(panorama=None), seed=3)
    obs = sim.reset(Pose(2.0, 1.5, 0.0, 0.4))
    pts = obs.lidar.astype(float)
    assert pts.shape[1] == 3 and 19000 <= len(pts) <= 20000
    half = 0.06
    planes = np.stack([np.abs(pts[:, 0] - half), np.abs(pts[:, 0] - (6 - half)),
                       np.abs(pts[:, 1] - half), np.abs(pts[:, 1] - (4 - half)),
                       np.abs(pts[:, 2]), np.abs(pts[:, 2] - 2.6)], axis=1)
    err = planes.min(axis=1)
    sigma = sim.config.lidar.range_noise
    assert np.percentile(err, 99) < 4 * sigma
    assert np.abs(err).mean() < 1.5 * sigma
    origin = np.array([2.0, 1.5, get_embodiment("wheeled").lidar_height])
    rel = pts - origin
    elev = np.degrees(np.arcsin(rel[:, 2] / np.linalg.norm(rel, axis=1)))
    assert elev.min() > -52.5 and elev.max() < 7.5 and elev.min() < -45 and elev.max() > 5
    az = np.arctan2(rel[:, 1], rel[:, 0])
    assert np.histogram(az, bins=12)[0].min() > 0.06 * len(pts)
    second = sim.step(Command()).lidar
    assert not np.allclose(second[:100], obs.lidar[:100])


def test_panorama_pixel_at_azimuth_sees_the_object_there():
    yaw, rel_az, dist, cam_h = 0.7, 1.0, 2.0, get_embodiment("wheeled").camera_height
    cx = 3.0 + dist * math.cos(yaw + rel_az)
    cy = 3.0 + dist * math.sin(yaw + rel_az)
    box = WorldObject("obj_0", "cabinet", (cx, cy, cam_h), (0.3, 0.3, 0.3), 0.0, "red", {},
                      "room_0")
    world = box_room(6.5, 6.5, objects=[box])
    spec = PanoramaSpec(512, 256)
    sim = Simulator(world, "wheeled", SimConfig(panorama=spec))
    pano = sim.reset(Pose(3.0, 3.0, 0.0, yaw)).panorama
    assert pano is not None and pano.rgb.shape == (256, 512, 3)
    v, u = panorama_pixel(spec, np.array(rel_az), np.array(0.0))
    phi, theta = panorama_angles(spec)
    assert abs(phi[u] - rel_az) < 2 * math.pi / 512 and abs(theta[v]) < math.pi / 256
    assert sim.instance_id(int(pano.instance[v, u])) == "obj_0"
    assert pano.depth[v, u] == pytest.approx(dist - 0.15, abs=0.03)
    colour = pano.rgb[v, u].astype(int)
    assert colour[0] > 2 * colour[1] and colour[0] > 2 * colour[2]
    back_u = (u + 256) % 512
    assert sim.instance_id(int(pano.instance[v, back_u])) != "obj_0"


def test_instance_channel_matches_object_boxes():
    world = cached_world("apartment", 0)
    scene = WorldScene(world)
    sim = Simulator(scene, "wheeled", SimConfig(panorama=PanoramaSpec(512, 256)))
    from sysnav.sim.truth import body_traversability
    trav = body_traversability(world, sim.body)
    rows, cols = np.nonzero(trav.free & (trav.clearance > 0.5))
    start = trav.grid.to_world(rows[len(rows) // 2], cols[len(rows) // 2])
    pano = sim.reset(Pose(float(start[0]), float(start[1]), 0.0, 0.3)).panorama
    phi, theta = panorama_angles(sim.config.panorama)
    az, el = np.meshgrid(phi + pano.pose.yaw, theta)
    d = pano.depth
    pts = np.stack([np.cos(el) * np.cos(az) * d, np.cos(el) * np.sin(az) * d, np.sin(el) * d],
                   axis=-1) + np.array([pano.pose.x, pano.pose.y, pano.pose.z])
    objs = world.object_by_id()
    checked = 0
    for tag in np.unique(pano.instance):
        name = sim.instance_id(int(tag))
        if name not in objs:
            continue
        o = objs[name]
        p = pts[pano.instance == tag]
        local = p[:, :2] - np.array(o.center[:2])
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        lx = np.abs(c * local[:, 0] + s * local[:, 1])
        ly = np.abs(-s * local[:, 0] + c * local[:, 1])
        assert (lx <= o.size[0] / 2 + 0.02).all() and (ly <= o.size[1] / 2 + 0.02).all()
        assert (np.abs(p[:, 2] - o.center[2]) <= o.size[2] / 2 + 0.02).all()
        assert (pano.rgb[pano.instance == tag].astype(int).std(axis=0) < 40).all()
        checked += 1
    assert checked >= 3


def test_robot_driven_into_a_wall_stops_with_bumped_and_never_inside():
    world = box_room(6.0, 4.0)
    for name in ("wheeled", "quadruped", "humanoid"):
        sim = Simulator(world, name, SimConfig(panorama=None))
        body = sim.body
        sim.reset(Pose(3.0, 2.0, 0.0, 0.0))
        walls = shapely.union_all(solid_wall_footprints(world))
        bumped = []
        for _ in range(80):
            obs = sim.step(Command(vx=5.0))
            p = sim.true_pose
            assert walls.distance(shapely.Point(p.x, p.y)) >= body.radius
            bumped.append(obs.bumped)
        p = sim.true_pose
        assert bumped[-1] and sim.collisions > 0
        assert 6.0 - 0.06 - body.radius - p.x < 0.06
        assert math.hypot(sim.kin.state.vx, sim.kin.state.vy) == 0.0


def test_velocity_limits_and_acceleration():
    world = box_room(30.0, 30.0)
    sim = Simulator(world, "humanoid", SimConfig(panorama=None))
    body = sim.body
    sim.reset(Pose(5.0, 5.0, 0.0, 0.0))
    sim.step(Command(vx=10.0, vy=10.0, wz=10.0))
    s = sim.kin.state
    assert s.vx == pytest.approx(body.acc_lin * 0.1)
    for _ in range(40):
        sim.step(Command(vx=10.0, vy=10.0, wz=10.0))
    s = sim.kin.state
    assert s.vx == pytest.approx(body.max_vx)
    assert s.vy == pytest.approx(body.max_vy) and s.vy <= 0.1
    assert s.wz == pytest.approx(body.max_wz)


def test_habitat_discrete_actions():
    world = box_room(6.0, 4.0)
    sim = Simulator(world, "habitat")
    obs = sim.reset(Pose(1.0, 2.0, 0.0, 0.0))
    assert obs.rgbd is not None and obs.rgbd.rgb.shape == (480, 640, 3)
    valid = obs.rgbd.depth[obs.rgbd.depth > 0]
    assert valid.min() >= 0.5 and valid.max() <= 5.0
    sim.step(Command(action=DiscreteAction.FORWARD))
    assert sim.true_pose.x == pytest.approx(1.25, abs=1e-6)
    sim.step(Command(action=DiscreteAction.LEFT))
    assert sim.true_pose.yaw == pytest.approx(math.radians(30))
    sim.step(Command(action=DiscreteAction.RIGHT))
    sim.step(Command(action=DiscreteAction.RIGHT))
    assert sim.true_pose.yaw == pytest.approx(-math.radians(30))
    with pytest.raises(ValueError):
        sim.step(Command(vx=1.0))
    sim.reset(Pose(1.0, 2.0, 0.0, math.pi))
    obs = None
    for _ in range(10):
        obs = sim.step(Command(action=DiscreteAction.FORWARD))
    assert obs.bumped and sim.true_pose.x >= 0.06 + 0.18


def test_odometry_noise_drifts_the_estimate_and_the_scan_with_it():
    world = box_room(20.0, 6.0)
    cfg = SimConfig(panorama=None, odometry_trans_noise=0.05, odometry_rot_noise=0.05)
    sim = Simulator(world, "wheeled", cfg, seed=1)
    sim.reset(Pose(2.0, 3.0, 0.0, 0.0))
    for _ in range(100):
        obs = sim.step(Command(vx=1.0))
    true = sim.true_pose
    assert math.hypot(obs.pose.x - true.x, obs.pose.y - true.y) > 0.01
    rel = obs.lidar[:, :2] - np.array([obs.pose.x, obs.pose.y])
    world_rel = rel @ np.array([[math.cos(-obs.pose.yaw + true.yaw),
                                 math.sin(-obs.pose.yaw + true.yaw)],
                                [-math.sin(-obs.pose.yaw + true.yaw),
                                 math.cos(-obs.pose.yaw + true.yaw)]])
    back = world_rel + np.array([true.x, true.y])
    on_wall = np.minimum(np.abs(back[:, 1] - 0.06), np.abs(back[:, 1] - 5.94))
    assert np.median(on_wall[np.abs(obs.lidar[:, 2] - 1.0) < 0.5]) < 0.1


def test_geodesic_in_an_l_corridor_matches_the_analytic_value():
    world = l_corridor(0.12)
    res, radius = 0.05, 0.3
    trav = traversability(world, radius, resolution=res)
    k = np.array([8.0 + 0.06, 2.0 - 0.06])
    rho = radius
    a = np.array([1.025, k[1] - rho - 0.1])
    b = np.array([k[0] + rho + 0.1, 9.025])
    src = np.zeros(trav.grid.shape, dtype=bool)
    r, c = trav.grid.to_index(a)
    src[r, c] = True
    field = geodesic_field(trav, src)
    rb, cb = trav.grid.to_index(b)
    a_c = trav.grid.to_world(r, c)
    b_c = trav.grid.to_world(rb, cb)

    def around_corner(p, q, centre, rad):
        """Shortest path from p to q wrapping round a disc at the reflex corner: two tangents
        and the arc between them, on the free side (away from the chord through the wall)."""
        dp, dq = np.linalg.norm(p - centre), np.linalg.norm(q - centre)
        tp, tq = math.sqrt(dp ** 2 - rad ** 2), math.sqrt(dq ** 2 - rad ** 2)
        wrap = 2 * math.pi - math.acos(np.dot(p - centre, q - centre) / (dp * dq))
        arc = wrap - math.acos(rad / dp) - math.acos(rad / dq)
        return tp + tq + rad * arc

    analytic = around_corner(a_c, b_c, k, rho)
    assert abs(field[rb, cb] - analytic) <= res
    straight = np.linalg.norm(a_c - b_c)
    assert field[rb, cb] > straight + 1.0
