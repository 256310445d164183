"""``report.md``: the evaluation as a reader wants it: totals, SR and SPL by difficulty and by
category (tables and bar charts), stop reasons, and pictures of the failed episodes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MAX_PICTURES = 24
MAX_TIMELINES = 10


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def _secs(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f}"


def with_interval(value: float | None, ci: Any) -> str:
    """A figure with its 95% interval, as ``0.900 (0.786-0.957)``."""
    if value is None:
        return "-"
    return f"{value:.3f}" if not ci else f"{value:.3f} ({ci[0]:.3f}-{ci[1]:.3f})"


def _table(groups: dict[str, dict[str, Any]], name: str) -> list[str]:
    lines = [f"| {name} | episodes | SR (95% interval) | SPL (95% interval) | SPT | AT (s) | "
             "reasoner calls/ep | failures |",
             "|---|---|---|---|---|---|---|---|"]
    for k, g in groups.items():
        fails = ", ".join(f"{f} {n}" for f, n in g.get("failures", {}).items()) or "-"
        lines.append(f"| {k} | {g['episodes']} | {with_interval(g['SR'], g.get('SR_ci95'))} | "
                     f"{with_interval(g['SPL'], g.get('SPL_ci95'))} | "
                     f"{_fmt(g['SPT'])} | {_fmt(g['AT'])} | "
                     f"{_fmt(g['reasoner_calls_per_episode'])} | {fails} |")
    return lines


def _reasoner_table(summary: dict[str, Any]) -> list[str]:
    lines = ["| agent | calls/ep | by kind (per episode) | rooms discovered/ep | calls per room | "
             "fallbacks | budget spent (episodes) | tokens in | tokens out | cost | "
             "latency mean (ms) | latency p95 (ms) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for agent, g in summary.get("by_agent", {}).items():
        lat = g.get("reasoner_latency_ms") or {}
        kinds = ", ".join(f"{k} {v}" for k, v in g.get("reasoner_calls_by_kind", {}).items())
        lines.append(f"| {agent} | {_fmt(g['reasoner_calls_per_episode'])} | {kinds or '-'} | "
                     f"{_fmt(g.get('rooms_discovered_per_episode'))} | "
                     f"{_fmt(g.get('reasoner_calls_per_room'))} | {g['reasoner_fallbacks']} | "
                     f"{g.get('reasoner_budget_spent', 0)} | "
                     f"{g.get('reasoner_tokens_in', 0)} | {g.get('reasoner_tokens_out', 0)} | "
                     f"{g.get('reasoner_cost', 0.0):.4f} | {_fmt(lat.get('mean'))} | "
                     f"{_fmt(lat.get('p95'))} |")
    return lines


PHASES = ("transit", "coverage", "explore", "approach", "confirm")


def phase_table(groups: dict[str, dict[str, Any]], name: str) -> list[str]:
    """Per group (agent, suite), the mean path and time per episode in each phase, and the
    target's time line."""
    lines = [f"| {name} | path (m): " + " / ".join(PHASES) + " | time (s): " +
             " / ".join(PHASES) + " | target in view / glimpsed / confirmed (episodes) | "
             "median time (s) |", "|---|---|---|---|---|"]
    for k, g in groups.items():
        path, time = g.get("path_by_phase_per_episode") or {}, \
            g.get("time_by_phase_per_episode") or {}
        tl = g.get("target_timeline") or {}
        lines.append(f"| {k} | " + " / ".join(f"{path.get(p, 0.0):.1f}" for p in PHASES) +
                     " | " + " / ".join(f"{time.get(p, 0.0):.1f}" for p in PHASES) + " | "
                     f"{tl.get('seen', 0)} / {tl.get('glimpsed', 0)} / {tl.get('confirmed', 0)}"
                     f" of {tl.get('episodes', 0)} | "
                     + " / ".join(_secs(tl.get(f"median_{p}_s")) for p in
                                  ("seen", "glimpsed", "confirmed")) + " |")
    return lines


