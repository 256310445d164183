"""Perception pieces on real ray-cast data: projection, carving, fusion, detector error rates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysnav.embodiments import get_embodiment
from sysnav.perception.instances import FusionConfig, InstanceFusion
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.perception.pipeline import Perception
from sysnav.perception.projection import pixel_rays, project_to_panorama
from sysnav.sim.sensors import PanoramaSpec, panorama_angles
from sysnav.sim.sim_detector import DetectorNoise, SimDetector
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.sim.truth import body_traversability
from sysnav.sim.world import WorldObject
from sysnav.types import Command, Detection, Pose
from sysnav.vocabulary import CONFUSABLE
from tests.conftest import cached_world
from tests.worlds import box_room


def test_a_known_point_projects_to_the_right_pixel():
    spec = PanoramaSpec(1024, 512)
    phi, theta = panorama_angles(spec)
    cam = Pose(1.0, 2.0, 1.2, 0.6)
    for u, v in [(0, 0), (511, 256), (700, 100), (1023, 511), (300, 400)]:
        az, el = phi[u] + cam.yaw, theta[v]
        r = 3.7
        p = np.array([[cam.x + r * math.cos(el) * math.cos(az),
                       cam.y + r * math.cos(el) * math.sin(az), cam.z + r * math.sin(el)]])
        rv, ru, rng = project_to_panorama(p, cam, spec.width, spec.height)
        assert (int(rv[0]), int(ru[0])) == (v, u)
        assert rng[0] == pytest.approx(r)


def test_carving_frees_the_cells_along_a_beam():
    m = OccupancyMap(MapConfig(band_high=1.0, carve_rays=100))
    origin = np.array([0.0, 0.0, 0.5])
    end = np.array([[6.0, 0.0, 0.0]])
    for _ in range(3):
        m.update(np.repeat(end, 1, axis=0), origin, 0.0)
    g = m.grid
    for x in np.arange(4.2, 5.7, 0.1):
        r, c = g.to_index(np.array([x, 0.0]))
        assert m.free()[r, c], x
    r, c = g.to_index(np.array([0.5, 2.0]))
    assert not m.known()[r, c]
    wall = np.array([[3.0, 1.0, 0.6], [3.0, 1.0, 0.7]])
    for _ in range(3):
        m.update(wall, origin, 0.0)
    r, c = g.to_index(np.array([3.0, 1.0]))
    assert m.occupied()[r, c]


def test_a_step_needs_two_scans_and_one_stray_floor_return_makes_none():
    """A 12 cm platform scanned from two poses is a step too high for the wheeled robot; one
    outlying floor return 8.5 cm up, in a cell no other scan puts a low return in, is not
    (autonomy apartment 715: such a return stood as a step in a 0.9 m gap for good)."""
    body = get_embodiment("wheeled")
    step = WorldObject("obj_0", "step", (4.0, 3.0, 0.06), (1.0, 1.0, 0.12), 0.0, "gray", {},
                       "room_0")
    world = box_room(8.0, 6.0, objects=[step])
    sim = Simulator(world, body, SimConfig(panorama=None))
    m = OccupancyMap(MapConfig.for_body(body))
    stray = np.array([[2.0, 1.5, 0.085]], dtype=np.float32)
    for k, x in enumerate((2.4, 2.5)):
        obs = sim.place(Pose(x, 3.0, 0.0, 0.0))
        points = np.vstack([obs.lidar, stray]) if k == 0 else obs.lidar
        m.update(points, np.array([x, 3.0, body.lidar_height]), 0.0, body.radius)
    g = m.grid
    r, c = g.to_index(np.array([3.6, 3.0]))
    assert m.step[r, c] > body.step_height and m.blocked(body)[r, c]
    r, c = g.to_index(stray[0, :2])
    assert m.step_peak[r, c] > body.step_height
    assert m.step[r, c] <= body.step_height and not m.blocked(body)[r, c]


def test_map_grows_and_tracks_a_room():
    body = get_embodiment("wheeled")
    world = box_room(30.0, 6.0)
    sim = Simulator(world, body, SimConfig(panorama=None))
    m = OccupancyMap(MapConfig.for_body(body, initial_size=10.0))
    obs = sim.reset(Pose(2.0, 3.0, 0.0, 0.0))
    for x in np.arange(2.0, 28.0, 0.5):
        m.update(obs.lidar, np.array([obs.pose.x, obs.pose.y, body.lidar_height]), 0.0, 0.3)
        obs = sim.place(Pose(float(x), 3.0, 0.0, 0.0))
    g = m.grid
    assert g.cols * g.resolution >= 30.0
    r, c = g.to_index(np.array([15.0, 5.97]))
    assert m.occupied()[r, c]
    r, c = g.to_index(np.array([15.0, 3.0]))
    assert m.free()[r, c]


def _chair(i, x, y):
    return WorldObject(f"obj_{i}", "chair", (x, y, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                       "room_0")


def _fuse_views(world, poses, preset="ideal"):
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    sim = Simulator(scene, body, SimConfig(panorama_period=0.1))
    det = SimDetector(world, scene.mesh, preset, seed=1)
    fusion = InstanceFusion(FusionConfig())
    obs = sim.reset(poses[0])
    scans = []
    for p in poses[1:] + [poses[-1]]:
        scans = (scans + [obs.lidar])[-5:]
        pano = obs.panorama
        dets = det.detect(pano.rgb, ["chair"], pano.image_id, pano.instance, pano.depth)
        fusion.update(dets, pano, np.vstack(scans), obs.t)
        obs = sim.place(p)
    return fusion


def test_two_views_of_one_chair_fuse_into_one_instance():
    world = box_room(8.0, 8.0, objects=[_chair(0, 4.0, 4.0)])
    poses = [Pose(2.0, 4.0, 0.0, 0.0)] * 3 + [Pose(4.0, 6.5, 0.0, -1.57)] * 3
    fusion = _fuse_views(world, poses)
    chairs = [o for o in fusion.instances.values() if o.category == "chair"]
    assert len(chairs) == 1
    c = chairs[0]
    assert np.linalg.norm(c.center[:2] - np.array([4.0, 4.0])) < 0.2
    assert c.detections >= 4 and len(c.seen_from) >= 2
    assert c.best_view is not None and c.best_view.shape[-1] == 4


def test_two_chairs_side_by_side_stay_two():
    world = box_room(8.0, 8.0, objects=[_chair(0, 4.0, 3.7), _chair(1, 4.0, 4.35)])
    poses = [Pose(2.0, 4.0, 0.0, 0.0)] * 3 + [Pose(6.0, 4.0, 0.0, 3.14)] * 3
    fusion = _fuse_views(world, poses)
    chairs = sorted([o for o in fusion.instances.values() if o.category == "chair"],
                    key=lambda o: o.center[1])
    assert len(chairs) == 2
    assert abs(chairs[0].center[1] - 3.7) < 0.2 and abs(chairs[1].center[1] - 4.35) < 0.2


@pytest.mark.slow
def test_sim_detector_recall_falls_with_distance():
    """Per view, a 0.5 m object: about 0.85 at 3 m, about 0.3 at 8 m (realistic preset)."""
    objs = [WorldObject("obj_0", "box", (4.0, 3.0, 0.6), (0.5, 0.5, 0.5), 0.0, "brown", {},
                        "room_0"),
            WorldObject("obj_1", "box", (9.0, 3.0, 0.6), (0.5, 0.5, 0.5), 0.0, "brown", {},
                        "room_0")]
    world = box_room(12.0, 6.0, objects=objs)
    scene = WorldScene(world)
    sim = Simulator(scene, "wheeled", SimConfig())
    pano = sim.reset(Pose(1.0, 3.0, 0.0, 0.0)).panorama
    rates = {}
    for preset in ("ideal", "realistic", "hard"):
        det = SimDetector(world, scene.mesh, preset, seed=5)
        hits = {"obj_0": 0, "obj_1": 0}
        for _ in range(300):
            for d in det.detect(pano.rgb, ["box"], "p", pano.instance, pano.depth):
                tags, counts = np.unique(pano.instance[d.mask], return_counts=True)
                name = sim.instance_id(int(tags[np.argmax(counts)]))
                if name in hits and d.category == "box":
                    hits[name] += 1
        rates[preset] = (hits["obj_0"] / 300, hits["obj_1"] / 300)
    near, far = rates["realistic"]
    assert 0.75 <= near <= 0.92 and 0.2 <= far <= 0.4
    assert rates["ideal"] == (1.0, 1.0)
    assert rates["hard"][0] < near and rates["hard"][1] < far


@pytest.mark.slow
def test_sim_detector_confusions_false_positives_and_confidences():
    body = get_embodiment("wheeled")
    confused = true_dets = fps = views = 0
    conf_true, conf_false = [], []
    for world in (cached_world("apartment", s) for s in range(8)):
        scene = WorldScene(world)
        det = SimDetector(world, scene.mesh, "realistic", seed=3)
        sim = Simulator(scene, body, SimConfig())
        trav = body_traversability(world, body)
        rows, cols = np.nonzero(trav.free & (trav.clearance > 0.6))
        objs = world.object_by_id()
        prompts = sorted({o.category for o in world.objects})
        for k in np.linspace(0, len(rows) - 1, 6).astype(int):
            xy = trav.grid.to_world(rows[k], cols[k])
            pano = sim.reset(Pose(float(xy[0]), float(xy[1]), 0.0, 0.0)).panorama
            views += 1
            for d in det.detect(pano.rgb, prompts, pano.image_id, pano.instance, pano.depth):
                tags, counts = np.unique(pano.instance[d.mask], return_counts=True)
                name = sim.instance_id(int(tags[np.argmax(counts)]))
                truth = objs[name].category if name in objs else None
                if truth is not None and (d.category == truth or
                                          d.category in CONFUSABLE.get(truth, ())):
                    true_dets += 1
                    confused += d.category != truth
                    conf_true.append(d.confidence)
                else:
                    fps += 1
                    conf_false.append(d.confidence)
    assert true_dets > 200
    assert 0.02 <= confused / true_dets <= 0.1
    assert 0.2 <= fps / views <= 1.0
    assert 0.4 <= np.median(conf_true) <= 0.9 and np.median(conf_false) < 0.5
    assert np.percentile(conf_true, 10) >= 0.35 and np.percentile(conf_false, 90) <= 0.55


def _cup_view(distance: float):
    from sysnav.sim.sensors import camera

    cup = WorldObject("obj_0", "cup", (1.0 + distance, 3.0, 0.75), (0.09, 0.09, 0.11), 0.0,
                      "white", {}, "room_0")
    table = WorldObject("obj_1", "table", (1.0 + distance, 3.0, 0.35), (0.6, 0.6, 0.7), 0.0,
                        "brown", {}, "room_0")
    world = box_room(9.0, 6.0, objects=[cup, table])
    scene = WorldScene(world)
    sim = Simulator(scene, "wheeled", SimConfig(panorama=camera("theta-z1")))
    pano = sim.reset(Pose(1.0, 3.0, 0.0, 0.0)).panorama
    return world, scene, pano, scene.mesh.tag_index()["obj_0"]


def test_a_small_objects_pixels_are_counted_in_a_crop_of_the_cameras_full_image():
    """A cup 6 m away is a few pixels of the 1024x512 working image: its count in the Theta
    Z1's 3840x1920 comes from a crop of the full image around it and equals a whole
    render's."""
    world, scene, pano, tag = _cup_view(6.0)
    assert pano.full is not None and (pano.full.width, pano.full.height) == (3840, 1920)
    working = int((pano.instance == tag).sum())
    _, whole = pano.full.crop(np.arange(1920), np.arange(3840))
    det = SimDetector(world, scene.mesh, "realistic", seed=2)
    counted = det.full_pixels(np.array([tag]), np.array([float(working)]), pano.instance,
                              pano.full)
    assert 0 < working * (3840 / 1024) ** 2 < 3 * det.noise.min_pixels
    assert counted[0] == int((whole == tag).sum()) > working


