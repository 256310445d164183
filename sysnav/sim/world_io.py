"""Load, validate and save ``sysnav-world/1`` files.

Errors are for what makes a world unusable and stop at the first problem, named by file and
JSON path. Warnings are for what is merely unusual (imported worlds have chairs tucked under
tables and cabinets touching walls) and never stop a load.

Object categories and room types are read through the shared vocabulary (``sysnav.vocabulary``):
a world that calls its ovens ``stove`` holds ovens, with ``stove`` kept as the author's label
and written back as it was. A category the vocabulary does not know is kept as written (case
and spacing folded) and named in one warning.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from shapely.geometry import LinearRing, Point, Polygon
from shapely.strtree import STRtree

from sysnav.jsonio import Reader, read_json, write_json
from sysnav.sim.world import (Door, Room, Wall, World, WorldObject, door_opening,
                              solid_wall_footprints)
from sysnav.vocabulary import COLOURS, OBJECTS, category, colour, room_type

WORLD_FORMAT = "sysnav-world/1"
log = logging.getLogger("sysnav.world")

_ROOM_KEYS = {"id", "type", "polygon"}
_WALL_KEYS = {"start", "end", "thickness", "height"}
_DOOR_KEYS = {"center", "width", "height", "yaw", "rooms"}
_OBJECT_KEYS = {"id", "category", "center", "size", "yaw", "color", "attributes", "room"}
_WORLD_KEYS = {"format", "name", "source", "wall_height", "rooms", "walls", "doors", "objects"}


def _extra(d: dict, known: set[str]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k not in known}


def world_from_dict(doc: Any, source: str = "<world>") -> World:
    """Parse and validate a world document; raises ``FormatError`` at the first problem."""
    rd = Reader(source)
    rd.check_format(doc, WORLD_FORMAT)
    name = rd.string(rd.field(doc, "name", "$"), "$.name")
    wall_height = rd.number(doc.get("wall_height", 2.6), "$.wall_height", positive=True)
    src = doc.get("source")
    if src is not None and not isinstance(src, str):
        raise rd.fail("$.source", "expected a string")
    ids: dict[str, str] = {}

    def claim(ident: str, path: str) -> None:
        if ident in ids:
            raise rd.fail(path, f"duplicate id {ident!r} (first used at {ids[ident]})")
        ids[ident] = path

    rooms: list[Room] = []
    for i, r in enumerate(rd.array(rd.field(doc, "rooms", "$"), "$.rooms")):
        p = f"$.rooms[{i}]"
        r = rd.obj(r, p)
        rid = rd.string(rd.field(r, "id", p), f"{p}.id")
        claim(rid, f"{p}.id")
        rtype = rd.string(rd.field(r, "type", p), f"{p}.type")
        pts = rd.array(rd.field(r, "polygon", p), f"{p}.polygon")
        if len(pts) < 3:
            raise rd.fail(f"{p}.polygon", f"needs at least 3 points, has {len(pts)}")
        poly = [rd.vector(q, f"{p}.polygon[{j}]", 2) for j, q in enumerate(pts)]
        ring = LinearRing(poly)
        if not ring.is_simple:
            raise rd.fail(f"{p}.polygon", "is self-intersecting")
        if Polygon(poly).area <= 1e-9:
            raise rd.fail(f"{p}.polygon", "has zero area")
        kind = room_type(rtype)
        rooms.append(Room(rid, kind, [tuple(q) for q in poly], _extra(r, _ROOM_KEYS),
                          rtype if rtype != kind else ""))
    if not rooms:
        raise rd.fail("$.rooms", "a world needs at least one room")
    room_ids = {r.id for r in rooms}

    walls: list[Wall] = []
    for i, w in enumerate(rd.array(rd.field(doc, "walls", "$"), "$.walls")):
        p = f"$.walls[{i}]"
        w = rd.obj(w, p)
        start = rd.vector(rd.field(w, "start", p), f"{p}.start", 2)
        end = rd.vector(rd.field(w, "end", p), f"{p}.end", 2)
        if start == end:
            raise rd.fail(p, "has zero length (start equals end)")
        thick = rd.number(w.get("thickness", 0.12), f"{p}.thickness", positive=True)
        height = rd.number(w.get("height", wall_height), f"{p}.height", positive=True)
        walls.append(Wall(start, end, thick, height, _extra(w, _WALL_KEYS)))

    doors: list[Door] = []
    for i, d in enumerate(rd.array(doc.get("doors", []), "$.doors")):
        p = f"$.doors[{i}]"
        d = rd.obj(d, p)
        center = rd.vector(rd.field(d, "center", p), f"{p}.center", 2)
        width = rd.number(rd.field(d, "width", p), f"{p}.width", positive=True)
        height = rd.number(d.get("height", 2.05), f"{p}.height", positive=True)
        yaw = rd.number(d.get("yaw", 0.0), f"{p}.yaw")
        drooms = rd.array(d.get("rooms", []), f"{p}.rooms")
        for j, ref in enumerate(drooms):
            rd.string(ref, f"{p}.rooms[{j}]")
            if ref not in room_ids:
                raise rd.fail(f"{p}.rooms[{j}]", f"refers to unknown room {ref!r}")
        doors.append(Door(center, width, height, yaw, list(drooms), _extra(d, _DOOR_KEYS)))

    objects: list[WorldObject] = []
    for i, o in enumerate(rd.array(rd.field(doc, "objects", "$"), "$.objects")):
        p = f"$.objects[{i}]"
        o = rd.obj(o, p)
        oid = rd.string(rd.field(o, "id", p), f"{p}.id")
        claim(oid, f"{p}.id")
        cat = rd.string(rd.field(o, "category", p), f"{p}.category")
        center = rd.vector(rd.field(o, "center", p), f"{p}.center", 3)
        size = rd.vector(rd.field(o, "size", p), f"{p}.size", 3, positive=True)
        yaw = rd.number(o.get("yaw", 0.0), f"{p}.yaw")
        color = o.get("color")
        if color is not None:
            rd.string(color, f"{p}.color")
            color = colour(color) or color
        attrs = o.get("attributes", {})
        rd.obj(attrs, f"{p}.attributes")
        room = o.get("room")
        if room is not None:
            rd.string(room, f"{p}.room")
            if room not in room_ids:
                raise rd.fail(f"{p}.room", f"refers to unknown room {room!r}")
        canon = category(cat)
        objects.append(WorldObject(oid, canon, center, size, yaw, color, dict(attrs), room,
                                   _extra(o, _OBJECT_KEYS), cat if cat != canon else ""))
    object_ids = {o.id for o in objects}
    for i, o in enumerate(objects):
        if o.support is not None and o.support not in object_ids:
            raise rd.fail(f"$.objects[{i}].support", f"refers to unknown object {o.support!r}")

    world = World(name, rooms, walls, doors, objects, wall_height, src, _extra(doc, _WORLD_KEYS))
    for o in world.objects:
        if o.room is None:
            o.room = world.room_at(o.center[0], o.center[1])
    return world


def world_to_dict(world: World) -> dict[str, Any]:
    """The document for ``world``; unknown keys read from a file are written back."""
    doc: dict[str, Any] = {"format": WORLD_FORMAT, "name": world.name}
    if world.source is not None:
        doc["source"] = world.source
    doc["wall_height"] = world.wall_height
    doc.update(world.extra)
    doc["rooms"] = [{"id": r.id, "type": r.name,
                     "polygon": [list(p) for p in r.polygon], **r.extra} for r in world.rooms]
    doc["walls"] = [{"start": list(w.start), "end": list(w.end), "thickness": w.thickness,
                     "height": w.height, **w.extra} for w in world.walls]
    doc["doors"] = [{"center": list(d.center), "width": d.width, "height": d.height,
                     "yaw": d.yaw, "rooms": list(d.rooms), **d.extra} for d in world.doors]
    objs = []
    for o in world.objects:
        od: dict[str, Any] = {"id": o.id, "category": o.name, "center": list(o.center),
                              "size": list(o.size), "yaw": o.yaw}
        if o.color is not None:
            od["color"] = o.color
        if o.attributes:
            od["attributes"] = o.attributes
        if o.room is not None:
            od["room"] = o.room
        od.update(o.extra)
        objs.append(od)
    doc["objects"] = objs
    return doc


def world_warnings(world: World) -> list[str]:
    """What is unusual but loadable: categories the vocabulary does not know, doors on no
    wall, objects outside rooms or crossing things."""
    out: list[str] = []
    unknown: dict[str, int] = {}
    for o in world.objects:
        if o.category not in OBJECTS:
            unknown[o.name] = unknown.get(o.name, 0) + 1
    if unknown:
        out.append("object categories the vocabulary does not know, matched as written: "
                   + ", ".join(f"{w} ({n})" for w, n in sorted(unknown.items())))
    for i, d in enumerate(world.doors):
        if not any(door_opening(d, w) is not None for w in world.walls):
            out.append(f"doors[{i}] at ({d.center[0]:.2f}, {d.center[1]:.2f}) is on no wall")
    rooms = [r.shape for r in world.rooms]
    room_tree = STRtree(rooms)
    walls = solid_wall_footprints(world, z=0.05)
    wall_tree = STRtree(walls) if walls else None
    feet = [o.footprint() for o in world.objects]
    for i, o in enumerate(world.objects):
        if o.color is not None and o.color not in COLOURS:
            out.append(f"objects[{i}] ({o.id}) has colour {o.color!r} outside the palette")
        centre = Point(o.center[0], o.center[1])
        if len(room_tree.query(centre, predicate="intersects")) == 0:
            out.append(f"objects[{i}] ({o.id}, {o.name}) lies outside every room")
        if wall_tree is not None and o.bottom < 2.0:
            hits = wall_tree.query(feet[i], predicate="intersects")
            if any(walls[h].intersection(feet[i]).area > 1e-4 for h in hits):
                out.append(f"objects[{i}] ({o.id}, {o.name}) crosses a wall")
    tree = STRtree(feet)
    for i, o in enumerate(world.objects):
        for j in tree.query(feet[i], predicate="intersects"):
            j = int(j)
            if j <= i:
                continue
            other = world.objects[j]
            if o.support == other.id or other.support == o.id:
                continue
            if o.top <= other.bottom + 1e-6 or other.top <= o.bottom + 1e-6:
                continue
            if feet[i].intersection(feet[j]).area > 1e-4:
                out.append(f"objects[{i}] ({o.id}) overlaps objects[{j}] ({other.id})")
    return out


def load_world(path: str | Path, warn: bool = True) -> World:
    """Read a world file; problems raise ``FormatError``, oddities are logged as warnings."""
    world = world_from_dict(read_json(path), str(path))
    if warn:
        for w in world_warnings(world):
            log.warning("%s: %s", path, w)
    return world


def save_world(world: World, path: str | Path) -> None:
    write_json(path, world_to_dict(world))

