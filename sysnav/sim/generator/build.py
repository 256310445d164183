"""``generate_world``: a plan, its structure, then furniture; one seed fixes all three."""

from __future__ import annotations

import numpy as np

from sysnav.sim.generator.furnish import furnish
from sysnav.sim.generator.layout import (apartment_plan, building_plan, plan_to_structure,
                                         realistic_apartment_plan)
from sysnav.sim.world import World

KINDS = ("apartment", "building")
STYLES = ("procedural", "realistic")
REALISTIC_RANGE = (5, 10)
ROOM_RANGE = {"apartment": (3, 10), "building": (20, 60)}
WALL_HEIGHT = {"apartment": 2.6, "building": 3.0}


def generate_world(kind: str, seed: int, rooms: int | None = None, style: str = "procedural"
                   ) -> World:
    """A furnished world of ``kind`` with ``rooms`` rooms (drawn from the seed when None).

    ``style`` ``realistic`` (apartments only) draws a flat as real floor plans are drawn, a
    hallway with its doors and an open kitchen, and furnishes it as real homes are, large
    pieces against the walls covering a quarter to two fifths of the floor."""
    if kind not in KINDS:
        raise ValueError(f"unknown world kind {kind!r}; choose one of {', '.join(KINDS)}")
    if style not in STYLES:
        raise ValueError(f"unknown style {style!r}; choose one of {', '.join(STYLES)}")
    if style == "realistic" and kind != "apartment":
        raise ValueError("the realistic style draws apartments only")
    lo, hi = REALISTIC_RANGE if style == "realistic" else ROOM_RANGE[kind]
    rng = np.random.default_rng(seed)
    n = int(rng.integers(lo, hi + 1)) if rooms is None else int(rooms)
    if not lo <= n <= hi:
        raise ValueError(f"{style} {kind} worlds have {lo} to {hi} rooms, not {n}")
    if style == "realistic":
        plan = realistic_apartment_plan(rng, n)
    else:
        plan = apartment_plan(rng, n) if kind == "apartment" else building_plan(rng, n)
    height = WALL_HEIGHT[kind]
    room_list, walls, doors = plan_to_structure(plan, rng, height)
    name = f"{kind}-{n}-seed{seed}" if style == "procedural" else f"{style}-{kind}-{n}-seed{seed}"
    world = World(name=name, rooms=room_list, walls=walls, doors=doors, objects=[],
                  wall_height=height,
                  source=f"sysnav procedural generator, kind={kind}, seed={seed}, rooms={n}"
                  + ("" if style == "procedural" else f", style={style}"))
    furnish(world, rng, kind, wall_clear=plan.exterior_thickness / 2 + 0.02, style=style)
    return world
