"""Furnishing rooms by room-type rules, with clearances a robot can live with.

Every accepted floor object keeps the room navigable: on a 5 cm raster of the room (plus the
zones in front of its doors) the free space eroded by the robot radius must still join all of
the room's doors, and every object must stay within reach (1 m) of that space. Placements that
break this are rejected and retried elsewhere, so the property holds by construction; the tests
check it again on the whole world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy import ndimage
from shapely.affinity import rotate, translate
from shapely.geometry import Polygon, box

from sysnav.grid import GridSpec
from sysnav.sim.generator.catalog import CATEGORIES, Category, Rule, categories_for, rules_for
from sysnav.sim.raster import draw
from sysnav.sim.world import Door, Room, World, WorldObject, solid_wall_footprints

ROBOT_RADIUS = 0.3
CLEARANCE_MARGIN = 0.04
REACH = 1.0
RASTER = 0.05
OBSTACLE_TOP = 1.0
WALL_GAP = 0.005
TRIES = 24


def _footprint(cx: float, cy: float, w: float, d: float, yaw: float) -> Polygon:
    return translate(rotate(box(-w / 2, -d / 2, w / 2, d / 2), yaw, origin=(0, 0),
                            use_radians=True), cx, cy)


def door_zone(door: Door, depth: float = 1.2, widen: float = 0.4) -> Polygon:
    """The area either side of a door that furniture must leave clear."""
    return _footprint(door.center[0], door.center[1], door.width + widen, 2 * depth, door.yaw)


@dataclass
class RoomSpace:
    """One room being furnished: its free polygon, its raster and what has been placed."""

    room: Room
    doors: list[Door]
    inner: Polygon
    keepout: Polygon
    grid: GridSpec
    static: np.ndarray
    seeds: list[np.ndarray]
    placed: list[WorldObject] = field(default_factory=list)
    feet: list[Polygon] = field(default_factory=list)
    cells: list[np.ndarray] = field(default_factory=list)
    dynamic: np.ndarray | None = None

    @staticmethod
    def build(world: World, room: Room, wall_clear: float) -> "RoomSpace":
        poly = room.shape
        doors = [d for d in world.doors if room.id in d.rooms]
        zones = [door_zone(d) for d in doors]
        keepout = shapely.union_all([z.intersection(poly) for z in zones]) if zones else Polygon()
        inner = poly.buffer(-wall_clear, join_style="mitre")
        xmin, ymin, xmax, ymax = poly.bounds
        grid = GridSpec.covering(xmin, ymin, xmax, ymax, RASTER, margin=1.5)
        allowed = np.zeros(grid.shape, dtype=bool)
        draw(allowed, grid, shapely.union_all([poly] + zones))
        static = ~allowed
        for wf in solid_wall_footprints(world, z=0.05):
            if wf.intersects(box(*grid_bounds(grid))):
                draw(static, grid, wf)
        seeds = []
        for d, z in zip(doors, zones):
            seed = np.zeros(grid.shape, dtype=bool)
            draw(seed, grid, z.intersection(poly.buffer(0.6)))
            seeds.append(np.flatnonzero(seed))
        return RoomSpace(room, doors, inner, keepout, grid, static, seeds,
                         dynamic=np.zeros(grid.shape, dtype=bool))

    def collides(self, foot: Polygon, bottom: float, top: float, ignore: str | None) -> bool:
        if not self.feet:
            return False
        grown = foot.buffer(0.02, join_style="mitre")
        hits = shapely.intersects(np.asarray(self.feet, dtype=object), grown)
        for k in np.flatnonzero(hits):
            o = self.placed[k]
            if o.id == ignore:
                continue
            if bottom < o.top - 1e-6 and o.bottom < top - 1e-6:
                return True
        return False

    def navigable_with(self, foot: Polygon, blocks: bool) -> bool:
        """Whether the doors stay joined and every object, ``foot`` included, stays in reach.

        ``blocks`` says whether the new object stands in the robot's way (a cup on a table does
        not, but it must still be reachable).
        """
        obstacles = self.static | self.dynamic
        extra = np.zeros(self.grid.shape, dtype=bool)
        draw(extra, self.grid, foot, pad=RASTER / 2)
        if blocks:
            obstacles = obstacles | extra
        clear = ndimage.distance_transform_edt(~obstacles) * RASTER > ROBOT_RADIUS + \
            CLEARANCE_MARGIN
        labels, _ = ndimage.label(clear)
        common: set[int] | None = None
        for seed in self.seeds:
            here = set(np.unique(labels.flat[seed]).tolist()) - {0}
            common = here if common is None else common & here
            if not common:
                return False
        if common is None:
            return True
        reach = np.isin(labels, list(common))
        dist = ndimage.distance_transform_edt(~reach) * RASTER
        targets = list(self.cells) + [np.flatnonzero(extra)]
        return all(c.size == 0 or dist.flat[c].min() <= REACH - 0.08 for c in targets)

    def accept(self, obj: WorldObject, floor_obstacle: bool) -> None:
        foot = obj.footprint()
        self.placed.append(obj)
        self.feet.append(foot)
        mask = np.zeros(self.grid.shape, dtype=bool)
        draw(mask, self.grid, foot, pad=RASTER / 2)
        self.cells.append(np.flatnonzero(mask))
        if floor_obstacle:
            self.dynamic |= mask


def grid_bounds(grid: GridSpec) -> tuple[float, float, float, float]:
    return (grid.origin_x, grid.origin_y, grid.origin_x + grid.cols * grid.resolution,
            grid.origin_y + grid.rows * grid.resolution)


def _edges(poly: Polygon) -> list[tuple[np.ndarray, np.ndarray]]:
    pts = np.asarray(shapely.geometry.polygon.orient(poly, 1.0).exterior.coords)
    return [(pts[i], pts[i + 1]) for i in range(len(pts) - 1)]


class Furnisher:
    """Places objects room by room; all randomness comes from one generator."""

    def __init__(self, world: World, rng: np.random.Generator, kind: str,
                 wall_clear: float, style: str = "procedural") -> None:
        self.world = world
        self.rng = rng
        self.kind = kind
        self.wall_clear = wall_clear
        self.style = style
        self.categories = categories_for(style)

    def _new_id(self) -> str:
        return f"obj_{len(self.world.objects)}"

    def _size(self, cat: Category, scale: float = 1.0) -> tuple[float, float, float]:
        w = float(self.rng.uniform(*cat.width)) * scale
        d = float(self.rng.uniform(*cat.depth)) * (1.0 + (scale - 1.0) * 0.4)
        h = float(self.rng.uniform(*cat.height))
        return round(w, 3), round(d, 3), round(h, 3)

    def _make(self, space: RoomSpace, cat: Category, cx: float, cy: float, bottom: float,
              size: tuple[float, float, float], yaw: float, support: str | None = None
              ) -> WorldObject:
        yaw = round(math.remainder(yaw, 2 * math.pi), 4)
        extra = {"support": support} if support else {}
        return WorldObject(self._new_id(), cat.name,
                           (round(cx, 3), round(cy, 3), round(bottom + size[2] / 2, 3)), size,
                           yaw, str(self.rng.choice(cat.colours)),
                           {"material": str(self.rng.choice(cat.materials))}, space.room.id,
                           extra)

    def _try_add(self, space: RoomSpace, obj: WorldObject, support: WorldObject | None = None
                 ) -> bool:
        foot = obj.footprint()
        if support is None:
            if not space.inner.contains(foot):
                return False
            if obj.bottom < 2.1 and space.keepout.intersects(foot):
                return False
        else:
            top = support.footprint().buffer(-0.01, join_style="mitre")
            if top.is_empty or not top.contains(foot):
                return False
        if space.collides(foot, obj.bottom, obj.top, support.id if support else None):
            return False
        floor_obstacle = support is None and obj.bottom < OBSTACLE_TOP
        if not space.navigable_with(foot, blocks=floor_obstacle):
            return False
        space.accept(obj, floor_obstacle)
        self.world.objects.append(obj)
        return True

    def _against_wall(self, space: RoomSpace, cat: Category, size: tuple[float, float, float],
                      bottom: float, corner: bool) -> WorldObject | None:
        edges = [(a, b) for a, b in _edges(space.inner) if np.linalg.norm(b - a) >= size[0]]
        if not edges:
            return None
        lengths = np.array([np.linalg.norm(b - a) for a, b in edges])
        for _ in range(TRIES):
            a, b = edges[int(self.rng.choice(len(edges), p=lengths / lengths.sum()))]
            length = float(np.linalg.norm(b - a))
            u = (b - a) / length
            if corner:
                t = size[0] / 2 + 0.01 if self.rng.random() < 0.5 else length - size[0] / 2 - 0.01
            else:
                t = float(self.rng.uniform(size[0] / 2, length - size[0] / 2))
            normal = np.array([-u[1], u[0]])
            c = a + u * t + normal * (size[1] / 2 + WALL_GAP)
            obj = self._make(space, cat, float(c[0]), float(c[1]), bottom, size,
                             math.atan2(u[1], u[0]))
            if self._try_add(space, obj):
                return obj
        return None

    def _free(self, space: RoomSpace, cat: Category, size: tuple[float, float, float],
              margin: float = 0.4) -> WorldObject | None:
        region = space.inner.buffer(-(max(size[0], size[1]) / 2 + margin))
        if region.is_empty:
            return None
        xmin, ymin, xmax, ymax = region.bounds
        for _ in range(TRIES):
            x, y = float(self.rng.uniform(xmin, xmax)), float(self.rng.uniform(ymin, ymax))
            if not region.contains(shapely.Point(x, y)):
                continue
            yaw = float(self.rng.integers(4)) * math.pi / 2
            if cat.name in ("chair", "armchair", "stool", "box"):
                yaw += float(self.rng.normal(0, 0.2))
            obj = self._make(space, cat, x, y, 0.0, size, yaw)
            if self._try_add(space, obj):
                return obj
        return None

    def _chair_facing(self, space: RoomSpace, anchor: WorldObject, local: tuple[float, float],
                      facing_yaw: float) -> None:
        cat = self.categories["chair"]
        size = self._size(cat)
        c, s = math.cos(anchor.yaw), math.sin(anchor.yaw)
        x = anchor.center[0] + c * local[0] - s * local[1]
        y = anchor.center[1] + s * local[0] + c * local[1]
        self._try_add(space, self._make(space, cat, x, y, 0.0, size, facing_yaw))

    def _dining(self, space: RoomSpace, rule: Rule) -> None:
        cat = self.categories[rule.category]
        table = self._free(space, cat, self._size(cat, rule.scale), margin=0.75)
        if table is None:
            return
        n = int(self.rng.integers(rule.chairs[0], rule.chairs[1] + 1))
        per_side = max(1, math.ceil(n / 2))
        w, d = table.size[0], table.size[1]
        placed = 0
        for side in (1, -1):
            for k in range(per_side):
                if placed == n:
                    break
                x = (k + 0.5) * w / per_side - w / 2
                y = side * (d / 2 + 0.3)
                self._chair_facing(space, table, (x, y), table.yaw + (math.pi if side > 0 else 0))
                placed += 1

    def _desk(self, space: RoomSpace, rule: Rule, on_wall: bool) -> None:
        cat = self.categories[rule.category]
        size = self._size(cat)
        desk = (self._against_wall(space, cat, size, 0.0, False) if on_wall
                else self._free(space, cat, size, margin=0.8))
        if desk is None:
            return
        self._chair_facing(space, desk, (0.0, desk.size[1] / 2 + 0.3), desk.yaw + math.pi)

    def _on(self, space: RoomSpace, cat: Category, supports: tuple[str, ...]) -> None:
        hosts = [o for o in space.placed if o.category in supports and o.support is None]
        if not hosts:
            return
        size = self._size(cat)
        for _ in range(TRIES):
            host = hosts[int(self.rng.integers(len(hosts)))]
            hw, hd = host.size[0] / 2 - size[0] / 2 - 0.02, host.size[1] / 2 - size[1] / 2 - 0.02
            if hw < 0 or hd < 0:
                continue
            lx, ly = float(self.rng.uniform(-hw, hw)), float(self.rng.uniform(-hd, hd))
            c, s = math.cos(host.yaw), math.sin(host.yaw)
            x = host.center[0] + c * lx - s * ly
            y = host.center[1] + s * lx + c * ly
            obj = self._make(space, cat, x, y, host.top, size, host.yaw, support=host.id)
            if self._try_add(space, obj, support=host):
                return

    def furnish_room(self, room: Room) -> None:
        space = RoomSpace.build(self.world, room, self.wall_clear)
        if space.inner.is_empty:
            return
        rules = sorted(rules_for(room.type, self.kind, self.style), key=_phase)
        for rule in rules:
            if self.rng.random() >= rule.p:
                continue
            cat = self.categories[rule.category]
            for _ in range(int(self.rng.integers(rule.count[0], rule.count[1] + 1))):
                if rule.group == "dining":
                    self._dining(space, rule)
                elif rule.group in ("desk", "free_desk"):
                    self._desk(space, rule, on_wall=rule.group == "desk")
                elif rule.on:
                    self._on(space, cat, rule.on)
                elif rule.hung or cat.mode == "hung":
                    lo, hi = cat.hung_bottom
                    size = self._size(cat)
                    self._against_wall(space, cat, (size[0], 0.04 if rule.hung else size[1],
                                                    size[2]),
                                       round(float(self.rng.uniform(lo, hi)), 3), False)
                elif cat.mode == "free":
                    self._free(space, cat, self._size(cat))
                else:
                    placed = self._against_wall(space, cat, self._size(cat), 0.0,
                                                cat.mode == "corner")
                    if placed is None and self.style == "realistic" and rule.p >= 1.0:
                        # What every such room has comes in a smaller size too (a single
                        # bed, a narrower wardrobe) when the large one does not fit.
                        self._against_wall(space, cat, self._size(cat, 0.65), 0.0,
                                           cat.mode == "corner")


def _phase(rule: Rule) -> int:
    cat = CATEGORIES[rule.category]
    if rule.on:
        return 4
    if rule.hung or cat.mode == "hung":
        return 3
    if rule.group:
        return 1
    if cat.mode == "free":
        return 2
    return 0


def furnish(world: World, rng: np.random.Generator, kind: str, wall_clear: float,
            style: str = "procedural") -> None:
    furnisher = Furnisher(world, rng, kind, wall_clear, style)
    for room in world.rooms:
        furnisher.furnish_room(room)
