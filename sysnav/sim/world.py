"""The world model: typed rooms, walls, doors and objects, as in ``sysnav-world/1``.

Geometry helpers that many consumers need (footprints, wall rectangles, door openings) live
here so that the mesh, the renderer, the validator and the scorer agree on one definition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.affinity import rotate, translate


@dataclass
class Room:
    """``type`` is the vocabulary's room type; ``label`` the world author's word for it where
    that differs (kept for pictures and written back to the file)."""

    id: str
    type: str
    polygon: list[tuple[float, float]]
    extra: dict[str, Any] = field(default_factory=dict)
    label: str = ""

    @property
    def name(self) -> str:
        """The author's word for the room's type, else the type."""
        return self.label or self.type

    @property
    def shape(self) -> Polygon:
        return Polygon(self.polygon)


@dataclass
class Wall:
    start: tuple[float, float]
    end: tuple[float, float]
    thickness: float = 0.12
    height: float = 2.6
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)

    @property
    def direction(self) -> np.ndarray:
        d = np.subtract(self.end, self.start)
        return d / max(np.linalg.norm(d), 1e-12)


@dataclass
class Door:
    center: tuple[float, float]
    width: float = 0.9
    height: float = 2.05
    yaw: float = 0.0
    rooms: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


@dataclass
class WorldObject:
    """``category`` is the vocabulary's name (``sysnav.vocabulary``), which the simulated
    detector and the scorer match; ``label`` is the world author's word where that differs
    (``stove`` for ``oven``), kept for pictures and prompts and written back to the file."""

    id: str
    category: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    color: str | None = None
    attributes: dict[str, Any] = field(default_factory=dict)
    room: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    label: str = ""

    @property
    def name(self) -> str:
        """The author's word for the object, else its category."""
        return self.label or self.category

    @property
    def bottom(self) -> float:
        return self.center[2] - self.size[2] / 2

    @property
    def top(self) -> float:
        return self.center[2] + self.size[2] / 2

    @property
    def support(self) -> str | None:
        """The id of the object this one stands on, when the world says so."""
        value = self.extra.get("support")
        return value if isinstance(value, str) else None

    def footprint(self) -> Polygon:
        """The rotated box seen from above."""
        sx, sy = self.size[0], self.size[1]
        poly = box(-sx / 2, -sy / 2, sx / 2, sy / 2)
        poly = rotate(poly, self.yaw, origin=(0, 0), use_radians=True)
        return translate(poly, self.center[0], self.center[1])

    def corners_xy(self) -> np.ndarray:
        """The four footprint corners (4 x 2), counter-clockwise."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.array(self.center[:2])


@dataclass
class World:
    name: str
    rooms: list[Room]
    walls: list[Wall]
    doors: list[Door]
    objects: list[WorldObject]
    wall_height: float = 2.6
    source: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def room_by_id(self) -> dict[str, Room]:
        return {r.id: r for r in self.rooms}

    def object_by_id(self) -> dict[str, WorldObject]:
        return {o.id: o for o in self.objects}

    def bounds(self) -> tuple[float, float, float, float]:
        """xmin, ymin, xmax, ymax over rooms and walls."""
        pts = [p for r in self.rooms for p in r.polygon]
        pts += [w.start for w in self.walls] + [w.end for w in self.walls]
        arr = np.asarray(pts, dtype=float)
        return (float(arr[:, 0].min()), float(arr[:, 1].min()),
                float(arr[:, 0].max()), float(arr[:, 1].max()))

    def floor_area(self) -> float:
        return float(sum(r.shape.area for r in self.rooms))

    def floor_coverage(self, room: Room | None = None) -> float:
        """The share of ``room``'s floor (the whole home's without one) under furniture
        standing on it (objects below 1 m from the floor, not on a support), as a robot's
        map sees it."""
        feet = [o.footprint() for o in self.objects
                if o.support is None and o.bottom < 1.0 and (room is None or o.room == room.id)]
        if not feet:
            return 0.0
        under = shapely.union_all(feet)
        if room is None:
            return float(under.area / self.floor_area())
        return float(under.intersection(room.shape).area / room.shape.area)

    def room_at(self, x: float, y: float) -> str | None:
        """The id of the room whose polygon holds the point, or None."""
        pt = shapely.Point(x, y)
        for r in self.rooms:
            if r.shape.covers(pt):
                return r.id
        return None


def door_opening(door: Door, wall: Wall, tol: float = 0.05) -> tuple[float, float] | None:
    """The interval (from the wall's start, metres) that ``door`` cuts out of ``wall``, if any.

    A door sits in a wall when its centre lies on the wall's centre line (within half the
    thickness plus ``tol``) and its opening overlaps the wall's extent.
    """
    start = np.asarray(wall.start, dtype=float)
    d = wall.direction
    rel = np.asarray(door.center, dtype=float) - start
    along = float(rel @ d)
    across = float(abs(rel[0] * d[1] - rel[1] * d[0]))
    if across > wall.thickness / 2 + tol:
        return None
    lo, hi = along - door.width / 2, along + door.width / 2
    lo, hi = max(lo, 0.0), min(hi, wall.length)
    if hi - lo <= 1e-6:
        return None
    return lo, hi


def wall_pieces(wall: Wall, doors: list[Door]) -> list[tuple[float, float, float, float]]:
    """The wall split into solid boxes: (from, to, z_bottom, z_top) along the wall.

    Full-height pieces between openings, and a lintel above each opening that is lower than
    the wall. Overlapping openings are merged first.
    """
    openings = sorted(
        (iv[0], iv[1], d.height) for d in doors if (iv := door_opening(d, wall)) is not None)
    merged: list[list[float]] = []
    for lo, hi, h in openings:
        if merged and lo <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], hi)
            merged[-1][2] = min(merged[-1][2], h)
        else:
            merged.append([lo, hi, h])
    pieces: list[tuple[float, float, float, float]] = []
    cursor = 0.0
    for lo, hi, h in merged:
        if lo > cursor + 1e-6:
            pieces.append((cursor, lo, 0.0, wall.height))
        if h < wall.height - 1e-6:
            pieces.append((lo, hi, h, wall.height))
        cursor = max(cursor, hi)
    if wall.length > cursor + 1e-6:
        pieces.append((cursor, wall.length, 0.0, wall.height))
    return pieces


def transparent(thing: "Wall | WorldObject") -> bool:
    """Glass (``"transparent": true`` in its ``extra``): it stops the robot but no ray cast
    sees it, as a glass door, a French window or a railing escapes a LiDAR and a depth
    camera."""
    return bool(thing.extra.get("transparent", False))


def wall_piece_segments(wall: Wall, doors: list[Door]
                        ) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Solid wall pieces as centre-line segments (a, b, z_bottom, z_top) in the world.

    Pieces that reach an end of the wall are extended by half the thickness there, so that
    walls meeting at a corner or a T close without a gap.
    """
    start = np.asarray(wall.start, dtype=float)
    d = wall.direction
    half = wall.thickness / 2
    out = []
    for lo, hi, zb, zt in wall_pieces(wall, doors):
        lo_ext = lo - half if lo <= 1e-6 else lo
        hi_ext = hi + half if hi >= wall.length - 1e-6 else hi
        out.append((start + d * lo_ext, start + d * hi_ext, zb, zt))
    return out


def solid_wall_footprints(world: World, z: float = 0.5) -> list[Polygon]:
    """Footprints of the wall parts that are solid at height ``z`` (door openings removed)."""
    out: list[Polygon] = []
    for wall in world.walls:
        for a, b, zb, zt in wall_piece_segments(wall, world.doors):
            if zb <= z < zt:
                out.append(shapely.buffer(shapely.LineString([a, b]), wall.thickness / 2,
                                          cap_style="flat"))
    return out