def test_a_cup_is_found_as_often_as_its_pixels_in_the_full_image_allow():
    """A cup 3 m away is about 20 pixels of the working image, half what the pixel rule
    asks; the full image gives it fourteen times as many. The detection rate follows the
    pixel rule on each count."""
    world, scene, pano, tag = _cup_view(3.0)
    working = int((pano.instance == tag).sum())
    det = SimDetector(world, scene.mesh, "realistic", seed=2)
    counted = det.full_pixels(np.array([tag]), np.array([float(working)]), pano.instance,
                              pano.full)
    assert 10 <= working < det.noise.min_pixels <= counted[0]
    dist = float(pano.depth[pano.instance == tag].mean())
    rates = {}
    for name, full in (("sim-1k", None), ("theta-z1", pano.full)):
        hits = 0
        for _ in range(400):
            dets = det.detect(pano.rgb, ["cup"], "p", pano.instance, pano.depth, full=full)
            hits += any(d.category == "cup" and d.mask[pano.instance == tag].any()
                        for d in dets)
        rates[name] = hits / 400
    expect = det.p_detect(np.array([dist] * 2), np.array([0.11] * 2),
                          np.array([working, counted[0]]))
    assert rates["sim-1k"] == pytest.approx(expect[0], abs=0.07)
    assert rates["theta-z1"] == pytest.approx(expect[1], abs=0.07)
    assert rates["theta-z1"] > 1.5 * rates["sim-1k"]


