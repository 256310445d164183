"""Base autonomy in closed loop with the simulator, on the robot's own LiDAR map."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from sysnav.control.base_autonomy import BaseAutonomy
from sysnav.control.local_planner import LocalPlan, LocalPlanner
from sysnav.control.motion import speed_scale
from sysnav.embodiments import get_embodiment
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.perception.pinhole import pinhole_points
from sysnav.sim.generator import generate_world
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.world import Room, Wall, World, WorldObject
from sysnav.types import Command, Pose


def corridor(length: float = 12.0, width: float = 2.4, objects=None) -> World:
    pts = [(0.0, 0.0), (length, 0.0), (length, width), (0.0, width)]
    walls = [Wall(pts[i], pts[(i + 1) % 4], 0.12, 2.6) for i in range(4)]
    return World("corridor", [Room("room_0", "corridor", pts)], walls, [], objects or [], 2.6)


def drive(sim: Simulator, nav: BaseAutonomy, occ: OccupancyMap, goal, limit: float = 90.0,
          on_step=None):
    body = sim.body
    obs = sim._observe(False)
    nav.set_waypoint(goal)
    commands = []
    while sim.t < limit:
        origin = np.array([obs.pose.x, obs.pose.y, obs.pose.z + body.lidar_height])
        scan = obs.lidar if obs.rgbd is None else pinhole_points(obs.rgbd)
        occ.update(scan, origin, obs.pose.z, body.radius)
        cmd = nav.step(obs.pose, occ, obs.t, obs.bumped, scan)
        if nav.status != "moving":
            break
        commands.append(cmd)
        obs = sim.step(cmd)
        if on_step is not None:
            on_step(sim)
    return commands


@pytest.mark.slow
def test_a_box_dropped_in_the_corridor_is_driven_around_without_contact():
    world = corridor()
    sim = Simulator(world, "wheeled", SimConfig(panorama=None))
    body = sim.body
    occ = OccupancyMap(MapConfig.for_body(body))
    nav = BaseAutonomy(body)
    sim.reset(Pose(1.0, 1.2, 0.0, 0.0))
    box = WorldObject("obj_0", "box", (6.0, 0.9, 0.35), (0.6, 0.5, 0.7), 0.0, "brown", {},
                      "room_0")
    state = {"dropped": False}

    def drop(s: Simulator) -> None:
        if not state["dropped"] and s.true_pose.x > 2.5:
            world.objects.append(box)
            scene = WorldScene(world)
            pose = s.true_pose
            s.scene = scene
            s.kin.collision = scene.collision(body)
            s.lidar.caster = scene.caster
            s.kin.state.pose = pose
            state["dropped"] = True

    drive(sim, nav, occ, np.array([11.0, 1.2]), on_step=drop)
    assert state["dropped"]
    assert nav.status == "reached"
    assert sim.collisions == 0
    foot = box.footprint()
    traj = np.array(sim.trajectory)
    gaps = [foot.distance(shapely.Point(x, y)) for _, x, y, _ in traj]
    assert min(gaps) >= body.radius
    assert np.abs(traj[:, 2] - 1.2).max() > 0.3


@pytest.mark.slow
def test_a_step_is_crossed_by_the_quadruped_and_avoided_by_the_wheeled_robot():
    step = WorldObject("obj_0", "step", (6.0, 2.0, 0.06), (1.2, 4.0, 0.12), 0.0, "gray", {},
                       "room_0")
    world = corridor(12.0, 4.0, [step])
    wheeled, quadruped = get_embodiment("wheeled"), get_embodiment("quadruped")
    assert wheeled.step_height < 0.12 < quadruped.step_height
    results = {}
    for body in (wheeled, quadruped):
        sim = Simulator(world, body, SimConfig(panorama=None))
        occ = OccupancyMap(MapConfig.for_body(body))
        nav = BaseAutonomy(body)
        sim.reset(Pose(1.5, 2.0, 0.0, 0.0))
        drive(sim, nav, occ, np.array([10.5, 2.0]), limit=60.0)
        traj = np.array(sim.trajectory)
        results[body.name] = (nav.status, traj, sim.collisions)
    status, traj, collisions = results["quadruped"]
    assert status == "reached" and collisions == 0
    assert traj[:, 1].max() > 9.0
    status, traj, collisions = results["wheeled"]
    on_step = (np.abs(traj[:, 1] - 6.0) < 0.6) & (np.abs(traj[:, 2] - 2.0) < 2.0)
    assert not on_step.any() and collisions == 0
    assert status in ("unreachable", "stuck")


def test_humanoid_lateral_velocity_stays_within_its_limit():
    world = corridor(10.0, 6.0)
    sim = Simulator(world, "humanoid", SimConfig(panorama=None))
    body = sim.body
    occ = OccupancyMap(MapConfig.for_body(body))
    nav = BaseAutonomy(body)
    sim.reset(Pose(1.5, 1.5, 0.0, 0.0))
    cmds = drive(sim, nav, occ, np.array([8.0, 4.5]), limit=60.0)
    assert nav.status == "reached" and sim.collisions == 0
    assert cmds and max(abs(c.vy) for c in cmds) <= body.max_vy + 1e-9
    assert max(abs(c.vx) for c in cmds) > 0.3


def test_habitat_profile_reaches_a_waypoint_with_discrete_actions():
    world = corridor(8.0, 3.0)
    sim = Simulator(world, "habitat")
    body = sim.body
    occ = OccupancyMap(MapConfig.for_body(body))
    nav = BaseAutonomy(body)
    sim.reset(Pose(1.0, 1.5, 0.0, 1.5))
    cmds = drive(sim, nav, occ, np.array([6.5, 1.5]), limit=200.0)
    assert nav.status == "reached"
    assert all(c.action is not None for c in cmds)
    assert sim.collisions == 0


def test_unknown_goal_behind_walls_is_reported_not_driven_into():
    world = corridor(6.0, 2.4)
    sim = Simulator(world, "wheeled", SimConfig(panorama=None))
    occ = OccupancyMap(MapConfig.for_body(sim.body))
    nav = BaseAutonomy(sim.body)
    sim.reset(Pose(1.0, 1.2, 0.0, 0.0))
    drive(sim, nav, occ, np.array([3.0, 5.0]), limit=60.0)
    assert nav.status in ("unreachable", "stuck") and sim.collisions == 0
    assert nav.step(sim.true_pose, occ, sim.t) == Command()


def test_the_local_planner_creeps_through_a_gap_only_when_it_clears_the_squeeze_margin():
    """Walls of points across the robot's way leave a gap on the global path: 0.70 m is
    tighter than the normal margin allows (0.72 m) but clears the squeeze margin (0.68 m),
    so the path is taken and flagged for creep speed; 0.64 m is refused."""
    body = get_embodiment("wheeled")
    planner = LocalPlanner(body)
    ys = np.arange(-1.5, 1.5, 0.01)
    guide = np.column_stack([np.linspace(0.0, 3.0, 31), np.zeros(31)])
    for gap, squeeze in ((0.70, True), (0.64, False)):
        wall = np.column_stack([np.full(len(ys), 1.0), ys])[np.abs(ys) > gap / 2]
        plan = planner.plan(wall, np.zeros(2), 0.0, np.array([2.5, 0.0]), guide)
        through = plan is not None and plan.path[:, 0].max() > 1.2
        assert through == squeeze, gap
        if squeeze:
            assert plan.squeeze
            clearance = np.min(np.linalg.norm(plan.path[:, None] - wall[None], axis=2))
            assert clearance >= body.radius + planner.cfg.squeeze_margin - 1e-9


def test_a_goal_nearer_than_one_step_in_front_of_a_counter_is_driven_to():
    """Constraints episode 0026: an approach pose 0.44 m in front of a kitchen counter (a
    bottle at its back), stop tolerance 0.05 m. Within one step (0.1 m) of the pose the
    guide had no sample left; the primitives, which must run free for 0.3 m, all point away
    from the counter, and the robot dithered 0.1 m short until it was reported stuck."""
    body = get_embodiment("wheeled")
    planner = LocalPlanner(body)
    ys = np.arange(-1.5, 1.5, 0.01)
    counter = np.column_stack([np.full(len(ys), 0.52), ys])
    goal = np.array([0.08, 0.03])
    plan = planner.plan(counter, np.zeros(2), 0.0, goal, np.vstack([np.zeros(2), goal]))
    assert plan is not None and plan.index == -1
    assert np.linalg.norm(plan.path[-1] - goal) < 1e-9


def test_off_centre_guide_is_moved_into_the_middle_of_a_tight_gap():
    """The global path runs 4 cm off the middle of a 0.70 m gap (a path on 5 cm cells):
    there it fails even the squeeze margin, and the robot turned at the gap's mouth. Moved
    sideways into the middle it clears the robot by ``centre_margin`` and is taken at creep
    speed; a 0.64 m gap is still refused, and with nothing near, the path is left as it was."""
    body = get_embodiment("wheeled")
    planner = LocalPlanner(body)
    cfg = planner.cfg
    xs = np.arange(0.8, 2.0, 0.01)
    guide = np.column_stack([np.linspace(0.0, 3.0, 31), np.full(31, 0.04)])
    for gap, through in ((0.70, True), (0.64, False)):
        walls = np.vstack([np.column_stack([xs, np.full(len(xs), side * gap / 2)])
                           for side in (-1, 1)])
        plan = planner.plan(walls, np.zeros(2), 0.0, np.array([2.5, 0.04]), guide)
        passed = plan is not None and plan.path[:, 0].max() > 2.0
        assert passed == through, gap
        if through:
            assert plan.squeeze and plan.margin == cfg.centre_margin
            clearance = np.min(np.linalg.norm(plan.path[:, None] - walls[None], axis=2))
            assert clearance >= body.radius + cfg.centre_margin - 1e-9
            inside = (plan.path[:, 0] > 1.0) & (plan.path[:, 0] < 1.8)
            assert np.abs(plan.path[inside, 1]).max() < 0.015
            off = np.linalg.norm(guide[:, None] - walls[None], axis=2).min()
            assert off < body.radius + cfg.squeeze_margin
    path = guide[1:26]
    assert np.array_equal(planner.centred(path, None), path)
    aside = np.array([[0.5, 1.5]])
    planner.plan(aside, np.zeros(2), 0.0, np.array([2.5, 0.04]), guide)
    assert planner.tree is not None
    assert np.allclose(planner.centred(path, planner.tree), path)


@pytest.mark.slow
def test_a_wheeled_robot_drives_through_a_bed_wardrobe_gap_with_6_cm_to_spare():
    """Exploration apartment 3003: the only way to the far side of a bedroom is a 0.72 m gap
    between the bed and the wardrobe. The robot turned at its mouth (the global path ran off
    its middle), and half-way in, as the map closed the gap's sides in, drove back out for a
    14 m way round at every second replan. Through it and back, with no contact."""
    assert _apartment_drive(3003, (7.2, 9.15), (3.9, 8.8), 60.0, "wheeled") == ("reached", 0)


def _mapped_corridor():
    """A base autonomy with one scan of an 8 m corridor mapped, the robot at its west end."""
    sim = Simulator(corridor(8.0, 2.4), "wheeled", SimConfig(panorama=None))
    occ = OccupancyMap(MapConfig.for_body(sim.body))
    obs = sim.reset(Pose(1.0, 1.2, 0.0, 0.0))
    origin = np.array([obs.pose.x, obs.pose.y, obs.pose.z + sim.body.lidar_height])
    occ.update(obs.lidar, origin, obs.pose.z, sim.body.radius)
    return BaseAutonomy(sim.body), occ, obs


def test_a_robot_that_stays_put_is_reported_stuck_though_its_waypoint_keeps_changing():
    """A wedged robot (its pose never changes) whose mid level hands a slightly different
    viewpoint every 2 s, which resets the progress check each time: after the still window
    the base autonomy says ``stuck``, so the mid level can give the viewpoint up."""
    nav, occ, obs = _mapped_corridor()
    window = nav.config.still_window
    t, stuck_at = 0.0, None
    while t < 2 * window:
        if round(t * 10) % 20 == 0:
            nav.set_waypoint(np.array([6.0, 1.0 + 0.2 * ((round(t * 10) // 20) % 2)]))
        nav.step(obs.pose, occ, t, False, obs.lidar)
        if nav.status == "stuck":
            stuck_at = t
            break
        t += 0.1
    assert stuck_at is not None and 0.9 * window <= stuck_at <= window + 0.5


def test_a_robot_rocking_in_front_of_a_gap_is_reported_stuck():
    """A robot that rocks back and forth over 0.45 m (in front of a gap the live scan shows
    too narrow, in exploration apartment 3003), while its mid level keeps handing new
    waypoints beyond the gap: the still check still fires."""
    nav, occ, obs = _mapped_corridor()
    window = nav.config.still_window
    t, stuck_at = 0.0, None
    while t < 3 * window:
        k = round(t * 10)
        if k % 20 == 0:
            nav.set_waypoint(np.array([6.0, 1.0 + 0.2 * ((k // 20) % 2)]))
        x = 1.0 + 0.45 * abs(((k % 40) / 20.0) - 1.0)
        nav.step(Pose(x, 1.2, 0.0, 0.0), occ, t, False, obs.lidar)
        if nav.status == "stuck":
            stuck_at = t
            break
        t += 0.1
    assert stuck_at is not None and stuck_at <= window + 4.5


def test_the_follower_target_does_not_cut_a_bend_round_a_jamb():
    """A path runs along x, then turns up x = 0.8 round a jamb end at (0.42, 0.42); every
    path point keeps the margin. The straight line to the plain lookahead point, which the
    follower would drive, passes 8 cm from the jamb; the safe target's line keeps the
    margin."""
    body = get_embodiment("wheeled")
    planner = LocalPlanner(body)
    angles = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    jamb = np.array([0.42, 0.42]) + 0.02 * np.column_stack([np.cos(angles), np.sin(angles)])
    planner.plan(jamb, np.zeros(2), 0.0, np.array([0.8, 0.8]))
    path = np.vstack([np.column_stack([np.arange(0.1, 0.81, 0.05), np.zeros(15)]),
                      np.column_stack([np.full(16, 0.8), np.arange(0.05, 0.81, 0.05)])])
    reach = body.radius + planner.cfg.margin

    def chord_gap(target: np.ndarray) -> float:
        line = np.linspace(0, 1, 50)[:, None] * target[None]
        return float(np.min(np.linalg.norm(line[:, None] - jamb[None], axis=2)))

    assert np.min(np.linalg.norm(path[:, None] - jamb[None], axis=2)) >= reach
    plain = path[int(np.argmax(np.linalg.norm(path, axis=1) >= 1.0))]
    assert chord_gap(plain) < reach
    target = planner.safe_target(path, 1.0, squeeze=False)
    assert chord_gap(target) >= reach - 1e-3
    assert np.linalg.norm(target) >= 0.5


def _apartment_drive(seed: int, start: tuple[float, float], goal: tuple[float, float],
                     limit: float, body: str = "humanoid") -> tuple[str, int]:
    """One autonomy drive in generated apartment ``seed``: (status, collisions)."""
    world = generate_world("apartment", seed)
    sim = Simulator(WorldScene(world), body, SimConfig(panorama=None), seed=seed)
    occ = OccupancyMap(MapConfig.for_body(sim.body), seed=seed)
    nav = BaseAutonomy(sim.body)
    sim.reset(Pose(start[0], start[1], 0.0, 0.0))
    drive(sim, nav, occ, np.array(goal), limit=limit)
    return nav.status, sim.collisions


@pytest.mark.slow
def test_a_humanoid_whose_path_bends_away_from_its_carrot_does_not_swing_in_place():
    """Apartment 702's first autonomy drive: the global path leaves the start one way, the
    carrot 1.8 m along it lies more than 90 degrees the other way. Turning to the carrot
    while the follower turned to the path kept the humanoid swinging in place until it was
    declared stuck at 15 s."""
    assert _apartment_drive(702, (4.45, 2.35), (2.15, 0.75), limit=90.0) == ("reached", 0)


def test_a_humanoid_remembers_a_coffee_table_that_passed_under_its_beams():
    """Apartment 732's first autonomy drive: the humanoid turns in place beside a 0.45 m
    coffee table, then walks off along it. Its LiDAR at 1.2 m sees nothing that low within
    0.59 m, so the table's edge left the scan as the robot closed in and the robot touched it
    four times. The points seen before now stay in the obstacle set while under the beams, and
    the table's corner, under them from the start, is assumed from where the first scan cut
    its top (``BlindMemory``)."""
    humanoid = get_embodiment("humanoid")
    assert humanoid.lidar_blind_radius(0.45) > humanoid.radius + 0.2
    assert _apartment_drive(732, (1.75, 3.25), (2.95, 4.25), limit=60.0) == ("reached", 0)


def test_near_obstacles_every_body_keeps_a_walking_pace():
    """A quarter of the humanoid's top speed (0.15 m/s) left it walking whole apartments at
    a crawl; brushing past, every body still makes 0.25 m/s, up to its top speed."""
    for name in ("wheeled", "quadruped", "humanoid"):
        body = get_embodiment(name)
        assert speed_scale(body.radius + 0.05, body) * body.max_vx >= 0.25 - 1e-9
        assert speed_scale(body.radius + 2.0, body) == 1.0
    humanoid = get_embodiment("humanoid")
    assert speed_scale(humanoid.radius + 0.3, humanoid) > speed_scale(humanoid.radius, humanoid)


def test_a_humanoid_turning_to_its_carrot_finishes_the_turn():
    """Turning in place to a carrot more than 90 degrees off goes on until the carrot is
    within ``face_release``; stopping at 90 degrees handed over to a primitive pointing the
    other way and the humanoid swung to and fro (autonomy apartment 706). A global path
    taken as the local plan is turned to by the follower instead."""
    nav = BaseAutonomy(get_embodiment("humanoid"))
    primitive = LocalPlan(np.array([[0.1, -0.1], [0.2, -0.2]]), 0.2, 0.5, 7)
    guide = LocalPlan(np.array([[0.1, 0.0], [0.2, 0.0]]), 0.2, 0.5, -1)
    release = nav.config.face_release
    assert nav._face_carrot(1.7, primitive)
    assert nav._face_carrot(1.2, primitive) and nav._face_carrot(release + 0.05, primitive)
    assert not nav._face_carrot(release - 0.05, primitive)
    assert not nav._face_carrot(1.2, primitive)
    assert nav._face_carrot(-1.8, None) and nav._face_carrot(-1.0, None)
    assert not nav._face_carrot(-1.0, guide) and not nav._face_carrot(2.5, guide)


def test_a_replan_that_lengthens_the_route_restarts_the_progress_check():
    """When the map closes the straight way, the distance still to go grows because of what
    was learnt, not for want of progress: the progress check restarts against the new route
    (a walking humanoid was backed off until stuck, autonomy apartment 710). A replan that
    finds the same route keeps the measurements."""
    nav, occ, obs = _mapped_corridor()
    nav.set_waypoint(np.array([6.0, 1.2]))
    nav._replan(occ, obs.pose, 0.0)
    straight = nav._remaining(obs.pose)
    nav.progress.samples = [(0.0, straight), (0.5, straight)]
    nav._replan(occ, obs.pose, 1.0)
    assert len(nav.progress.samples) == 2
    wall = np.array([[3.5, y] for y in np.arange(0.0, 1.6, 0.025)])
    r, c = occ.grid.to_index(wall)
    occ.logodds[r, c] = occ.config.clamp
    nav._replan(occ, obs.pose, 2.0)
    assert nav.path is not None and nav._remaining(obs.pose) > straight + 0.3
    assert nav.progress.samples == []


def test_the_local_obstacles_beside_a_wall_stand_where_its_face_is():
    """Beside a wall 0.45 m away, after twenty scans, the nearest local obstacle point lies
    within 3.5 cm of the face for every body. The raw scan's nearest point lies 6 cm in
    front of it (the nearest of hundreds of returns with 2 cm range noise), and so did the
    map's step cells at the wall's foot: gaps with 7 cm to spare a side read closed
    (autonomy apartments 706, 730)."""
    face = 0.06
    for name in ("wheeled", "quadruped", "humanoid"):
        sim = Simulator(corridor(8.0, 2.4), name, SimConfig(panorama=None), seed=1)
        body = sim.body
        occ = OccupancyMap(MapConfig.for_body(body), seed=1)
        nav = BaseAutonomy(body)
        for k in range(20):
            obs = sim.place(Pose(4.0 - 0.02 * k, face + 0.45, 0.0, 0.0))
            occ.update(obs.lidar, np.array([obs.pose.x, obs.pose.y, body.lidar_height]),
                       0.0, body.radius)
        nav.set_waypoint(np.array([1.0, 1.2]))
        nav.step(obs.pose, occ, obs.t, False, obs.lidar)
        points = nav._obstacles(occ, obs.pose)
        nearest = np.hypot(points[:, 0] - obs.pose.x, points[:, 1] - obs.pose.y).min()
        assert 0.45 - 0.035 < nearest < 0.45 + 0.01, (name, nearest)


def test_the_global_planner_takes_the_widest_of_tight_gaps():
    """A wall across the map has two gaps that both fail the normal margin: a narrow one on
    the straight line and a wider one 2 m aside. The fallback takes the wider although it is
    longer, and the narrow one only when it is the only way (apartment 728: a flat fallback
    cost took a gap 2.5 cm wider than the robot while a door with 7 cm to spare lay near)."""
    from sysnav.control.global_planner import PlannerConfig, cost_grid, plan_path
    from sysnav.grid import GridSpec

    grid = GridSpec(0.0, 0.0, 0.04, 150, 150)
    radius, cfg = 0.3, PlannerConfig()
    start, goal = np.array([3.0, 1.0]), np.array([3.0, 5.0])
    narrow, wide = slice(69, 82), slice(118, 133)

    def wall(gaps: list[slice]) -> np.ndarray:
        blocked = np.zeros(grid.shape, dtype=bool)
        blocked[75, :] = True
        for gap in gaps:
            blocked[75, gap] = False
        return blocked

    free = np.ones(grid.shape, dtype=bool)
    both = wall([narrow, wide])
    _, clearance = cost_grid(both, free, grid.resolution, radius)
    assert radius + cfg.tight_margin < clearance[75, narrow].max() < radius
    assert radius < clearance[75, wide].max() < radius + cfg.margin

    def crossing(path: np.ndarray) -> float:
        return float(path[np.argmin(np.abs(path[:, 1] - 3.02)), 0])

    path = plan_path(grid, both, free, start, goal, radius, cfg)
    assert path is not None and abs(crossing(path) - 5.02) < 0.2
    path = plan_path(grid, wall([narrow]), free, start, goal, radius, cfg)
    assert path is not None and abs(crossing(path) - 3.02) < 0.2


def test_the_global_planner_takes_a_tight_gap_over_a_long_way_round():
    """A wall across the map with a gap on the straight line that fails the normal margin
    and a roomy door 1.8 m or 3.8 m aside: the way round by the near door is taken, the one
    by the far door (more than ``detour`` times the tight route's cost) is not. Through a
    gap that the map shows narrower than the robot, the far door is still the way."""
    from sysnav.control.global_planner import PlannerConfig, cost_grid, plan_path
    from sysnav.grid import GridSpec

    grid = GridSpec(0.0, 0.0, 0.04, 150, 250)
    radius, cfg = 0.3, PlannerConfig()
    start, goal = np.array([3.0, 2.0]), np.array([3.0, 4.0])
    free = np.ones(grid.shape, dtype=bool)
    near, far, fits, narrow = slice(110, 132), slice(160, 182), slice(69, 85), slice(70, 82)
    for gap, door, crossing_x in ((fits, near, 4.84), (fits, far, 3.0), (narrow, far, 6.84)):
        blocked = np.zeros(grid.shape, dtype=bool)
        blocked[75, :] = True
        blocked[75, gap] = False
        blocked[75, door] = False
        _, clearance = cost_grid(blocked, free, grid.resolution, radius)
        width = clearance[75, gap].max()
        if gap == fits:
            assert radius < width < radius + cfg.margin
        else:
            assert radius + cfg.tight_margin < width < radius
        path = plan_path(grid, blocked, free, start, goal, radius, cfg)
        assert path is not None
        x = float(path[np.argmin(np.abs(path[:, 1] - 3.02)), 0])
        assert abs(x - crossing_x) < 0.3, (gap, door, x)


def test_carrots_and_points_along_a_path():
    """The base autonomy's carrot (the first path point far enough from the robot) and the
    ROS 2 navigator's waypoints (a distance along the path)."""
    from sysnav.control.base_autonomy import carrot, point_along

    step = np.arange(0.0, 4.0 + 1e-9, 0.05)
    path = np.vstack([np.column_stack([step, np.zeros_like(step)]),
                      np.column_stack([np.full(len(step) - 1, 4.0), step[1:]])])
    goal = path[-1]
    assert np.allclose(carrot(path, np.array([1.0, 0.2]), 2.0, goal), [3.0, 0.0])
    assert np.allclose(carrot(path, np.array([3.0, 0.0]), 3.0, goal), [4.0, 2.85])
    assert np.allclose(carrot(path, np.array([4.0, 3.0]), 3.0, goal), goal)
    assert np.allclose(carrot(None, np.zeros(2), 3.0, goal), goal)
    assert np.allclose(point_along(path, np.array([1.0, 0.2]), 2.0, goal), [3.0, 0.0])
    assert np.allclose(point_along(path, np.array([3.0, 0.0]), 3.0, goal), [4.0, 2.0])
    assert np.allclose(point_along(path, np.array([4.0, 3.0]), 3.0, goal), goal)
    assert np.allclose(point_along(None, np.zeros(2), 3.0, goal), goal)
