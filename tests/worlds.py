"""Small hand-made worlds with known geometry, for tests that compare against analytic values."""

from __future__ import annotations

from sysnav.sim.world import Door, Room, Wall, World, WorldObject


def box_room(w: float = 6.0, h: float = 4.0, height: float = 2.6, thickness: float = 0.12,
             objects: list[WorldObject] | None = None) -> World:
    corners = [(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)]
    walls = [Wall(corners[i], corners[(i + 1) % 4], thickness, height) for i in range(4)]
    return World("box", [Room("room_0", "office", corners)], walls, [], objects or [], height)


def l_corridor(thickness: float = 0.12) -> World:
    """Arms 2 m wide: x 0..10 along y 0..2, and y 0..10 along x 8..10; reflex corner (8, 2)."""
    poly = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (8.0, 10.0), (8.0, 2.0), (0.0, 2.0)]
    walls = [Wall(poly[i], poly[(i + 1) % 6], thickness, 2.6) for i in range(6)]
    return World("L", [Room("room_0", "corridor", poly)], walls, [], [], 2.6)


def two_rooms_world(door_width: float = 0.9) -> World:
    """A living room and a bedroom joined by a door, with objects for constraint goals."""
    rooms = [Room("room_0", "living_room", [(0, 0), (5, 0), (5, 5), (0, 5)]),
             Room("room_1", "bedroom", [(5, 0), (10, 0), (10, 5), (5, 5)])]
    t = 0.12
    walls = [Wall((0, 0), (10, 0), t), Wall((10, 0), (10, 5), t), Wall((10, 5), (0, 5), t),
             Wall((0, 5), (0, 0), t), Wall((5, 0), (5, 5), t)]
    doors = [Door((5.0, 2.5), door_width, 2.05, 1.5708, ["room_0", "room_1"])]

    def o(i, cat, c, size, colour, room, support=None):
        z = c[2] if len(c) == 3 else size[2] / 2
        extra = {"support": support} if support else {}
        return WorldObject(f"obj_{i}", cat, (c[0], c[1], z), size, 0.0, colour, {}, room, extra)

    objects = [
        o(0, "chair", (1.0, 1.0), (0.5, 0.5, 0.9), "red", "room_0"),
        o(1, "chair", (3.5, 1.0), (0.5, 0.5, 0.9), "blue", "room_0"),
        o(2, "chair", (8.0, 1.0), (0.5, 0.5, 0.9), "red", "room_1"),
        o(3, "table", (2.0, 4.0), (1.2, 0.8, 0.75), "brown", "room_0"),
        o(4, "cup", (2.0, 4.0, 0.80), (0.08, 0.08, 0.1), "white", "room_0", "obj_3"),
        o(5, "counter", (4.4, 4.0), (0.6, 1.2, 0.9), "gray", "room_0"),
        o(6, "cup", (4.4, 4.0, 0.95), (0.08, 0.08, 0.1), "white", "room_0", "obj_5"),
        o(7, "refrigerator", (9.5, 4.5), (0.8, 0.7, 1.8), "white", "room_1"),
        o(8, "microwave", (9.6, 3.6), (0.5, 0.4, 0.3), "black", "room_1"),
        o(9, "microwave", (1.0, 3.0), (0.5, 0.4, 0.3), "black", "room_0"),
        o(10, "tv_monitor", (9.5, 1.0), (1.0, 0.1, 0.6), "black", "room_1"),
        o(11, "tv_monitor", (0.3, 2.0), (0.1, 1.0, 0.6), "black", "room_0"),
    ]
    return World("two rooms", rooms, walls, doors, objects, 2.6)


def open_plan_home(t: float = 0.12) -> World:
    """A living room with a kitchen open to it (a 2.8 m opening between 1.1 m stubs), a
    1.2 m hallway off it through a 1.0 m opening, and two rooms either side of the hallway
    whose dividing walls line up across it (x = 8)."""
    rooms = [Room("room_0", "living_room", [(0, 0), (5, 0), (5, 5), (0, 5)]),
             Room("room_1", "kitchen", [(0, 5), (5, 5), (5, 8), (0, 8)]),
             Room("room_2", "hallway", [(5, 3), (11, 3), (11, 4.2), (5, 4.2)]),
             Room("room_3", "bedroom", [(5, 0), (8, 0), (8, 3), (5, 3)]),
             Room("room_4", "office", [(8, 0), (11, 0), (11, 3), (8, 3)]),
             Room("room_5", "bedroom", [(5, 4.2), (8, 4.2), (8, 8), (5, 8)]),
             Room("room_6", "bathroom", [(8, 4.2), (11, 4.2), (11, 8), (8, 8)])]
    segments = [((0, 0), (11, 0)), ((11, 0), (11, 8)), ((11, 8), (0, 8)), ((0, 8), (0, 0)),
                ((0, 5), (5, 5)), ((5, 0), (5, 8)), ((5, 3), (11, 3)), ((5, 4.2), (11, 4.2)),
                ((8, 0), (8, 3)), ((8, 4.2), (8, 8))]
    walls = [Wall(a, b, t) for a, b in segments]
    opening = {"kind": "opening"}
    doors = [Door((2.5, 5.0), 2.8, 2.6, 0.0, ["room_0", "room_1"], opening),
             Door((5.0, 3.6), 1.0, 2.6, 1.5708, ["room_0", "room_2"], opening),
             Door((6.5, 3.0), 0.9, 2.05, 0.0, ["room_2", "room_3"]),
             Door((9.5, 3.0), 0.9, 2.05, 0.0, ["room_2", "room_4"]),
             Door((6.5, 4.2), 0.9, 2.05, 0.0, ["room_2", "room_5"]),
             Door((9.5, 4.2), 0.9, 2.05, 0.0, ["room_2", "room_6"])]
    return World("open-plan", rooms, walls, doors, [], 2.6)


def corridor_corner(t: float = 0.15) -> World:
    """Two 2.4 m corridors meeting at a corner, as a ring building's do: the short one's end
    opens onto the long one's side through a 1.8 m opening between 0.3 m stubs."""
    rooms = [Room("room_0", "corridor", [(0, 0), (12, 0), (12, 2.4), (0, 2.4)]),
             Room("room_1", "corridor", [(0, 2.4), (2.4, 2.4), (2.4, 12), (0, 12)])]
    segments = [((0, 0), (12, 0)), ((12, 0), (12, 2.4)), ((12, 2.4), (2.4, 2.4)),
                ((2.4, 2.4), (2.4, 12)), ((2.4, 12), (0, 12)), ((0, 12), (0, 0)),
                ((0, 2.4), (2.4, 2.4))]
    walls = [Wall(a, b, t) for a, b in segments]
    doors = [Door((1.2, 2.4), 1.8, 2.6, 0.0, ["room_0", "room_1"], {"kind": "opening"})]
    return World("corridor-corner", rooms, walls, doors, [], 2.6)
