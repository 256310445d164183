"""Ground truth for scoring: traversability for a robot radius, geodesic distances, visibility.

Read by the scorer, the episode maker and the tests only; agents never see it (the honesty
rule). Distances run over a 16-neighbour grid graph with Euclidean step lengths, which keeps
the metric error of a grid path under about 3 % on any heading (8 neighbours: up to 8 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from sysnav.embodiments import Embodiment
from sysnav.grid import GridSpec, distance_transform
from sysnav.sim.raster import draw
from sysnav.sim.raycast import RayCaster
from sysnav.sim.world import World, WorldObject, solid_wall_footprints

OBSTACLE_TOP = 1.0
_STEPS = [(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3)
          if (dr, dc) != (0, 0) and np.gcd(abs(dr), abs(dc)) == 1]


@dataclass
class Traversability:
    """Obstacles and the cells a robot's centre may occupy, for one radius."""

    grid: GridSpec
    obstacle: np.ndarray
    clearance: np.ndarray
    free: np.ndarray
    radius: float

    def largest_component(self) -> np.ndarray:
        """The biggest connected free region: the building's floor, without pockets behind
        furniture."""
        labels, _ = ndimage.label(self.free, structure=np.ones((3, 3)))
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        return labels == int(np.argmax(sizes))


def obstacle_mask(world: World, grid: GridSpec, obstacle_top: float = OBSTACLE_TOP,
                  step_height: float = 0.0, touching: bool = False) -> np.ndarray:
    """Cells blocked at floor level: solid walls, and objects the robot can neither pass under
    (bottom below ``obstacle_top``) nor step onto (standing on the floor, top below
    ``step_height``). ``touching`` marks every cell an obstacle overlaps, not only those whose
    centre it covers (the right truth for judging a mapped grid)."""
    pad = grid.resolution / 2 if touching else 0.0
    mask = np.zeros(grid.shape, dtype=bool)
    for foot in solid_wall_footprints(world, z=0.05):
        draw(mask, grid, foot, pad=pad)
    for obj in world.objects:
        if obj.bottom >= obstacle_top:
            continue
        if obj.bottom <= 0.01 and obj.top <= step_height:
            continue
        draw(mask, grid, obj.footprint(), pad=pad)
    return mask


def traversability(world: World, radius: float, resolution: float = 0.05,
                   obstacle_top: float = OBSTACLE_TOP, step_height: float = 0.0
                   ) -> Traversability:
    """Where the centre of a disc robot of ``radius`` fits, inside the rooms."""
    xmin, ymin, xmax, ymax = world.bounds()
    grid = GridSpec.covering(xmin, ymin, xmax, ymax, resolution, margin=0.5)
    obstacle = obstacle_mask(world, grid, obstacle_top, step_height)
    clearance = distance_transform(~obstacle) * resolution
    free = clearance > radius
    inside = np.zeros(grid.shape, dtype=bool)
    for room in world.rooms:
        draw(inside, grid, room.shape)
    return Traversability(grid, obstacle, clearance, free & inside, radius)


def body_traversability(world: World, body: Embodiment, resolution: float = 0.1
                        ) -> Traversability:
    """Traversability for an embodiment, as its collision model in the simulator sees it."""
    return traversability(world, body.radius, resolution, body.height, body.step_height)


def unreachable_rooms(world: World, body: Embodiment) -> dict[str, str]:
    """Rooms a robot of ``body`` cannot drive into from the rest, each with why: no free
    floor for its radius at all, or free floor cut off from the connected floor that reaches
    the most rooms (the larger floor where two parts reach as many)."""
    trav = body_traversability(world, body)
    labels, n = ndimage.label(trav.free, structure=np.ones((3, 3)))
    area = np.bincount(labels.ravel(), minlength=n + 1)
    touched: dict[str, set[int]] = {}
    reach = np.zeros(n + 1)
    for room in world.rooms:
        cells = np.zeros(trav.grid.shape, dtype=bool)
        draw(cells, trav.grid, room.shape)
        touched[room.id] = set(np.unique(labels[cells & trav.free]).tolist())
        for k in touched[room.id]:
            reach[k] += 1
    reach[0] = -1
    main = int(np.lexsort((area, reach))[-1])
    out: dict[str, str] = {}
    for room in world.rooms:
        if not touched[room.id]:
            out[room.id] = f"no free floor for a {body.radius:g} m robot"
        elif main not in touched[room.id]:
            out[room.id] = "its free floor is cut off from the other rooms"
    return out


