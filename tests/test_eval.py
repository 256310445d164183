"""``sysnav eval``: results kept line by line, resume after a SIGKILL, suites, executors,
baselines. Episodes are short (a few simulated seconds) so that the runs are quick; what is
checked is the bookkeeping, not the agent's success."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import sysnav as sysnav_pkg
from sysnav.eval.assemble import EvalSettings
from sysnav.eval.episodes import EpisodeMaker, load_episodes, save_episodes
from sysnav.eval.executors import LocalExecutor
from sysnav.eval.job import EvalJob
from sysnav.eval.results import ResultsLog, read_results
from sysnav.eval.suites import SUITES, materialise
from sysnav.grid import GridSpec
from sysnav.planning.frontiers import frontier_clusters
from sysnav.sim.scoring import FAILURE_KINDS
from sysnav.sim.world_io import save_world
from tests.cli import run_cli
from tests.conftest import cached_world

pytestmark = pytest.mark.slow

VOLATILE = {"wall_time_s", "picture"}


def sysnav(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, HF_HUB_OFFLINE="1", SYSNAV_VLM_API_KEY="")
    return subprocess.run([sys.executable, "-m", "sysnav.cli.main", *args], capture_output=True,
                          text=True, timeout=600, env=env)


def short_episodes(tmp: Path, n: int, limit: float = 8.0) -> Path:
    world = cached_world("apartment", 3, 4)
    save_world(world, tmp / "w.json")
    eps = EpisodeMaker("wheeled").make([("w.json", world)], n, 5, kinds=("plain",))
    for e in eps:
        e.time_limit_s = limit
    save_episodes(eps, tmp / "eps.json")
    return tmp / "eps.json"


def lines(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


def stable(rs: list[dict]) -> dict[str, dict]:
    return {r["id"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in rs}


def test_eval_writes_results_summary_report_and_rejects_bad_input(tmp_path):
    eps = short_episodes(tmp_path, 3)
    out = tmp_path / "out"
    conf = ["--set", "exploration.d_cover=4.0", "--set", "agent.plan_period=1.5"]
    res = sysnav("eval", "--episodes", str(eps), "--workers", "2", "--out", str(out), "--quiet",
                 *conf)
    assert res.returncode == 0, res.stderr[-2000:]
    # run.json holds the whole config tree; the report names what differs from the defaults.
    config = json.loads((out / "run.json").read_text())["settings"]["config"]
    assert config["exploration"]["d_cover"] == 4.0 and config["agent"]["plan_period"] == 1.5
    assert {"scene", "exploration", "room_policy", "map", "fusion", "autonomy", "planner",
            "local_planner", "agent"} <= set(config)
    assert "Config: agent.plan_period=1.5, exploration.d_cover=4.0" in \
        (out / "report.md").read_text()
    rs = lines(out / "results.jsonl")
    assert sorted(r["id"] for r in rs) == sorted(e.id for e in load_episodes(eps))
    for r in rs:
        assert r["agent"] == "sysnav" and r["stop_reason"] != "error", r
        assert {"success", "spl", "spt", "time_s", "path_length_m", "shortest_path_m",
                "reasoner_calls", "reasoner_fallbacks", "collisions", "steps"} <= set(r)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["episodes"] == 3 and summary["complete"] is True
    failed = [r for r in rs if not r["success"]]
    assert all(r["failure"] in FAILURE_KINDS for r in failed), failed
    assert sum(summary["failures"].values()) == len(failed)
    assert set(summary["by_difficulty"]) <= {"easy", "medium", "hard"}
    # Reasoner calls against the rooms each episode's scene graph held at the end.
    assert all(r["rooms_discovered"] >= 1 for r in rs)
    assert summary["rooms_discovered_per_episode"] == pytest.approx(
        sum(r["rooms_discovered"] for r in rs) / 3, abs=1e-4)
    assert summary["reasoner_calls_per_room"] == pytest.approx(
        sum(r["reasoner_calls"] for r in rs) / sum(r["rooms_discovered"] for r in rs), abs=1e-3)
    report = (out / "report.md").read_text()
    assert "calls per room" in report
    assert "## By category" in report and (out / "by_category.png").exists()
    code = json.loads((out / "run.json").read_text())["code"]
    git = ["git", "-C", str(Path(sysnav_pkg.__file__).parent)]
    head = subprocess.run(git + ["rev-parse", "HEAD"], capture_output=True, text=True)
    status = subprocess.run(git + ["status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True)
    in_git = head.returncode == 0
    assert code == {"sysnav": sysnav_pkg.__version__,
                    "git_commit": head.stdout.strip() if in_git else None,
                    "git_dirty": bool(status.stdout.strip()) if in_git else None}

    again = run_cli("eval", "--episodes", str(eps), "--out", str(out), "--quiet")
    assert again.returncode == 2 and "--resume" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1
    assert len(lines(out / "results.jsonl")) == 3
    resumed = sysnav("eval", "--episodes", str(eps), "--out", str(out), "--resume", "--quiet",
                     *conf)
    assert resumed.returncode == 0 and len(lines(out / "results.jsonl")) == 3
    # A run begun by other code and resumed by this one says so, in run.json and to the user.
    run = json.loads((out / "run.json").read_text())
    run["code"] = dict(code, git_commit="0" * 40, git_dirty=False)
    run.pop("resumed_with", None)
    (out / "run.json").write_text(json.dumps(run))
    mixed = sysnav("eval", "--episodes", str(eps), "--out", str(out), "--resume", "--quiet",
                   *conf)
    assert mixed.returncode == 0 and f"begun at commit {'0' * 40}" in mixed.stderr
    after = json.loads((out / "run.json").read_text())
    assert after["code"]["git_commit"] == "0" * 40 and after["resumed_with"] == [code]
    # So does one begun on another machine: the processor and numeric libraries are kept.
    env = after["environment"]
    assert env["packages"]["numpy"] == np.__version__ and env["cpu"]
    after["environment"] = dict(env, cpu="another processor")
    (out / "run.json").write_text(json.dumps(after))
    moved = sysnav("eval", "--episodes", str(eps), "--out", str(out), "--resume", "--quiet",
                   *conf)
    assert moved.returncode == 0 and "another machine" in moved.stderr
    assert json.loads((out / "run.json").read_text())["resumed_in"] == [env]
    other = run_cli("eval", "--episodes", str(eps), "--out", str(out), "--resume",
                    "--agent", "frontier", "--quiet", *conf)
    assert other.returncode == 2 and "settings differ" in other.stderr
    # --rerun takes the episodes, settings and config from run.json.
    again = tmp_path / "again"
    res = sysnav("eval", "--rerun", str(out / "run.json"), "--limit", "1", "--out", str(again),
                 "--quiet")
    assert res.returncode == 0, res.stderr[-2000:]
    assert json.loads((again / "run.json").read_text())["settings"] == \
        json.loads((out / "run.json").read_text())["settings"]
    first = stable(lines(again / "results.jsonl"))
    assert first == {k: v for k, v in stable(rs).items() if k in first} and len(first) == 1
    bad = run_cli("eval", "--rerun", str(eps), "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and "not a sysnav-eval-run/1 file" in bad.stderr
    for bad in (["--suite", "nope"], ["--episodes", str(tmp_path / "missing.json")],
                ["--episodes", str(eps), "--limit", "0"],
                ["--episodes", str(eps), "--executor", "spark"]):
        r = run_cli("eval", *bad, "--out", str(tmp_path / "bad"))
        assert r.returncode == 2 and "Traceback" not in r.stderr, (bad, r.stderr)


def _eval_until(eps: Path, out: Path, lines_written: int) -> subprocess.Popen:
    """``sysnav eval`` on two workers in its own process group, returned once
    ``results.jsonl`` holds ``lines_written`` lines (or the run ended)."""
    env = dict(os.environ, HF_HUB_OFFLINE="1")
    proc = subprocess.Popen([sys.executable, "-m", "sysnav.cli.main", "eval", "--episodes",
                             str(eps), "--workers", "2", "--out", str(out), "--quiet"],
                            env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    results = out / "results.jsonl"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if results.exists() and len(results.read_text().splitlines()) >= lines_written:
            break
        time.sleep(0.1)
    return proc


def test_sigkill_midway_then_resume_loses_and_duplicates_nothing(tmp_path):
    eps = short_episodes(tmp_path, 4, limit=8.0)
    out = tmp_path / "out"
    results = out / "results.jsonl"
    proc = _eval_until(eps, out, 2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()
    before = read_results(results)
    assert 2 <= len(before) < 4, "the kill must land midway"
    res = sysnav("eval", "--episodes", str(eps), "--workers", "2", "--out", str(out),
                 "--resume", "--quiet")
    assert res.returncode == 0, res.stderr[-2000:]
    after = lines(results)
    ids = [r["id"] for r in after]
    assert len(ids) == len(set(ids)) == 4
    assert stable(after)[before[0]["id"]] == stable(before)[before[0]["id"]]

    episodes = load_episodes(eps)
    world = (tmp_path / "w.json").read_text()
    jobs = [EvalJob(i, e, world, EvalSettings(pictures=False)) for i, e in enumerate(episodes)]
    fresh: list[dict] = []
    LocalExecutor(1).run(jobs, fresh.append)
    assert stable(fresh) == stable(after), "one worker and two, killed and resumed, agree"


def test_sigterm_midway_stops_the_workers_and_still_writes_the_summary(tmp_path):
    eps = short_episodes(tmp_path, 4, limit=8.0)
    out = tmp_path / "out"
    results = out / "results.jsonl"
    proc = _eval_until(eps, out, 1)
    # To the parent alone, as a scheduler or `kill` sends it.
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err[-2000:]
    assert "--resume" in err and "Traceback" not in err
    done = lines(results)
    assert 1 <= len(done) < 4, "the signal must land midway"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["complete"] is False and summary["episodes"] == len(done)
    # No worker outlives the run: the whole process group is gone.
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.2)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError("a worker was still running after the eval exited")


def test_results_log_cuts_a_partial_last_line(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text('{"id": "a", "success": true}\n{"id": "b", "succ')
    assert [r["id"] for r in read_results(path)] == ["a"]
    log = ResultsLog(path, resume=True)
    assert log.done == {"a"}
    log.append({"id": "b", "success": False})
    log.append({"id": "b", "success": False})
    log.close()
    assert [r["id"] for r in lines(path)] == ["a", "b"]


def test_ray_executor_gives_the_local_results(tmp_path):
    from sysnav.eval.executors import RayExecutor

    eps = load_episodes(short_episodes(tmp_path, 4, limit=6.0))
    world = (tmp_path / "w.json").read_text()
    jobs = [EvalJob(i, e, world, EvalSettings(pictures=False)) for i, e in enumerate(eps)]
    local: list[dict] = []
    LocalExecutor(2).run(jobs, local.append)
    remote: list[dict] = []
    RayExecutor(2).run(jobs, remote.append)
    assert len(remote) == 4 and stable(remote) == stable(local)


def test_worker_death_is_recorded_and_the_run_goes_on(tmp_path):
    eps = load_episodes(short_episodes(tmp_path, 2, limit=4.0))
    world = (tmp_path / "w.json").read_text()
    st = EvalSettings(pictures=False)
    jobs = [EvalJob(0, eps[0], world, st), EvalJob(1, eps[1], world, st)]
    got: list[dict] = []
    LocalExecutor(1, episode_timeout_s=0.5).run(jobs, got.append)
    assert [r["stop_reason"] for r in got] == ["error", "error"]
    assert all("wall-clock" in r["error"] for r in got)


def test_suites_are_deterministic_and_keep_their_recipe(tmp_path):
    assert {"apartment-6", "house-21", "open-vocab", "constraints", "building"} <= set(SUITES)
    small = replace(SUITES["apartment-6"], name="tiny", worlds=2, episodes=6)
    a = materialise(small, tmp_path / "a")
    b = materialise(small, tmp_path / "b")
    assert a.read_bytes() == b.read_bytes()
    eps = load_episodes(a)
    assert len(eps) == 6 and len({e.id for e in eps}) == 6
    assert {e.extra["category"] for e in eps} <= set(small.categories)
    assert sorted(e.difficulty for e in eps) == ["easy"] * 2 + ["hard"] * 2 + ["medium"] * 2
    for e in eps:
        assert e.world_path(a.parent).exists()
    assert a.parent.name == "tiny-v1"


def test_frontiers_are_ordered_by_path_length_not_straight_line():
    grid = GridSpec(0.0, 0.0, 0.1, 60, 60)
    known = np.zeros(grid.shape, dtype=bool)
    known[5:55, 5:55] = True
    blocked = np.zeros(grid.shape, dtype=bool)
    blocked[5:55, 5:7] = blocked[5:55, 53:55] = blocked[5:7, 5:55] = blocked[53:55, 5:55] = True
    blocked[5:45, 29:31] = True
    blocked[5:9, 40:48] = False
    blocked[53:55, 10:18] = False
    free = known & ~blocked
    robot = np.array([2.5, 1.5])
    fronts = frontier_clusters(grid, free, blocked, known, robot, 0.2)
    assert len(fronts) == 2
    near, far = fronts
    assert near.goal[1] > 4.0 and far.goal[1] < 1.5
    assert np.linalg.norm(far.goal - robot) < np.linalg.norm(near.goal - robot)
    assert near.distance < far.distance
