"""Where the path goes: each result line splits the path and time by phase and times the
target's first view, glimpse and confirmation; ``report.md`` tables them and ``sysnav
compare`` sets agents side by side over the same episodes, the largest losses first."""

from __future__ import annotations

import json

import pytest

from tests.cli import run_cli
from tests.test_eval import lines, short_episodes, sysnav

pytestmark = pytest.mark.slow


def test_path_by_phase_target_timeline_report_and_compare(tmp_path):
    eps = short_episodes(tmp_path, 3, limit=40.0)
    runs = {}
    for agent in ("sysnav", "frontier"):
        out = tmp_path / agent
        res = sysnav("eval", "--episodes", str(eps), "--agent", agent, "--workers", "2",
                     "--out", str(out), "--quiet")
        assert res.returncode == 0, res.stderr[-2000:]
        runs[agent] = out
        rs = lines(out / "results.jsonl")
        for r in rs:
            # The phases split the path the simulator measured and the time it ran.
            assert sum(r["path_by_phase"].values()) == pytest.approx(r["path_length_m"],
                                                                     abs=0.02), r
            assert sum(r["time_by_phase"].values()) == pytest.approx(r["time_s"], abs=0.15), r
            t = r["target"]
            assert t["room"] is not None
            times = [t[k] for k in ("seen_s", "glimpsed_s", "confirmed_s")]
            known = [x for x in times if x is not None]
            assert known == times[:len(known)], "glimpsed only once seen, confirmed once both"
            assert known == sorted(known), t
            if r["success"]:
                assert t["confirmed_s"] is not None and t["confirmed_s"] <= r["time_s"]
        phases = set().union(*(r["path_by_phase"] for r in rs))
        if agent == "frontier":
            assert phases <= {"explore", "approach", "confirm"}, "no rooms to cover or cross"
        else:
            assert phases & {"transit", "coverage"}, phases
        summary = json.loads((out / "summary.json").read_text())
        assert summary["path_by_phase_per_episode"] == pytest.approx(
            {k: sum(r["path_by_phase"].get(k, 0.0) for r in rs) / 3 for k in phases}, abs=1e-3)
        assert summary["target_timeline"]["episodes"] == 3
        lo, hi = summary["SR_ci95"]
        assert lo <= summary["SR"] <= hi and hi - lo > 0.3, "three episodes tell little"
        lo, hi = summary["SPL_ci95"]
        assert lo <= summary["SPL"] <= hi
        assert "## Where the path goes" in (out / "report.md").read_text()

    md = tmp_path / "compare.md"
    res = run_cli("compare", str(runs["sysnav"]), str(runs["frontier"]), "--out", str(md))
    assert res.returncode == 0, res.stderr
    text = md.read_text()
    assert "# sysnav against frontier over 3 shared episodes" in text
    body = text.splitlines()
    head = next(i for i, x in enumerate(body) if x.startswith("| episode |"))
    rows = [x for x in body[head + 2:] if x.startswith("|")]
    losses = [float(x.split(" | ")[6]) for x in rows]
    assert len(losses) == 3 and losses == sorted(losses), "largest loss first"
    # The paired difference is the mean of the per-episode differences, with its interval.
    paired = next(x for x in body if x.startswith("| frontier | ") and " to " in x)
    diff = float(paired.split(" | ")[2].split()[0])
    assert diff == pytest.approx(sum(losses) / 3, abs=1.5e-3)

    for bad, why in ((["compare", str(runs["sysnav"])], "nothing to compare"),
                     (["compare", str(tmp_path / "nope"), str(runs["frontier"])],
                      "no results.jsonl"),
                     (["compare", str(runs["frontier"]), str(runs["frontier"]), "--agent",
                       "sysnav"], "no results of agent")):
        r = run_cli(*bad)
        assert r.returncode == 2 and why in r.stderr and "Traceback" not in r.stderr, r.stderr