def test_the_working_camera_has_no_full_image_behind_it():
    from sysnav.sim.sensors import camera

    sim = Simulator(box_room(4.0, 4.0), "wheeled", SimConfig(panorama=camera("sim-1k")))
    assert sim.reset(Pose(2.0, 2.0, 0.0, 0.0)).panorama.full is None
    with pytest.raises(ValueError, match="unknown camera"):
        camera("gopro")


def test_a_picture_above_the_lidar_beams_gets_its_points_from_the_map():
    """A picture 1.4-1.9 m up a wall 2.4 m away: the inverted LiDAR's top beam meets that
    wall near 1.05 m, so the mask holds no LiDAR points; marching its pixels over the
    occupancy map puts the instance on the wall where it hangs."""
    pic = WorldObject("obj_0", "picture", (5.92, 2.0, 1.65), (0.04, 0.8, 0.5), 0.0, "blue",
                      {}, "room_0")
    world = box_room(6.0, 4.0, objects=[pic])
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    sim = Simulator(scene, body, SimConfig(panorama_period=0.1))
    perc = Perception(body, SimDetector(world, scene.mesh, "ideal", seed=1), ["picture"])
    obs = sim.reset(Pose(3.5, 2.0, 0.0, 0.0))
    lidar_on_picture = 0
    for _ in range(6):
        perc.update(obs)
        hi = obs.lidar[(obs.lidar[:, 0] > 5.8) & (np.abs(obs.lidar[:, 1] - 2.0) < 0.4)]
        lidar_on_picture += int((hi[:, 2] > 1.4).sum())
        obs = sim.step(Command())
    assert lidar_on_picture == 0
    pics = [o for o in perc.fusion.confirmed() if o.category == "picture"]
    assert len(pics) == 1
    assert np.linalg.norm(pics[0].center - np.array([5.92, 2.0, 1.65])) < 0.3


