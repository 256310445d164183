"""The paper's metrics, as Habitat defines them (DESIGN.md section 5)."""

from __future__ import annotations

from typing import Any

import numpy as np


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


# Bootstrap resamples for the intervals, drawn from a fixed seed: a summary is a pure
# function of its result lines.
RESAMPLES = 2000
BOOTSTRAP_SEED = 0


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float] | None:
    """The 95% Wilson score interval of a success rate: with 50 episodes, SR 0.90 is
    anywhere from 0.79 to 0.96, so two suites' rows a few episodes apart say little."""
    if n <= 0:
        return None
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return round(float(max(0.0, centre - half)), 4), round(float(min(1.0, centre + half)), 4)


def bootstrap_mean(values: np.ndarray, resamples: int = RESAMPLES,
                   seed: int = BOOTSTRAP_SEED) -> tuple[float, float] | None:
    """The 95% percentile-bootstrap interval of a mean over episodes (SPL is far from
    normal: a mass at 0 for the failures and a spread up to 1). None for fewer than two
    values, of which resampling can say nothing."""
    xs = np.asarray(values, dtype=float)
    if len(xs) < 2:
        return None
    rng = np.random.default_rng(seed)
    means = xs[rng.integers(0, len(xs), size=(resamples, len(xs)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return round(float(lo), 4), round(float(hi), 4)


def paired_difference(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> dict[str, Any]:
    """Agent ``a`` minus agent ``b`` over the same episodes, in the same order: the mean
    SR and SPL differences with 95% bootstrap intervals over the episodes, resampled in
    pairs (the episodes' own difficulty shared by both agents then cancels out)."""
    if len(a) != len(b):
        raise ValueError("paired results must be over the same episodes")
    sr = np.array([float(bool(x.get("success"))) - float(bool(y.get("success")))
                   for x, y in zip(a, b)])
    sp = np.array([float(x.get("spl") or 0.0) - float(y.get("spl") or 0.0)
                   for x, y in zip(a, b)])
    if not len(a):
        return {"episodes": 0, "SR": None, "SR_ci95": None, "SPL": None, "SPL_ci95": None}
    return {"episodes": len(a), "SR": round(float(sr.mean()), 4), "SR_ci95": bootstrap_mean(sr),
            "SPL": round(float(sp.mean()), 4), "SPL_ci95": bootstrap_mean(sp)}


def phase_means(results: list[dict[str, Any]], key: str) -> dict[str, float]:
    """Per phase, the mean over the episodes that report ``key`` (``path_by_phase`` or
    ``time_by_phase``), an episode without a phase counting 0 there."""
    rows = [r[key] for r in results if r.get(key) is not None]
    phases = sorted({k for row in rows for k in row})
    return {k: round(sum(float(row.get(k, 0.0)) for row in rows) / len(rows), 3)
            for k in phases} if rows else {}


def timeline(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Of the episodes with a target: in how many it was in view, glimpsed and confirmed,
    and the median time of each."""
    rows = [r["target"] for r in results if r.get("target")]
    out: dict[str, Any] = {"episodes": len(rows)}
    for k in ("seen_s", "glimpsed_s", "confirmed_s"):
        ts = [row[k] for row in rows if row.get(k) is not None]
        out[k[:-2]] = len(ts)
        out[f"median_{k}"] = round(float(np.median(ts)), 1) if ts else None
    return out


def aggregate(results: list[dict[str, Any]]) -> dict[str, Any]:
    """SR, SPL, SPT, AT and the counts over a set of result lines."""
    n = len(results)
    ok = [r for r in results if r.get("success")]
    stops: dict[str, int] = {}
    failures: dict[str, int] = {}
    for r in results:
        stops[r.get("stop_reason", "error")] = stops.get(r.get("stop_reason", "error"), 0) + 1
        if not r.get("success"):
            kind = r.get("failure") or "unknown"
            failures[kind] = failures.get(kind, 0) + 1

    def mean(key: str, rs: list[dict[str, Any]]) -> float | None:
        return round(sum(float(r.get(key) or 0.0) for r in rs) / len(rs), 4) if rs else None

    # Reasoner calls against the rooms the agent's scene graph held at the end (the paper
    # asks the reasoner at room level), over the episodes whose agent keeps rooms.
    graphs = [r for r in results if r.get("rooms_discovered") is not None]
    rooms = sum(int(r["rooms_discovered"]) for r in graphs)
    kinds: dict[str, int] = {}
    for r in results:
        for k, v in (r.get("reasoner_calls_by_kind") or {}).items():
            kinds[k] = kinds.get(k, 0) + int(v)
    return {"episodes": n, "successes": len(ok),
            "SR": round(len(ok) / n, 4) if n else None, "SR_ci95": wilson(len(ok), n),
            "SPL": mean("spl", results),
            "SPL_ci95": bootstrap_mean([float(r.get("spl") or 0.0) for r in results]),
            "SPT": mean("spt", results), "AT": mean("time_s", ok),
            "reasoner_calls_per_episode": mean("reasoner_calls", results),
            "reasoner_fallbacks": sum(int(r.get("reasoner_fallbacks") or 0) for r in results),
            "reasoner_calls_by_kind": {k: round(v / n, 2) for k, v in sorted(kinds.items())}
            if n else {},
            "rooms_discovered_per_episode": mean("rooms_discovered", graphs),
            "reasoner_calls_per_room": round(
                sum(int(r.get("reasoner_calls") or 0) for r in graphs) / rooms, 3)
            if rooms else None,
            "reasoner_tokens_in": sum(int(r.get("reasoner_tokens_in") or 0) for r in results),
            "reasoner_tokens_out": sum(int(r.get("reasoner_tokens_out") or 0) for r in results),
            "reasoner_cost": round(sum(float(r.get("reasoner_cost") or 0.0) for r in results), 6),
            "reasoner_budget_spent": sum(1 for r in results if r.get("reasoner_budget_spent")),
            "collisions": sum(int(r.get("collisions") or 0) for r in results),
            "path_by_phase_per_episode": phase_means(results, "path_by_phase"),
            "time_by_phase_per_episode": phase_means(results, "time_by_phase"),
            "target_timeline": timeline(results),
            "stop_reasons": dict(sorted(stops.items())),
            "failures": dict(sorted(failures.items()))}


def summarise(results: list[dict[str, Any]]) -> dict[str, Any]:
    """``summary.json``: the totals, and the same by difficulty, by category and by goal
    kind (plain, or the constraint kinds)."""
    def by(key: str) -> dict[str, Any]:
        groups: dict[str, list[dict[str, Any]]] = {}
        for r in results:
            groups.setdefault(str(r.get(key) or "unknown"), []).append(r)
        return {k: aggregate(v) for k, v in sorted(groups.items())}

    agents = sorted({str(r.get("agent")) for r in results})
    return {"format": "sysnav-summary/1", "agents": agents, **aggregate(results),
            "by_agent": by("agent"), "by_difficulty": by("difficulty"),
            "by_category": by("category"), "by_goal_kind": by("goal_kind")}


def latency_summary(latencies_ms: list[float]) -> dict[str, float | int | None]:
    """Mean and 95th percentile of wall-clock latencies (the reasoner's decisions, read from
    the transcripts and kept out of the result lines; the ROS 2 navigator's steps)."""
    if not latencies_ms:
        return {"mean": None, "p95": None, "n": 0}
    xs = np.asarray(latencies_ms, dtype=float)
    return {"mean": round(float(xs.mean()), 2), "p95": round(float(np.percentile(xs, 95)), 2),
            "n": int(len(xs))}
