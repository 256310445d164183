"""``generate_world``: a plan, its structure, then furniture; one seed fixes all three."""

from __future__ import annotations

import numpy as np

from sysnav.sim.generator.furnish import furnish
from sysnav.sim.generator.layout import apartment_plan, building_plan, plan_to_structure
from sysnav.sim.world import World

KINDS = ("apartment", "building")
ROOM_RANGE = {"apartment": (3, 10), "building": (20, 60)}
WALL_HEIGHT = {"apartment": 2.6, "building": 3.0}


def generate_world(kind: str, seed: int, rooms: int | None = None) -> World:
    """A furnished world of ``kind`` with ``rooms`` rooms (drawn from the seed when None)."""
    if kind not in KINDS:
        raise ValueError(f"unknown world kind {kind!r}; choose one of {', '.join(KINDS)}")
    lo, hi = ROOM_RANGE[kind]
    rng = np.random.default_rng(seed)
    n = int(rng.integers(lo, hi + 1)) if rooms is None else int(rooms)
    if not lo <= n <= hi:
        raise ValueError(f"{kind} worlds have {lo} to {hi} rooms, not {n}")
    plan = apartment_plan(rng, n) if kind == "apartment" else building_plan(rng, n)
    height = WALL_HEIGHT[kind]
    room_list, walls, doors = plan_to_structure(plan, rng, height)
    world = World(name=f"{kind}-{n}-seed{seed}", rooms=room_list, walls=walls, doors=doors,
                  objects=[], wall_height=height,
                  source=f"sysnav procedural generator, kind={kind}, seed={seed}, rooms={n}")
    furnish(world, rng, kind, wall_clear=plan.exterior_thickness / 2 + 0.02)
    return world
