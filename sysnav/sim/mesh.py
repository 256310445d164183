"""The world's triangle mesh: floor, ceiling, walls with door openings cut, object boxes.

Every triangle carries a tag index; ``tags[i]`` names what it belongs to (``floor``,
``ceiling``, ``wall_3``, ``obj_12``). The tag index is the instance id the panorama renders, so
the simulated detector can tell which object a pixel shows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sysnav.sim.world import World, transparent, wall_piece_segments

FLOOR_RGB = (176, 160, 140)
CEILING_RGB = (235, 235, 230)
WALL_RGB = (222, 216, 204)
COLOUR_RGB: dict[str, tuple[int, int, int]] = {
    "black": (30, 30, 30), "white": (240, 240, 240), "gray": (128, 128, 128),
    "red": (200, 30, 30), "orange": (240, 130, 20), "yellow": (240, 210, 40),
    "green": (40, 150, 50), "blue": (30, 80, 200), "purple": (120, 40, 160),
    "pink": (240, 120, 170), "brown": (120, 75, 40), "beige": (215, 195, 160),
}
UNKNOWN_RGB = (160, 160, 160)

_BOX_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                         [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float) / 2
_BOX_FACES = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                       [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def box_triangles(centers: np.ndarray, sizes: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """Triangles (N*12 x 3 x 3) of N oriented boxes, outward-facing."""
    centers, sizes, yaws = (np.asarray(a, dtype=float) for a in (centers, sizes, yaws))
    c, s = np.cos(yaws), np.sin(yaws)
    local = _BOX_CORNERS[None] * sizes[:, None, :]
    x = local[..., 0] * c[:, None] - local[..., 1] * s[:, None]
    y = local[..., 0] * s[:, None] + local[..., 1] * c[:, None]
    verts = np.stack([x, y, local[..., 2]], axis=-1) + centers[:, None, :]
    return verts[:, _BOX_FACES].reshape(-1, 3, 3)


@dataclass(frozen=True)
class Boxes:
    """The solids the mesh tessellates, in mesh order (box ``b`` is triangles ``12 b`` to
    ``12 b + 11``): centres, sizes (length, width, height) and yaws."""

    centers: np.ndarray
    sizes: np.ndarray
    yaws: np.ndarray


LIGHT = np.array([0.35, 0.25, 0.9]) / np.linalg.norm([0.35, 0.25, 0.9])


@dataclass
class WorldMesh:
    """Triangles with their owner tags and pre-lit colours (the last row of ``lit_rgb`` is
    black, for rays that hit nothing: index -1); ``lit_rgba`` packs each colour in a uint32
    so that a render is one 1-D gather; ``triangle_tag`` is ``face_tag`` with -1 appended, so
    that a hit triangle's tag is one gather too (-1 for none)."""

    triangles: np.ndarray
    face_tag: np.ndarray
    tags: list[str]
    tag_rgb: np.ndarray
    lit_rgb: np.ndarray
    lit_rgba: np.ndarray
    triangle_tag: np.ndarray
    boxes: Boxes
    wall_height: float

    @property
    def n_triangles(self) -> int:
        return int(self.triangles.shape[0])

    def tag_index(self) -> dict[str, int]:
        return {t: i for i, t in enumerate(self.tags)}


def build_mesh(world: World) -> WorldMesh:
    """Tessellate ``world``; door openings are holes with the lintel kept above them."""
    xmin, ymin, xmax, ymax = world.bounds()
    pad = 1.0
    tags = ["floor", "ceiling"]
    rgb = [FLOOR_RGB, CEILING_RGB]
    centers, sizes, yaws, owner = [], [], [], []
    slab = 0.02
    extent = (xmax - xmin + 2 * pad, ymax - ymin + 2 * pad)
    mid = ((xmin + xmax) / 2, (ymin + ymax) / 2)
    centers += [(mid[0], mid[1], -slab / 2), (mid[0], mid[1], world.wall_height + slab / 2)]
    sizes += [(extent[0], extent[1], slab)] * 2
    yaws += [0.0, 0.0]
    owner += [0, 1]
    for k, wall in enumerate(world.walls):
        if transparent(wall):
            continue
        tag = len(tags)
        tags.append(f"wall_{k}")
        rgb.append(WALL_RGB)
        for a, b, zb, zt in wall_piece_segments(wall, world.doors):
            length = float(np.linalg.norm(b - a))
            centers.append(((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (zb + zt) / 2))
            sizes.append((length, wall.thickness, zt - zb))
            yaws.append(math.atan2(b[1] - a[1], b[0] - a[0]))
            owner.append(tag)
    for obj in world.objects:
        if transparent(obj):
            continue
        tag = len(tags)
        tags.append(obj.id)
        rgb.append(COLOUR_RGB.get(obj.color or "", UNKNOWN_RGB))
        centers.append(obj.center)
        sizes.append(obj.size)
        yaws.append(obj.yaw)
        owner.append(tag)
    boxes = Boxes(np.array(centers, dtype=float), np.array(sizes, dtype=float),
                  np.array(yaws, dtype=float))
    tris = box_triangles(boxes.centers, boxes.sizes, boxes.yaws)
    face_tag = np.repeat(np.asarray(owner, dtype=np.int32), 12)
    tag_rgb = np.asarray(rgb, dtype=np.uint8)
    normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    light = 0.65 + 0.35 * np.abs(normal @ LIGHT)
    lit = np.clip(tag_rgb[face_tag].astype(float) * light[:, None], 0, 255).astype(np.uint8)
    lit = np.vstack([lit, np.zeros((1, 3), dtype=np.uint8)])
    rgba = np.concatenate([lit, np.full((len(lit), 1), 255, dtype=np.uint8)], axis=1)
    packed = np.ascontiguousarray(rgba).view(np.uint32).ravel()
    return WorldMesh(tris.astype(np.float32), face_tag, tags, tag_rgb, lit, packed,
                     np.append(face_tag, np.int32(-1)), boxes, float(world.wall_height))