def decision_text(row: dict[str, Any]) -> str:
    """One decision (a transcript line, or ``DecisionRecord.to_dict()``): what was asked and
    what came of it, and a fallback's reason."""
    d = row.get("decision", {})
    kind = row.get("kind", "?")
    if kind == "room_category":
        what = f"room {row.get('question', {}).get('room', {}).get('id', '?')} is a " \
               f"{d.get('type')} ({d.get('confidence', 0):.2f})"
    elif kind == "early_stop":
        q = row.get("question", {})
        what = (f"leave {q.get('current', {}).get('id', '?')} for "
                f"{q.get('new', {}).get('id', '?')}" if d.get("switch") else
                f"stay in {q.get('current', {}).get('id', '?')}")
    elif kind == "room_query":
        what = f"go to {d.get('room_id')}"
    elif kind == "object_attribute":
        what = f"{row.get('question', {}).get('object', '?')} is {d.get('value')}"
    else:
        q = row.get("question", {})
        what = (f"{q.get('a', '?')} {q.get('relation', '?')} {q.get('b', '?')}: "
                f"{'yes' if d.get('holds') else 'no'}")
    extra = f" (fallback: {row.get('error')})" if row.get("fallback") else ""
    return f"{kind:16s} {what}{extra}"


def decision_line(row: dict[str, Any]) -> str:
    """A decision as a time-line entry: when, then ``decision_text``."""
    t = row.get("t")
    when = f"{t:6.1f} s" if isinstance(t, (int, float)) else "     - "
    return f"{when}  {decision_text(row)}"


def reasoner_timeline(path: Path, limit: int = 12) -> list[str]:
    """The first ``limit`` decisions of an episode's transcript as time-line lines, each
    followed by what the robot did next (its events up to the next decision)."""
    from sysnav.reasoning.transcript import read_transcript

    try:
        _, rows = read_transcript(path, events=True)
    except ValueError:
        return []
    decisions = [r for r in rows if "event" not in r]
    events = sorted((r for r in rows if "event" in r), key=lambda r: r.get("t") or 0.0)
    lines = []
    for i, row in enumerate(decisions[:limit]):
        lines.append(decision_line(row))
        until = decisions[i + 1].get("t") if i + 1 < len(decisions) else None
        t = row.get("t") or 0.0
        for ev in events:
            te = ev.get("t") or 0.0
            if te >= t and (until is None or te < until):
                lines.append(f"{te:6.1f} s    -> {ev['event']}")
    if len(decisions) > limit:
        lines.append(f"... and {len(decisions) - limit} more decisions")
    return lines