def box_sample_points(obj: WorldObject) -> np.ndarray:
    """Points on and in an object's box to aim visibility rays at (15 x 3): the centre, the
    corners and face centres pulled 10 % toward the centre (so rays graze no edge)."""
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    hx, hy, hz = (np.asarray(obj.size) / 2) * 0.9
    local = [(0, 0, 0)] + [(a * hx, b * hy, d * hz) for a in (-1, 1) for b in (-1, 1)
                           for d in (-1, 1)]
    local += [(hx, 0, 0), (-hx, 0, 0), (0, hy, 0), (0, -hy, 0), (0, 0, hz), (0, 0, -hz)]
    loc = np.asarray(local, dtype=float)
    x = c * loc[:, 0] - s * loc[:, 1] + obj.center[0]
    y = s * loc[:, 0] + c * loc[:, 1] + obj.center[1]
    return np.stack([x, y, loc[:, 2] + obj.center[2]], axis=1)


def visible_from(caster: RayCaster, obj: WorldObject, eyes: np.ndarray) -> np.ndarray:
    """For each eye position (N x 3): whether a clear ray reaches some point of ``obj``."""
    eyes = np.atleast_2d(np.asarray(eyes, dtype=float))
    if eyes.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    tag = caster.mesh.tag_index()[obj.id]
    pts = box_sample_points(obj)
    origins = np.repeat(eyes, len(pts), axis=0)
    targets = np.tile(pts, (len(eyes), 1))
    first, _, _ = caster.first_tag(origins, targets)
    return (first == tag).reshape(len(eyes), len(pts)).any(axis=1)


def footprint_distance(obj: WorldObject, xy: np.ndarray) -> np.ndarray:
    """2D distance from points (N x 2) to the object's footprint (0 inside)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    rel = xy - np.asarray(obj.center[:2])
    lx = np.abs(c * rel[:, 0] + s * rel[:, 1]) - obj.size[0] / 2
    ly = np.abs(-s * rel[:, 0] + c * rel[:, 1]) - obj.size[1] / 2
    return np.hypot(np.maximum(lx, 0), np.maximum(ly, 0))


def _knight_cells(dr: int, dc: int) -> tuple[tuple[int, int], tuple[int, int]]:
    """The two cells a knight move (2, 1) crosses, as offsets: it may cut no blocked corner."""
    if abs(dr) == 2:
        return (dr // 2, 0), (dr // 2, dc)
    return (0, dc // 2), (dr, dc // 2)


def geodesic_field(trav: Traversability, sources: np.ndarray) -> np.ndarray:
    """Shortest free-space distance (metres) from any source cell to every cell; inf if cut off.

    ``sources`` is a boolean mask over the grid; source cells need not be free (a target
    region), but paths only step through free cells.
    """
    free = trav.free | sources
    rows, cols = trav.grid.shape
    idx = np.full(free.shape, -1, dtype=np.int64)
    cells = np.flatnonzero(free)
    idx.flat[cells] = np.arange(cells.size)
    r, c = np.divmod(cells, cols)
    src, dst, w = [], [], []
    for dr, dc in _STEPS:
        rr, cc = r + dr, c + dc
        ok = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        ok[ok] &= free[rr[ok], cc[ok]]
        if max(abs(dr), abs(dc)) == 2:
            (ar, ac), (br, bc) = _knight_cells(dr, dc)
            ok[ok] &= free[r[ok] + ar, c[ok] + ac] & free[r[ok] + br, c[ok] + bc]
        src.append(np.flatnonzero(ok))
        dst.append(idx[rr[ok], cc[ok]])
        w.append(np.full(int(ok.sum()), np.hypot(dr, dc) * trav.grid.resolution))
    graph = coo_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))),
                       shape=(cells.size, cells.size)).tocsr()
    start = idx.flat[np.flatnonzero(sources)]
    start = start[start >= 0]
    out = np.full(free.shape, np.inf)
    if start.size == 0:
        return out
    dist = dijkstra(graph, directed=True, indices=start, min_only=True)
    out.flat[cells] = dist
    return out
