"""Procedural worlds: apartments, houses and corridor buildings, seeded and deterministic.

The room-object rules in ``catalog`` are world knowledge. No agent code may import this package
(the honesty rule); the offline reasoner learns its priors from language, not from these tables.
"""

from sysnav.sim.generator.build import generate_world

__all__ = ["generate_world"]
