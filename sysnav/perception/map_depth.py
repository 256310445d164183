"""Depth for panorama pixels the LiDAR does not reach, from the robot's own 2.5D map.

The LiDAR is mounted upside down (-52 to 7 degrees of elevation, ``sysnav.embodiments``), so
a picture, mirror or wall-hung screen 1.3 to 2 m up is above its beams until the robot is 5 m
or more away: its mask holds no points and it never becomes an instance. Walls are vertical,
so a pixel's ray can be marched over the occupancy grid instead: it ends at the first
occupied cell that is tall (its observed top reaches ``tall`` above the ground, as walls and
tall furniture do) or that reaches up to the ray's height there. Low furniture a ray passes
over (a sofa under a picture) does not stop it. The result is a point on the wall where the
pixel looks, which is what a flat wall-mounted object is. Only the agent's map and the
camera pose are read, so this works the same on a real robot.
"""

from __future__ import annotations

import numpy as np

from sysnav.perception.mapping import OccupancyMap
from sysnav.perception.projection import pixel_rays
from sysnav.types import Pose


def _march(occ: OccupancyMap, camera: Pose, v: np.ndarray, u: np.ndarray, width: int,
           height: int, ground_z: float, max_range: float, tall: float):
    """Samples along the pixels' rays (one row a pixel): the distances ``ts``, the samples'
    map-frame x, y and height above the ground z, whether each is on the grid, its cell,
    and whether the ray meets what is there (an occupied cell that is ``tall`` or reaches
    up to the ray's height)."""
    g = occ.grid
    az, el = pixel_rays(np.asarray(v, float), np.asarray(u, float), camera, width, height)
    ts = np.arange(0.1, max_range, g.resolution * 0.7)
    x = camera.x + np.cos(az)[:, None] * ts[None]
    y = camera.y + np.sin(az)[:, None] * ts[None]
    z = camera.z - ground_z + np.tan(np.clip(el, -1.4, 1.4))[:, None] * ts[None]
    r, c = g.to_index(np.stack([x, y], axis=-1))
    inside = g.contains(r, c)
    r, c = np.clip(r, 0, g.rows - 1), np.clip(c, 0, g.cols - 1)
    top = occ.top[r, c]
    meets = (occ.logodds[r, c] >= occ.config.occupied_threshold) & ((top >= tall) | (top >= z))
    return az, ts, x, y, z, inside, r, c, meets


def map_depth_points(occ: OccupancyMap, camera: Pose, v: np.ndarray, u: np.ndarray,
                     width: int, height: int, ground_z: float = 0.0, max_range: float = 6.0,
                     tall: float = 1.0) -> np.ndarray:
    """Map-frame points (M x 3, M <= len(v)) where the pixels' rays meet the mapped walls;
    pixels whose ray meets nothing within ``max_range`` are left out."""
    if occ.grid is None or len(v) == 0:
        return np.zeros((0, 3))
    az, ts, _, _, z, inside, _, _, meets = _march(occ, camera, v, u, width, height, ground_z,
                                                  max_range, tall)
    stop = inside & meets & (z > 0.0)
    hit = stop.any(axis=1)
    first = np.argmax(stop, axis=1)[hit]
    k = np.flatnonzero(hit)
    d = ts[first]
    return np.column_stack([camera.x + np.cos(az[k]) * d, camera.y + np.sin(az[k]) * d,
                            ground_z + z[k, first]])


def bearing_point(occ: OccupancyMap, camera: Pose, v: float, u: float, width: int,
                  height: int, ground_z: float = 0.0, max_range: float = 8.0,
                  back: float = 0.3, tall: float = 1.0) -> np.ndarray | None:
    """A map-frame point on a pixel's ray, ``back`` short of the first cell the ray meets
    (as ``map_depth_points`` has it: a wall, the desk a book lies on, not the sofa it is
    seen over), at most as far as the floor under it is mapped free, or at ``max_range``:
    not where the object is, which its pixels cannot tell, but a place on the near side of
    what the ray meets, in the room the object is in or is seen into through a doorway.
    Unmapped cells short of the farthest free one do not stop it: early in a search the
    floor is mapped in patches, and the first gap is often still in the robot's own room.
    The edge of the map stops it as a wall does. ``None`` when no cell under it is free."""
    if occ.grid is None:
        return None
    _, ts, x, y, z, inside, r, c, meets = _march(occ, camera, np.array([v]), np.array([u]),
                                                 width, height, ground_z, max_range, tall)
    x, y, z, inside, r, c, meets = x[0], y[0], z[0], inside[0], r[0], c[0], meets[0]
    stop = ~inside | meets
    end = int(np.argmax(stop)) if stop.any() else len(ts)
    free = np.flatnonzero(inside[:end] & (occ.logodds[r[:end], c[:end]]
                                          <= occ.config.free_threshold))
    if not len(free):
        return None
    end = int(free[-1]) + 1
    k = min(int(np.searchsorted(ts, ts[end - 1] - back)), end - 1)
    return np.array([x[k], y[k], ground_z + max(float(z[k]), 0.0)])
