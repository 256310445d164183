"""``compare.md``: agents over the same episodes, side by side, losses first.

An agent's mean SPL hides where it loses: a few episodes where it covers the wrong room for a
minute weigh as much as many small detours. Per agent, the path and time per phase and the
target's time line; per episode, the chosen agent against the best of the others (by mean SPL
over the shared episodes), sorted by the SPL it loses there.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sysnav.errors import SysNavInputError
from sysnav.eval.metrics import aggregate, paired_difference
from sysnav.eval.report import PHASES, phase_table

ROWS = 20


def load_runs(dirs: list[Path]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per agent, its result lines by episode id, from each run folder's ``results.jsonl``
    (later folders win for an agent and episode given twice)."""
    runs: dict[str, dict[str, dict[str, Any]]] = {}
    for d in dirs:
        path = Path(d) / "results.jsonl"
        if not path.is_file():
            raise SysNavInputError(f"{d}: no results.jsonl (not an evaluation's output folder)")
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if not line.strip():
                continue
            try:
                r = json.loads(line)
                runs.setdefault(str(r["agent"]), {})[str(r["id"])] = r
            except (json.JSONDecodeError, KeyError, TypeError) as exc:
                raise SysNavInputError(f"{path}:{n}: not a result line ({exc})") from None
    return runs


def _phases(r: dict[str, Any]) -> str:
    p = r.get("path_by_phase") or {}
    return " / ".join(f"{p.get(k, 0.0):.1f}" for k in PHASES)


def _when(r: dict[str, Any], key: str) -> str:
    v = (r.get("target") or {}).get(key)
    return "-" if v is None else f"{v:.0f}"


def _signed(value: float, ci: tuple[float, float] | None) -> str:
    return f"{value:+.3f}" if ci is None else f"{value:+.3f} ({ci[0]:+.3f} to {ci[1]:+.3f})"


def compare(runs: dict[str, dict[str, dict[str, Any]]], agent: str = "sysnav",
            rows: int = ROWS) -> str:
    """The comparison as markdown: ``agent`` against the best other agent."""
    if agent not in runs:
        raise SysNavInputError(f"no results of agent {agent!r} (have: {', '.join(sorted(runs))})")
    others = [a for a in runs if a != agent]
    if not others:
        raise SysNavInputError(f"only {agent!r} given: nothing to compare it with")
    shared = sorted(set.intersection(*(set(r) for r in runs.values())))
    if not shared:
        raise SysNavInputError("the runs share no episode")
    groups = {a: aggregate([runs[a][i] for i in shared]) for a in sorted(runs)}
    best = max(others, key=lambda a: (groups[a]["SPL"] or 0.0, a))
    lines = [f"# {agent} against {', '.join(others)} over {len(shared)} shared episodes", "",
             "| agent | SR | SPL | path/ep (m) | time/ep (s) | reasoner calls per room |",
             "|---|---|---|---|---|---|"]
    for a, g in groups.items():
        eps = [runs[a][i] for i in shared]
        per_room = g["reasoner_calls_per_room"]
        lines.append(f"| {a} | {g['SR']:.3f} | {g['SPL']:.3f} | "
                     f"{sum(r.get('path_length_m') or 0.0 for r in eps) / len(eps):.1f} | "
                     f"{sum(r.get('time_s') or 0.0 for r in eps) / len(eps):.1f} | "
                     f"{'-' if per_room is None else per_room} |")
    lines += ["", f"## {agent} minus each other agent", "",
              "Mean differences over the shared episodes with 95% bootstrap intervals,"
              " the episodes resampled in pairs: an interval that holds 0 is no difference"
              " these episodes can show.", "",
              "| against | SR difference | SPL difference |", "|---|---|---|"]
    for other in others:
        d = paired_difference([runs[agent][i] for i in shared],
                              [runs[other][i] for i in shared])
        lines.append(f"| {other} | {_signed(d['SR'], d['SR_ci95'])} | "
                     f"{_signed(d['SPL'], d['SPL_ci95'])} |")
    lines += ["", "## Where the path goes", "", *phase_table(groups, "agent"), ""]
    losses = sorted(shared, key=lambda i: (runs[agent][i].get("spl", 0.0) -
                                          runs[best][i].get("spl", 0.0), i))
    lost = [i for i in losses if runs[agent][i].get("spl", 0.0) < runs[best][i].get("spl", 0.0)]
    lines += [f"## {agent} against {best}, episode by episode", "",
              f"{agent} loses SPL in {len(lost)} of {len(shared)} episodes"
              f" (total {sum(runs[best][i]['spl'] - runs[agent][i]['spl'] for i in lost):.2f});"
              f" the {min(rows, len(losses))} largest losses first. Path per phase: "
              + " / ".join(PHASES) + "; target glimpsed (s) by each.", "",
              f"| episode | goal | difficulty | target room | SPL {agent} | SPL {best} | loss | "
              f"path {agent} | path {best} | glimpsed {agent} / {best} | stop {agent} |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for i in losses[:rows]:
        a, b = runs[agent][i], runs[best][i]
        lines.append(f"| {i} | {a.get('goal', '')} | {a.get('difficulty') or '-'} | "
                     f"{(a.get('target') or {}).get('room') or '-'} | {a.get('spl', 0.0):.3f} | "
                     f"{b.get('spl', 0.0):.3f} | {a.get('spl', 0.0) - b.get('spl', 0.0):+.3f} | "
                     f"{_phases(a)} | {_phases(b)} | {_when(a, 'glimpsed_s')} / "
                     f"{_when(b, 'glimpsed_s')} | {a.get('stop_reason', '-')} |")
    return "\n".join(lines) + "\n"
