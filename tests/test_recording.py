"""The rerun recording of the demo, read back with rerun's own reader."""

from __future__ import annotations

import pytest

from sysnav.eval.recording import ENTITIES
from tests.cli import run_cli

pytestmark = pytest.mark.slow


def test_the_demo_recording_holds_every_entity_over_time(tmp_path):
    from rerun.chunk import RrdReader

    rrd = tmp_path / "demo.rrd"
    r = run_cli("demo", "--out", str(tmp_path / "demo"), "--record", str(rrd), "--quiet")
    assert r.returncode == 0, r.stderr
    times: dict[str, set[int]] = {}
    rows: dict[str, int] = {}
    for chunk in RrdReader(rrd).stream():
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if "sim_time" not in batch.schema.names:
            continue
        path = chunk.entity_path.lstrip("/")
        times.setdefault(path, set()).update(batch.column("sim_time").cast("int64").to_pylist())
        rows[path] = rows.get(path, 0) + chunk.num_rows
    for entity in ENTITIES:
        assert len(times.get(entity, ())) >= 2, f"{entity}: {sorted(times.get(entity, ()))}"
    # The robot at every step; the panorama, its detections and the graph at 1 Hz.
    assert rows["world/robot"] >= 8 * rows["camera/panorama"] > 0
    assert max(times["world/robot"]) >= max(times["reasoner"])
