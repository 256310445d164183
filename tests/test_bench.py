"""``sysnav bench``: every budgeted figure of DESIGN.md section 8, for this tree alone and
against another revision benchmarked in turn in one sitting (real processes, a real git
worktree of the other revision)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sysnav
from tests.cli import run_cli

pytestmark = pytest.mark.slow

FIGURES = ("agent_step_ms", "panorama_update_ms", "map_update_ms", "fusion_update_ms",
           "graph_update_ms", "local_planner_ms", "exploration_plan_ms", "panorama_step_ms")


def sysnav_cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, HF_HUB_OFFLINE="1", SYSNAV_VLM_API_KEY="")
    return subprocess.run([sys.executable, "-m", "sysnav.cli.main", *args], capture_output=True,
                          text=True, timeout=900, env=env)


def _worktrees() -> str:
    root = Path(sysnav.__file__).resolve().parents[1]
    return subprocess.run(["git", "-C", str(root), "worktree", "list"], capture_output=True,
                          text=True).stdout


def test_bench_against_a_revision_reports_every_budget_of_the_design_for_both():
    # Ten simulated seconds: in the demo episode early stop sends the robot out of the
    # bathroom at 2 s, towards the next room's entry point, and its first in-room plan
    # comes at the next replan, at 4 s, the very end of the old 4 s run.
    res = sysnav_cli("bench", "--json", "--seconds", "10", "--against", "HEAD",
                     "--rounds", "1")
    assert res.returncode == 0, res.stderr[-2000:]
    cmp = json.loads(res.stdout)
    assert len(cmp["against_commit"]) == 40 and cmp["rounds"] == 1
    for side in ("this", "against"):
        (out,) = cmp["runs"][side]
        for key in FIGURES:
            assert set(out[key]) >= {"mean", "p95"} and out[key]["n"] > 0, (side, key)
        # The budgeted panorama-rate work is part of what a panorama tick costs, not all.
        assert out["panorama_update_ms"]["mean"] < out["panorama_step_ms"]["mean"]
        for key in ("building_step_ratio", "peak_memory_mb", "sim_realtime_factor"):
            assert isinstance(out[key], float) and out[key] > 0, key
    for key, fig in cmp["figures"].items():
        this, other = fig["this"]["mean"], fig["against"]["mean"]
        raw = cmp["runs"]["this"][0][key]
        assert this == (raw["mean"] if isinstance(raw, dict) else raw), key
        assert fig["ratio"] == round(this / other, 3), key
    # Ratios hold on one machine: the machine and numeric libraries are named.
    assert cmp["environment"] == cmp["runs"]["this"][0]["environment"]
    assert cmp["environment"]["cpu"] and cmp["environment"]["packages"]["numpy"]
    assert "sysnav-bench-" not in _worktrees()


def test_bench_refuses_bad_options_in_one_line():
    for args in (("--seconds", "0"), ("--rounds", "0", "--against", "HEAD"),
                 ("--against", "no-such-revision-anywhere")):
        res = run_cli("bench", *args)
        assert res.returncode == 2, (args, res.stderr)
        assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
