"""``BlindMemory`` on real ray-cast scans: a humanoid walking up to a coffee table."""

from __future__ import annotations

import numpy as np

from sysnav.control.base_autonomy import BaseAutonomy
from sysnav.embodiments import get_embodiment
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.perception.scan_memory import BlindMemory
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.world import Room, Wall, World, WorldObject
from sysnav.types import Pose

TABLE_EDGE = 3.0
HUMANOID = get_embodiment("humanoid")


def hall(table: bool, width: float = 2.4) -> World:
    """A hall with a 0.45 m coffee table whose near edge is at x = 3.0."""
    pts = [(0.0, 0.0), (8.0, 0.0), (8.0, width), (0.0, width)]
    walls = [Wall(pts[i], pts[(i + 1) % 4], 0.12, 2.6) for i in range(4)]
    objects = [WorldObject("obj_0", "coffee_table", (TABLE_EDGE + 0.25, width / 2, 0.225),
                           (0.5, 1.0, 0.45), 0.0, "brown", {}, "room_0")] if table else []
    return World("hall", [Room("room_0", "living_room", pts)], walls, [], objects, 2.6)


def walk(memory: BlindMemory, world: World, xs: np.ndarray, y: float = 1.2) -> None:
    """Feed the memory the scans taken along ``xs`` through ``BaseAutonomy._sense``, as in
    a drive (band points within the denoising radius, range-denoised)."""
    sim = Simulator(WorldScene(world), "humanoid", SimConfig(panorama=None), seed=3)
    occ = OccupancyMap(MapConfig.for_body(sim.body))
    nav = BaseAutonomy(sim.body)
    nav.memory = memory
    for x in xs:
        obs = sim.reset(Pose(float(x), y, 0.0, 0.0))
        nav._sense(obs.lidar, occ, obs.pose)


def nearest(points: np.ndarray, x: float, y: float = 1.2) -> float:
    return float(np.hypot(points[:, 0] - x, points[:, 1] - y).min()) if len(points) else np.inf


def test_the_memory_keeps_a_table_under_the_beams_where_it_is():
    """Walking up to the table, its near edge passes under every beam (the humanoid sees
    nothing 0.45 m high nearer than 0.59 m); the memory still holds it, within 3 cm of the
    edge, and neither nearer (which closes gaps) nor farther (which lets the body touch it)."""
    memory = BlindMemory(HUMANOID)
    stop = TABLE_EDGE - 0.4
    walk(memory, hall(True), np.arange(1.5, stop + 1e-9, 0.1))
    blind = memory.blind_points()
    assert len(blind) > 0
    assert abs(nearest(blind, stop) - 0.4) < 0.03
    assert np.all(blind[:, 2] < 0.5)


def test_a_point_the_beams_reach_again_and_miss_is_forgotten():
    """The table is taken away while the robot stands at it; backing off until the beams
    reach the spot again and then walking back, nothing is remembered there."""
    memory = BlindMemory(HUMANOID)
    stop = TABLE_EDGE - 0.4
    walk(memory, hall(True), np.arange(1.5, stop + 1e-9, 0.1))
    walk(memory, hall(False), np.concatenate([np.arange(stop, 1.99, -0.1),
                                              np.arange(2.0, stop + 1e-9, 0.1)]))
    assert nearest(memory.blind_points(), stop) > 0.7


def test_switched_on_beside_a_table_the_robot_assumes_it_goes_on_under_the_beams():
    """A first scan beside the table shows only where the lowest beam cuts its top, 0.6 m
    off; the memory carries that cut toward the robot, to within 3 cm of the table's edge,
    0.45 m off. The walls of a 1 m corridor, 0.5 m off, are vertical faces and cast no such
    shadow."""
    memory = BlindMemory(HUMANOID)
    stop = TABLE_EDGE - 0.45
    walk(memory, hall(True, width=1.0), [stop], y=0.5)
    blind = memory.blind_points()
    assert nearest(blind, stop, 0.5) < 0.45 + 0.03
    assert np.all(blind[:, 0] > stop + 0.25)
