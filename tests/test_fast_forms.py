"""Each fast form of a hot-path computation against the numpy form it replaces, bit for bit."""

from __future__ import annotations

import numpy as np

from sysnav.grid import GridSpec
from sysnav.perception.instances import points_in_boxes, robust_box


def test_robust_box_is_numpys_2nd_and_98th_percentile_bit_for_bit():
    rng = np.random.default_rng(0)
    for n in [*range(1, 40), 99, 100, 101, 1000, 2999, 3000]:
        for rep in range(6):
            pts = rng.standard_normal((n, 3)) * rng.uniform(0.01, 10) + rng.uniform(-50, 50, 3)
            if rep % 2:
                pts = np.round(pts, 1).astype(np.float32)
            lo, hi = robust_box(pts)
            assert np.array_equal(lo, np.percentile(pts, 2, axis=0))
            assert np.array_equal(hi, np.percentile(pts, 98, axis=0))


def _sorted_search_counts(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[int]:
    near = points[np.argsort(points[:, 0])]
    xs = near[:, 0]
    out = []
    for low, high in zip(lo, hi):
        a, b = np.searchsorted(xs, [low[0], high[0]])
        cand = near[a:b]
        out.append(int(np.all((cand[:, 1:] >= low[1:]) & (cand[:, 1:] <= high[1:]),
                              axis=1).sum()))
    return out


def test_points_in_boxes_counts_as_a_search_over_sorted_points():
    rng = np.random.default_rng(1)
    for t in range(60):
        pts = rng.uniform(-3, 10, (int(rng.integers(1, 4000)), 3)).astype(np.float32)
        lo = rng.uniform(-4, 9, (int(rng.integers(1, 30)), 3))
        hi = lo + rng.uniform(0.01, 3, lo.shape)
        if t % 2:
            # Points on box faces: the x range is half open, y and z closed.
            pts = np.round(pts, 1).astype(np.float32)
            lo = np.round(lo, 1).astype(np.float32).astype(float)
            hi = np.round(hi, 1).astype(np.float32).astype(float)
        got = points_in_boxes(np.ascontiguousarray(pts, dtype=np.float64), lo, hi)
        assert list(got) == _sorted_search_counts(pts, lo, hi)
    assert len(points_in_boxes(np.zeros((5, 3)), np.zeros((0, 3)), np.zeros((0, 3)))) == 0


def test_unique_flat_is_numpys_unique_of_flat_indices():
    g = GridSpec(0.0, 0.0, 0.1, 300, 400)
    rng = np.random.default_rng(2)
    for _ in range(100):
        r = rng.integers(0, 300, int(rng.integers(0, 5000))) // int(rng.integers(1, 20))
        c = rng.integers(0, 400, len(r))
        assert np.array_equal(g.unique_flat(r, c), np.unique(r * g.cols + c))


def test_instance_stats_are_bincount_and_find_objects_on_a_rendered_panorama():
    from scipy import ndimage

    from sysnav.sim.generator import generate_world
    from sysnav.sim.sim_detector import box_slices, instance_stats
    from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
    from sysnav.sim.truth import body_traversability
    from sysnav.embodiments import get_embodiment
    from sysnav.types import Pose

    world = generate_world("apartment", 3, 6)
    scene = WorldScene(world)
    sim = Simulator(scene, "wheeled", SimConfig())
    n = len(scene.mesh.tags)
    trav = body_traversability(world, get_embodiment("wheeled"))
    rr, cc = np.nonzero(trav.free & (trav.clearance > 0.6))
    for k in np.linspace(0, len(rr) - 1, 3).astype(int):
        xy = trav.grid.to_world(rr[k], cc[k])
        pano = sim.reset(Pose(float(xy[0]), float(xy[1]), 0.0, 0.0)).panorama
        counts, dsum, boxes = instance_stats(pano.instance, pano.depth, n)
        shifted = pano.instance.ravel() + 1
        assert np.array_equal(counts, np.bincount(shifted, minlength=n + 1)[1:])
        assert np.array_equal(dsum, np.bincount(shifted, weights=pano.depth.ravel(),
                                                minlength=n + 1)[1:])
        found = ndimage.find_objects(pano.instance + 1, max_label=n)
        assert counts.sum() > 0
        for tag in range(n):
            assert (found[tag] is None) == (counts[tag] == 0)
            if found[tag] is not None:
                assert box_slices(boxes, tag) == found[tag]


def _nearest_frontier_whole_map(grid, free, known, occupied, here, radius, rejected):
    from scipy import ndimage

    frontier = free & ndimage.binary_dilation(~known) & \
        (ndimage.distance_transform_edt(~occupied) * grid.resolution > radius + 0.1)
    rr, cc = np.nonzero(frontier)
    if not len(rr):
        return None
    xy = grid.to_world(rr, cc)
    d = np.linalg.norm(xy - here, axis=1)
    far = (d > 1.0) & ~rejected(xy)
    if not far.any():
        return None
    return xy[far][int(np.argmin(d[far]))]


def test_clearance_at_a_few_cells_is_the_whole_maps_distance_transform_bit_for_bit():
    from scipy import ndimage

    from sysnav.agents.rooms import nearest_frontier
    from sysnav.grid import clear_of

    rng = np.random.default_rng(3)
    for t in range(40):
        shape = (int(rng.integers(10, 160)), int(rng.integers(10, 160)))
        occupied = rng.random(shape) < rng.uniform(0.0, 0.15) if t else np.zeros(shape, bool)
        rr, cc = np.nonzero(rng.random(shape) < 0.3)
        for reach in (0.3, 0.4, 0.45, 0.55):
            want = ndimage.distance_transform_edt(~occupied)[rr, cc] * 0.05 > reach
            assert np.array_equal(clear_of(occupied, rr, cc, 0.05, reach), want)
        grid = GridSpec(float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), 0.05, *shape)
        known = ndimage.binary_opening(rng.random(shape) < 0.8)
        free = known & ~occupied
        here = grid.to_world(np.array([shape[0] // 2]), np.array([shape[1] // 2]))[0]
        spots = grid.to_world(rng.integers(0, shape[0], 3), rng.integers(0, shape[1], 3))

        def rejected(xy: np.ndarray) -> np.ndarray:
            return np.linalg.norm(xy[:, None] - spots[None], axis=2).min(axis=1) <= 0.5

        for radius in (0.2, 0.3):
            a = nearest_frontier(grid, free, known, occupied, here, radius, rejected)
            b = _nearest_frontier_whole_map(grid, free, known, occupied, here, radius, rejected)
            assert (a is None and b is None) or np.array_equal(a, b)


def test_beside_is_a_3x3_dilation_looked_up_at_the_cells_asked_about():
    from scipy import ndimage

    from sysnav.grid import beside

    rng = np.random.default_rng(4)
    for t in range(200):
        shape = tuple(int(n) for n in rng.integers(1, 50, 2))
        mask = rng.random(shape) < rng.uniform(0.0, 0.4)
        rows, cols = np.nonzero(rng.random(shape) < rng.uniform(0.0, 0.5))
        want = ndimage.binary_dilation(mask, structure=np.ones((3, 3), dtype=bool))
        assert np.array_equal(beside(mask, rows, cols), want[rows, cols])


def test_lidar_hit_points_are_numpys_masked_form_bit_for_bit():
    from sysnav.sim.sensors import _hit_points

    rng = np.random.default_rng(5)
    for n in (0, 1, 7, 1000, 20000):
        dirs = rng.normal(size=(n, 3)).astype(np.float32)
        dist = np.where(rng.random(n) < 0.8, rng.uniform(0.1, 40, n), 0).astype(np.float32)
        position = rng.normal(size=3).astype(np.float32)
        keep = dist > 0
        noise = rng.standard_normal(int(keep.sum()), dtype=np.float32) * np.float32(0.02)
        r = dist[keep]
        r += noise
        want = position[None, :] + dirs[keep] * r[:, None]
        got = _hit_points(position, dirs, dist, noise)
        assert got.dtype == np.float32 and np.array_equal(got, want)


def test_projecting_only_the_flagged_columns_misses_no_point_and_changes_none():
    from sysnav.perception.projection import project_to_panorama
    from sysnav.types import Pose

    rng = np.random.default_rng(6)
    for t in range(120):
        n = int(rng.integers(5, 20000))
        points = rng.normal(size=(n, 3)) * rng.uniform(0.1, 10)
        points[:4] = [[1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
        camera = Pose(*rng.normal(size=3), float(rng.uniform(-7, 7)))
        width = int(rng.choice([64, 1024, 2048]))
        columns = rng.random(width) < (rng.uniform(0.0, 0.3) if t % 10 else 0.0)
        v0, u0, r0 = project_to_panorama(points, camera, width, width // 2)
        v, u, r = project_to_panorama(points, camera, width, width // 2, columns)
        assert np.array_equal(r, r0)
        assert (v[columns[u0]] >= 0).all()
        got = v >= 0
        assert np.array_equal(v[got], v0[got]) and np.array_equal(u[got], u0[got])
        # and none projected that lies two columns or more from every flagged one
        wide = columns.copy()
        for shift in (-2, -1, 1, 2):
            wide |= np.roll(columns, shift)
        assert not (got & ~wide[u0]).any()


def test_the_distance_transform_is_scipys_bit_for_bit():
    from scipy import ndimage

    from sysnav.grid import distance_transform
    from sysnav.sim.generator import generate_world
    from sysnav.sim.truth import obstacle_mask

    rng = np.random.default_rng(7)
    masks = [np.ones((3, 4), dtype=bool), np.zeros((2, 5), dtype=bool),
             np.ones((1, 1), dtype=bool), np.zeros((0, 3), dtype=bool)]
    for t in range(150):
        shape = tuple(int(n) for n in rng.integers(1, 90, 2))
        masks.append(rng.random(shape) < rng.uniform(0.2, 1.0))
        blobs = ndimage.binary_dilation(rng.random(shape) < 0.01, iterations=3)
        masks.append(~blobs)
    world = generate_world("apartment", 3, 6)
    grid = GridSpec.covering(*world.bounds(), 0.05, margin=1.0)
    masks.append(~obstacle_mask(world, grid, 1.0, 0.05))
    for mask in masks:
        assert np.array_equal(distance_transform(mask), ndimage.distance_transform_edt(mask))


def test_the_maps_height_and_step_kernels_are_the_ufunc_at_forms():
    from sysnav.perception.mapping import _fold_steps, _raise

    rng = np.random.default_rng(8)
    for t in range(120):
        top = rng.uniform(-0.5, 2, (40, 50)).astype(np.float32)
        step = rng.uniform(0, 0.3, (40, 50)).astype(np.float32)
        peak = rng.uniform(0, 0.4, (40, 50)).astype(np.float32)
        n = int(rng.integers(1, 2000))
        rows, cols = rng.integers(0, 40, n), rng.integers(0, 50, n)
        if t % 3 == 0:
            rows, cols = rng.integers(20, 23, n), rng.integers(30, 32, n)
        heights = rng.uniform(0.01, 0.4, n).astype(np.float64 if t % 2 else np.float32)
        want = top.copy()
        np.maximum.at(want, (rows, cols), heights)
        _raise(top, rows, cols, heights)
        assert np.array_equal(top, want)
        cells, which = np.unique(rows * 50 + cols, return_inverse=True)
        scan = np.zeros(len(cells), dtype=np.float32)
        np.maximum.at(scan, which, heights)
        r, c = np.divmod(cells, 50)
        want_step, want_peak = step.copy(), peak.copy()
        was = want_peak[r, c]
        want_step[r, c] = np.maximum(want_step[r, c], np.minimum(was, scan))
        want_peak[r, c] = np.maximum(was, scan)
        _fold_steps(step, peak, rows, cols, heights)
        assert np.array_equal(step, want_step) and np.array_equal(peak, want_peak)