class _FewPixels:
    """A detector that reports a book in three pixels where ``at`` projects: what a real
    detector does with a book 7 m off, whose mask no LiDAR point or mapped wall lies under."""

    def __init__(self, at: np.ndarray, camera: list) -> None:
        self.at, self.camera = at, camera

    def detect(self, rgb, prompts, image_id="", instance=None, depth=None, full=None):
        h, w = rgb.shape[:2]
        v, u, _ = project_to_panorama(self.at[None], self.camera[0], w, h)
        mask = np.zeros((h, w), dtype=bool)
        mask[v[0], u[0] - 1:u[0] + 2] = True
        return [Detection("book", 0.6, mask, image_id)]


def test_a_detection_too_small_to_place_is_kept_as_a_bearing_toward_it():
    """No point lies under the book's three pixels, so it becomes no instance; it is kept as
    a bearing, on its ray a little short of what the ray meets on the map (the far wall
    here: in the room the book is in), and seen again from the same place it is still one
    bearing."""
    world = box_room(8.0, 4.0)
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    sim = Simulator(scene, body, SimConfig(panorama_period=0.1))
    obs = sim.reset(Pose(1.5, 2.0, 0.0, 0.3))
    book = np.array([6.0, 2.4, 0.8])
    camera = [obs.panorama.pose]
    perc = Perception(body, _FewPixels(book, camera), ["book"],
                      fusion_config=FusionConfig(bearings=True))
    for _ in range(8):
        camera[0] = obs.panorama.pose
        perc.update(obs)
        obs = sim.step(Command())
    assert not perc.fusion.instances
    assert len(perc.bearings) == 1
    b = perc.bearings[0]
    assert b.category == "book" and b.confidence == 0.6
    at = b.point(perc.map)
    assert at is not None
    here = np.array([camera[0].x, camera[0].y])
    ray = (book[:2] - here) / np.linalg.norm(book[:2] - here)
    off = at[:2] - here
    assert abs(off[0] * ray[1] - off[1] * ray[0]) < 0.15, "on the book's bearing"
    wall = (8.0 - here[0]) / ray[0]
    assert wall - 0.8 < float(off @ ray) < wall - 0.2, "short of the far wall"
    none = Perception(body, _FewPixels(book, camera), ["book"])
    none.update(sim.reset(Pose(1.5, 2.0, 0.0, 0.3)))
    assert not none.bearings


