"""Shared fixtures: generated worlds are cached per test session, since many tests read them."""

from __future__ import annotations

import functools

import pytest

from sysnav.sim.generator import generate_world
from sysnav.sim.world import World

# The generator's properties are checked over this many seeds: enough for every room type,
# category and layout feature to turn up, few enough for the suite's time (a 60-room building
# takes 8 s to generate here).
N_APARTMENTS = 50
N_BUILDINGS = 5


@functools.lru_cache(maxsize=None)
def cached_world(kind: str, seed: int, rooms: int | None = None) -> World:
    return generate_world(kind, seed, rooms)


@pytest.fixture(scope="session")
def apartments() -> list[World]:
    return [cached_world("apartment", s) for s in range(N_APARTMENTS)]


@pytest.fixture(scope="session")
def buildings() -> list[World]:
    return [cached_world("building", 1000 + s, 20 + (s * 40) // (N_BUILDINGS - 1))
            for s in range(N_BUILDINGS)]


@pytest.fixture(scope="session")
def encoder():
    """The real sentence-embedding model (all-MiniLM-L6-v2), loaded offline once."""
    from sysnav.reasoning.embedding import shared_encoder

    return shared_encoder()
