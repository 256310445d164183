"""The paper's metrics, as Habitat defines them (DESIGN.md section 5)."""

from __future__ import annotations


def spl(success: bool, shortest: float, travelled: float) -> float:
    """Success weighted by path length: S * L / max(L, P)."""
    if not success or not shortest > 0:
        return 0.0
    return float(shortest / max(shortest, travelled))


def spt(success: bool, time_s: float, time_limit_s: float) -> float:
    """Success weighted by time: S * (1 - t / T)."""
    if not success or time_limit_s <= 0:
        return 0.0
    return float(max(0.0, 1.0 - time_s / time_limit_s))