def _bars(groups: dict[str, dict[str, Any]], path: Path, title: str) -> None:
    names = list(groups)
    fig, ax = plt.subplots(figsize=(max(4.0, 0.45 * len(names) + 2), 3.2), dpi=100)
    x = range(len(names))
    ax.bar([i - 0.2 for i in x], [groups[n]["SR"] or 0 for n in names], 0.4, label="SR")
    ax.bar([i + 0.2 for i in x], [groups[n]["SPL"] or 0 for n in names], 0.4, label="SPL")
    ax.set_xticks(list(x), names, rotation=45 if len(names) > 4 else 0, ha="right"
                  if len(names) > 4 else "center", fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def _config_changes(config: dict[str, Any] | None) -> list[str]:
    from sysnav.agents.config import SysNavConfig

    return SysNavConfig.from_dict(config or {}).changes()


def write_report(out: Path, summary: dict[str, Any], results: list[dict[str, Any]],
                 settings: dict[str, Any], source: str) -> Path:
    out = Path(out)
    _bars(summary["by_difficulty"], out / "by_difficulty.png", "SR and SPL by difficulty")
    _bars(summary["by_category"], out / "by_category.png", "SR and SPL by category")
    lines = [f"# Evaluation: {', '.join(summary['agents'])} on {source}", "",
             "Settings: " + ", ".join(f"{k}={v}" for k, v in settings.items()
                                      if v is not None and not k.startswith("vlm")
                                      and k != "config"), "",
             "Config: " + (", ".join(_config_changes(settings.get("config")))
                           or "the defaults"), "",
             "| episodes | SR | SPL | SPT | AT (s) | reasoner calls/ep | collisions |",
             "|---|---|---|---|---|---|---|",
             f"| {summary['episodes']} | {_fmt(summary['SR'])} | {_fmt(summary['SPL'])} | "
             f"{_fmt(summary['SPT'])} | {_fmt(summary['AT'])} | "
             f"{_fmt(summary['reasoner_calls_per_episode'])} | {summary['collisions']} |", "",
             "Stop reasons: " + ", ".join(f"{k} {v}" for k, v in
                                          summary["stop_reasons"].items()), "",
             "Failure kinds (target never seen by the detector, seen but never confirmed, "
             "confirmed but rejected, accepted but not reached, stopped at a wrong object): "
             + (", ".join(f"{k} {v}" for k, v in summary.get("failures", {}).items())
                or "none"), "",
             "## Where the path goes", "",
             "Per episode: the path and time spent driving to a room to search (transit), "
             "covering the room the robot is in (coverage), exploring frontiers with no room "
             "to cover (explore), approaching a candidate and confirming it; and when a target "
             "was first in view (any pixel of it in a view the detector was given), glimpsed "
             "(reported under the goal's category) and confirmed (an object node of the goal's "
             "category on it).", "",
             *phase_table(summary.get("by_agent", {}), "agent"), "",
             *phase_table(summary["by_difficulty"], "difficulty"), "",
             "## By difficulty", "", *_table(summary["by_difficulty"], "difficulty"), "",
             "![SR and SPL by difficulty](by_difficulty.png)", "",
             "## By category", "", *_table(summary["by_category"], "category"), "",
             "![SR and SPL by category](by_category.png)", "",
             "## By goal kind", "", *_table(summary.get("by_goal_kind", {}), "goal kind"), "",
             "## Reasoner", "",
             "Decisions per episode by kind, fallbacks to the prior, episodes in which a call, "
             "token or cost budget ran out, tokens and cost as the endpoint reported them, and "
             "latency per decision (from the transcripts in `transcripts/`).", "",
             *_reasoner_table(summary), ""]
    timelines = [(r["id"], reasoner_timeline(out / "transcripts" / f"{r['id']}.jsonl"))
                 for r in sorted(results, key=lambda r: r["id"])[:MAX_TIMELINES]]
    timelines = [(i, t) for i, t in timelines if t]
    if timelines:
        lines += [f"### Reasoner time lines (the first {len(timelines)} episodes)", ""]
        for ep_id, tl in timelines:
            lines += [f"`{ep_id}`:", "", "```", *tl, "```", ""]
    failed = sorted((r for r in results if not r.get("success")), key=lambda r: r["id"])
    lines += [f"## Failed episodes ({len(failed)})", "",
              "| id | goal | difficulty | stop reason | failure | time (s) | note |",
              "|---|---|---|---|---|---|---|"]
    for r in failed:
        note = (r.get("error") or "").splitlines()[0][:80] if r.get("error") else ""
        lines.append(f"| {r['id']} | {r.get('goal', '')} | {r.get('difficulty') or '-'} | "
                     f"{r.get('stop_reason')} | {r.get('failure') or '-'} | "
                     f"{_fmt(r.get('time_s'))} | {note} |")
    pictures = [r for r in failed if r.get("picture") and (out / r["picture"]).exists()]
    if pictures:
        lines += ["", f"Pictures of the first {min(len(pictures), MAX_PICTURES)}:", ""]
        lines += [f"![{r['id']}]({r['picture']})" for r in pictures[:MAX_PICTURES]]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
