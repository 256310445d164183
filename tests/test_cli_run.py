"""``sysnav demo`` and ``sysnav run`` as a user runs them, offline."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import pytest

from sysnav.sim.world_io import save_world
from tests.cli import run_cli
from tests.conftest import cached_world

pytestmark = pytest.mark.slow


def sysnav(*args: str, cwd=None) -> subprocess.CompletedProcess:
    env = dict(os.environ, HF_HUB_OFFLINE="1", SYSNAV_VLM_API_KEY="")
    return subprocess.run([sys.executable, "-m", "sysnav.cli.main", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600, env=env)


def test_demo_succeeds_offline_and_writes_four_files(tmp_path):
    out = tmp_path / "demo"
    res = sysnav("demo", "--out", str(out), "--quiet")
    assert res.returncode == 0, res.stderr[-2000:]
    episode = json.loads((out / "episode.json").read_text())
    assert episode["success"] is True and episode["stop_reason"] == "success"
    assert episode["spl"] > 0 and episode["collisions"] == 0
    graph = json.loads((out / "scene_graph.json").read_text())
    assert graph["format"] == "sysnav-scene-graph/1" and graph["rooms"] and graph["objects"]
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    assert len(rows) > 50 and set(rows[0]) == {"t", "x", "y", "yaw"}
    assert (out / "topdown.png").read_bytes()[:4] == b"\x89PNG"


def test_run_with_a_world_file_and_bad_inputs(tmp_path):
    w = tmp_path / "w.json"
    save_world(cached_world("apartment", 11, 7), w)
    res = run_cli("run", "--world", str(w), "--goal", "xkcd qwzt", "--out", str(tmp_path / "r"))
    assert res.returncode == 2 and "goal" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res = run_cli("run", "--world", str(w), "--goal", "bookshelf", "--start", "1,2,x",
                 "--out", str(tmp_path / "r"))
    assert res.returncode == 2
    res = run_cli("run", "--world", str(tmp_path / "missing.json"), "--goal", "chair")
    assert res.returncode == 2 and "no such file" in res.stderr
    res = run_cli("run", "--world", str(w), "--goal", "bookshelf", "--reasoner", "vlm",
                 "--out", str(tmp_path / "r"))
    assert res.returncode == 2 and "base URL" in res.stderr
    res = run_cli("run", "--world", str(w), "--goal", "bookshelf", "--start", "0.0,0.0,0",
                 "--out", str(tmp_path / "r"))
    assert res.returncode == 2 and "does not fit" in res.stderr
    res = run_cli("run", "--world", str(w), "--goal", "bookshelf", "--set", "nope=1",
                 "--out", str(tmp_path / "r"))
    assert res.returncode == 2 and "nope" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    # The agent and any config value are chosen on the command line and recorded.
    res = sysnav("run", "--world", str(w), "--goal", "bookshelf", "--start", "4.35,9.85,1.3",
                 "--time-limit", "60", "--reasoner", "oracle", "--agent", "frontier",
                 "--set", "exploration.d_cover=4.0", "--quiet", "--out", str(tmp_path / "r"))
    assert res.returncode == 0, res.stderr[-2000:]
    episode = json.loads((tmp_path / "r" / "episode.json").read_text())
    assert episode["stop_reason"] in ("success", "wrong_object", "time_limit", "gave_up")
    assert episode["shortest_path_m"] is not None
    assert episode["agent"] == "frontier" and episode["settings"]["agent"] == "frontier"
    assert episode["settings"]["config"]["exploration"]["d_cover"] == 4.0