def test_pixel_rays_invert_the_projection():
    """Points projected into the panorama and turned back into rays point the same way
    (within one pixel), so depth from the map lands where the pixel looks."""
    rng = np.random.default_rng(4)
    cam = Pose(1.0, -2.0, 1.05, 0.7)
    pts = np.array([cam.x, cam.y, cam.z]) + rng.uniform(-5.0, 5.0, (200, 3))
    v, u, _ = project_to_panorama(pts, cam, 1024, 512)
    az, el = pixel_rays(v, u, cam, 1024, 512)
    rel = pts - np.array([cam.x, cam.y, cam.z])
    true_az = np.arctan2(rel[:, 1], rel[:, 0])
    true_el = np.arcsin(rel[:, 2] / np.linalg.norm(rel, axis=1))
    pixel = 2 * np.pi / 1024
    assert np.abs(np.angle(np.exp(1j * (az - true_az)))).max() <= pixel
    assert np.abs(el - true_el).max() <= np.pi / 512


def test_projection_ranges_are_the_row_norms_to_the_bit():
    rng = np.random.default_rng(5)
    for dtype in (np.float32, np.float64):
        pts = rng.normal(0, 6, (50000, 3)).astype(dtype)
        cam = Pose(0.3, -1.2, 1.1, 0.7)
        _, _, r = project_to_panorama(pts, cam, 1024, 512)
        want = np.linalg.norm(np.asarray(pts, dtype=np.float64) - [cam.x, cam.y, cam.z], axis=1)
        assert np.array_equal(r, want)


def _carve_table(vec, origin, stop, ts, length, ground_z, limit):
    """The beams' low samples as one table of every beam at every distance, written plainly:
    the compiled walk must give the same samples, in the same order."""
    frac = ts[None, :] / length[:, None]
    sz = origin[2] + vec[:, 2:3] * frac
    ok = (ts[None, :] < stop[:, None]) & (sz - ground_z <= limit)
    sx = origin[0] + vec[:, 0:1] * frac
    sy = origin[1] + vec[:, 1:2] * frac
    return np.stack([sx[ok], sy[ok]], axis=-1)


def test_the_carve_kernel_finds_the_cells_of_the_whole_tables_samples():
    from sysnav.grid import GridSpec
    from sysnav.perception.mapping import _carve_cells

    grid = GridSpec(-12.35, -9.8, 0.05, 500, 500)

    rng = np.random.default_rng(2)
    for ground_z in (0.0, np.float64(0.013), np.float32(-0.02)):
        vec = rng.normal(0, 3, (2000, 3)).astype(np.float32)
        vec[:, 2] = rng.uniform(-1.0, 0.2, 2000).astype(np.float32)
        origin = np.array([1.3, -0.7, 0.42], dtype=np.float32)
        length = np.maximum(np.linalg.norm(vec[:, :2], axis=1), 1e-6)
        stop = np.minimum(length - 0.075, 8.0)
        ts = np.arange(0.0, 8.0, 0.04, dtype=np.float32)
        kind = (np.zeros(1, dtype=np.float32) - ground_z).dtype
        rows, cols = _carve_cells(vec, origin, stop, ts, length,
                                  np.array([ground_z, 0.4], dtype=kind), grid.origin_x,
                                  grid.origin_y, grid.resolution)
        samples = _carve_table(vec, origin, stop, ts, length, ground_z, 0.4)
        want_rows, want_cols = grid.to_index(samples)
        assert samples.dtype == np.float32 and len(samples) > 1000
        assert np.array_equal(rows, want_rows) and np.array_equal(cols, want_cols)


def test_a_cameras_4k_panorama_is_worked_on_at_1024_and_kept_whole_for_the_detector():
    from sysnav.perception.projection import working_image

    rgb = np.zeros((1920, 3840, 3), dtype=np.uint8)
    rgb[:, 1920:] = 200
    depth = np.full((1920, 3840), 2.0, dtype=np.float32)
    depth[:, :1920] = 5.0
    small, d, full = working_image(rgb, depth, 1024)
    assert small.shape == (512, 1024, 3) and d.shape == (512, 1024)
    assert (small[:, :512] == 0).all() and (small[:, 512:] == 200).all()
    assert set(np.unique(d)) == {2.0, 5.0} and (d[:, :512] == 5.0).all()
    assert full is not None and (full.width, full.height) == (3840, 1920)
    crop, inst = full.crop(np.arange(10, 20), np.array([3839, 0, 1]))
    assert crop.shape == (10, 3, 3) and inst is None and crop[0, 0, 0] == 200
    same, _, none = working_image(small, d, 1024)
    assert same is small and none is None


