"""The column renderer against Embree, ray for ray, on generated and hand-made worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysnav.sim.raycast import RayCaster
from sysnav.sim.sensors import (PanoramaCamera, PanoramaSpec, PinholeCamera, PinholeSpec,
                                panorama_angles)
from sysnav.sim.simulator import WorldScene
from sysnav.sim.truth import body_traversability
from sysnav.embodiments import get_embodiment
from sysnav.sim.world import WorldObject
from tests.conftest import cached_world
from tests.worlds import box_room

SPEC = PanoramaSpec(256, 128)


def _yawed(dirs: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return dirs @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def _panorama_rays(spec: PanoramaSpec, yaw: float) -> np.ndarray:
    phi, theta = panorama_angles(spec)
    az, el = np.meshgrid(phi, theta)
    ce = np.cos(el)
    d = np.stack([ce * np.cos(az), ce * np.sin(az), np.sin(el)], axis=-1).reshape(-1, 3)
    return _yawed(d, yaw)


def _free_poses(world, n: int, rng: np.random.Generator) -> list[tuple[np.ndarray, float]]:
    trav = body_traversability(world, get_embodiment("wheeled"))
    rows, cols = np.nonzero(trav.free)
    pick = rng.choice(len(rows), n, replace=False)
    xy = trav.grid.to_world(rows[pick], cols[pick])
    return [(np.array([x, y, 1.02]), float(rng.uniform(-math.pi, math.pi))) for x, y in xy]


def _agree(scene: WorldScene, tag: np.ndarray, dist: np.ndarray, rgb: np.ndarray,
           ref_tag: np.ndarray, ref_dist: np.ndarray, ref_tri: np.ndarray) -> None:
    mesh = scene.mesh
    objects = np.array([t.startswith("obj_") for t in mesh.tags] + [False])
    # Where either sees an object, both see the same one; elsewhere the only differences are
    # coplanar wall pieces (and a wall meeting the ceiling) at the same range, which Embree
    # and the renderer order differently.
    either = objects[tag] | objects[ref_tag]
    assert (tag[either] == ref_tag[either]).all()
    assert ((tag >= 0) == (ref_tag >= 0)).all()
    assert np.abs(dist - ref_dist).max() < 1e-4
    assert (tag != ref_tag).mean() < 0.01
    same = tag == ref_tag
    assert (rgb[same] == mesh.lit_rgb[ref_tri][same]).all()


@pytest.mark.parametrize("kind,seed,rooms", [("apartment", 11, 7), ("apartment", 23, 8),
                                             ("building", 3, 20)])
def test_the_panorama_sees_what_embree_sees(kind, seed, rooms):
    world = cached_world(kind, seed, rooms)
    scene = WorldScene(world)
    caster = RayCaster(scene.mesh)
    cam = PanoramaCamera(scene.mesh, SPEC)
    for pos, yaw in _free_poses(world, 4, np.random.default_rng(seed)):
        rgb, dist, tag = cam.capture(pos, yaw)
        hits = caster.cast(pos, _panorama_rays(SPEC, yaw))
        shape = dist.shape
        _agree(scene, tag, dist, rgb, hits.tag.reshape(shape), hits.distance.reshape(shape),
               hits.triangle.reshape(shape))


def test_the_pinhole_camera_sees_what_embree_sees():
    world = cached_world("apartment", 11, 7)
    scene = WorldScene(world)
    caster = RayCaster(scene.mesh)
    spec = PinholeSpec(160, 120)
    cam = PinholeCamera(scene.mesh, spec)
    f = (spec.width / 2) / math.tan(spec.hfov / 2)
    u = np.arange(spec.width) + 0.5 - spec.width / 2
    v = np.arange(spec.height) + 0.5 - spec.height / 2
    uu, vv = np.meshgrid(u, v)
    rays = np.stack([np.full_like(uu, f), -uu, -vv], axis=-1).reshape(-1, 3)
    norm = np.linalg.norm(rays, axis=1)
    for pos, yaw in _free_poses(world, 4, np.random.default_rng(5)):
        rgb, depth, tag = cam.capture(pos, yaw)
        hits = caster.cast(pos, _yawed(rays / norm[:, None], yaw))
        ref = (hits.distance * f / norm).reshape(depth.shape)
        ref = np.where((ref >= spec.min_depth) & (ref <= spec.max_depth), ref, 0.0)
        shape = depth.shape
        ref_tag = hits.tag.reshape(shape)
        _agree(scene, tag, depth, rgb, ref_tag, ref, hits.triangle.reshape(shape))


def test_turned_boxes_a_low_camera_and_a_camera_inside_a_box():
    objects = [
        WorldObject("obj_0", "table", (2.0, 2.0, 0.375), (1.4, 0.8, 0.75), 0.6, "brown", {},
                    "room_0"),
        WorldObject("obj_1", "wardrobe", (4.6, 1.2, 1.0), (1.0, 0.6, 2.0), -1.1, "white", {},
                    "room_0"),
        WorldObject("obj_2", "lamp", (1.0, 3.0, 1.2), (0.5, 0.5, 0.4), 0.3, "yellow", {},
                    "room_0"),
    ]
    world = box_room(6.0, 4.0, objects=objects)
    scene = WorldScene(world)
    caster = RayCaster(scene.mesh)
    cam = PanoramaCamera(scene.mesh, SPEC)
    # Above the table's top, below it beside the table, and inside the lamp's box (which
    # floats): the first surface on the way out is the lamp's own face.
    for pos, yaw in [((3.0, 3.2, 1.0), 0.3), ((3.3, 2.0, 0.3), -2.0), ((1.0, 3.0, 1.2), 1.0)]:
        rgb, dist, tag = cam.capture(np.array(pos), yaw)
        hits = caster.cast(np.array(pos), _panorama_rays(SPEC, yaw))
        shape = dist.shape
        _agree(scene, tag, dist, rgb, hits.tag.reshape(shape), hits.distance.reshape(shape),
               hits.triangle.reshape(shape))
        assert scene.mesh.tag_index()["obj_0"] in tag or pos[2] > 1.1
    inside = cam.capture(np.array([1.0, 3.0, 1.2]), 0.0)[2]
    assert (inside == scene.mesh.tag_index()["obj_2"]).all()