def _tv_and_picture(gap: float, preset: str, by_centre: bool) -> list:
    """The tv and picture instances after a robot drives up to a TV on its stand with a
    picture hung ``gap`` above it."""
    tv = WorldObject("obj_0", "tv_monitor", (5.7, 2.0, 0.85), (0.09, 1.0, 0.6), 0.0, "gray",
                     {}, "room_0")
    pic = WorldObject("obj_1", "picture", (5.95, 2.0, 1.5 + gap), (0.04, 0.7, 0.7), 0.0,
                      "blue", {}, "room_0")
    stand = WorldObject("obj_2", "tv_stand", (5.7, 2.0, 0.25), (0.45, 1.2, 0.5), 0.0,
                        "brown", {}, "room_0")
    world = box_room(6.0, 4.0, objects=[tv, pic, stand])
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    sim = Simulator(scene, body, SimConfig(panorama_period=0.1))
    perc = Perception(body, SimDetector(world, scene.mesh, preset, seed=1), ["tv_monitor"],
                      fusion_config=FusionConfig(confusable_by_centre=by_centre))
    obs = sim.reset(Pose(2.5, 2.0, 0.0, 0.0))
    for k in range(12):
        perc.update(obs)
        obs = sim.place(Pose(2.5 + 0.2 * k, 2.0, 0.0, 0.0))
    return sorted((o for o in perc.fusion.instances.values()
                   if set(o.labels) & {"tv_monitor", "picture"}), key=lambda o: o.center[2])


def test_a_picture_hung_just_above_a_tv_is_kept_apart_from_it_by_centres():
    """A picture 2 cm above a TV's top: its box touches the TV's, so by the boxes its
    detections join the TV's instance and all but outvote the TV (in an `apartment-6`
    episode they did, and the robot rejected the TV at arm's length as a picture). Joined
    by centres, confusable labels keep to their own objects, while the detector's own
    confusions (the hard preset's TV seen as a picture) still join the TV."""
    joined = _tv_and_picture(0.02, "ideal", by_centre=False)
    assert len(joined) == 1 and set(joined[0].labels) == {"tv_monitor", "picture"}
    tv, picture = _tv_and_picture(0.02, "ideal", by_centre=True)
    assert set(tv.labels) == {"tv_monitor"} and tv.center[2] < 1.0
    assert picture.category == "picture" and "tv_monitor" not in picture.labels
    confused = _tv_and_picture(0.6, "hard", by_centre=True)
    tv = confused[0]
    assert tv.category == "tv_monitor" and tv.labels.get("picture", 0.0) > 0
    assert all(o.center[2] > 1.5 for o in confused[1:])


def test_a_confused_label_on_part_of_a_long_sofa_joins_the_sofa_when_kept_apart_by_centres():
    """Driving along a 2.8 m sofa, masks that keep one end only put a detection's centre more
    than ``merge_distance`` from the sofa's; with the armchair label on such a detection, the
    centres alone made it a second instance (in a `habitat-profile` episode, an armchair's
    side labelled sofa became a sofa the robot stopped at). A box lying within the instance's
    joins it."""
    sofa = WorldObject("obj_0", "sofa", (3.0, 3.3, 0.45), (2.8, 0.9, 0.9), 0.0, "red", {},
                       "room_0")
    world = box_room(6.0, 4.0, objects=[sofa])
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    noise = DetectorNoise(confusion_rate=0.5, false_positives=0.0, max_mask_loss=0.6)
    for seed in range(4):
        sim = Simulator(scene, body, SimConfig(panorama_period=0.1))
        perc = Perception(body, SimDetector(world, scene.mesh, noise, seed=seed),
                          ["sofa", "armchair"],
                          fusion_config=FusionConfig(confusable_by_centre=True))
        obs = sim.reset(Pose(5.5, 2.2, 0.0, math.pi))
        for k in range(15):
            perc.update(obs)
            obs = sim.place(Pose(5.5 - 0.3 * k, 2.2, 0.0, math.pi))
        instances = list(perc.fusion.instances.values())
        assert len(instances) == 1 and set(instances[0].labels) == {"sofa", "armchair"}
