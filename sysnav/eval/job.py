"""One evaluation episode as a self-contained job, and the function a worker runs on it.

A job carries the world document itself (not a path), so any worker, a local process or a
Ray node on another machine, runs it the same way. Per-process caches keep the language
model and the last few world scenes across episodes; nothing else carries over, and the seed
is the evaluation seed plus the episode's index in its file, so results do not depend on
which worker runs an episode or in what order.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sysnav.eval.assemble import EvalSettings
from sysnav.eval.episodes import Episode
from sysnav.eval.runner import EpisodeResult


@dataclass(frozen=True)
class EvalJob:
    index: int
    episode: Episode
    world_json: str
    settings: EvalSettings
    out_dir: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def seed(self) -> int:
        return self.settings.seed + self.index


_SCENES: OrderedDict[str, Any] = OrderedDict()


def _scene(world_json: str):
    """The world and its scene, cached by content (an evaluation reuses few worlds)."""
    from sysnav.sim.simulator import WorldScene
    from sysnav.sim.world_io import world_from_dict

    key = hashlib.sha1(world_json.encode()).hexdigest()
    if key not in _SCENES:
        world = world_from_dict(json.loads(world_json))
        _SCENES[key] = WorldScene(world)
        while len(_SCENES) > 3:
            _SCENES.popitem(last=False)
    _SCENES.move_to_end(key)
    return _SCENES[key]


def run_job(job: EvalJob) -> dict[str, Any]:
    """Run one episode and return its result line; never raises for a bad episode."""
    t0 = time.perf_counter()
    ep, st = job.episode, job.settings
    try:
        from sysnav.eval.assemble import assemble
        from sysnav.eval.runner import goal_kind, run_episode

        parts = assemble(_scene(job.world_json), ep, st, job.seed)
        transcript = (Path(job.out_dir) / "transcripts" / f"{ep.id}.jsonl"
                      if job.out_dir else None)
        record = (Path(job.out_dir) / "recordings" / f"{ep.id}.rrd"
                  if job.out_dir and job.extra.get("record") else None)
        run = run_episode(parts, ep, seed=job.seed, transcript=transcript, record=record)
        result = run.result
        if job.extra.get("eval_budget_spent"):
            result.reasoner_budget_spent = {"t": 0.0, "kind": None,
                                            "reason": job.extra["eval_budget_spent"]}
        result.category = parts.goal.category
        result.goal_kind = goal_kind(parts.goal)
        if st.pictures and job.out_dir and not result.success and run.sim is not None:
            result.picture = _picture(job, parts.scene.world, run)
    except Exception as exc:  # recorded in the result line; the evaluation goes on
        result = EpisodeResult.failed(ep, st.agent, f"{type(exc).__name__}: {exc}")
    result.index = job.index
    result.world = ep.world
    result.wall_time_s = round(time.perf_counter() - t0, 2)
    return result.to_dict()


def failed_result(job: EvalJob, why: str) -> dict[str, Any]:
    """The result line of an episode that did not run to an end (``stop_reason: error``)."""
    result = EpisodeResult.failed(job.episode, job.settings.agent, why)
    result.index, result.world = job.index, job.episode.world
    return result.to_dict()


def _picture(job: EvalJob, world, run) -> str | None:
    """A top-down picture of a failed episode for the report; its path relative to out."""
    import numpy as np

    from sysnav.viz.episode import render_episode

    art = run.agent.artifacts()
    if art.map is None or art.scene_graph is None:
        return None
    rel = Path("episodes") / f"{job.episode.id}.png"
    path = Path(job.out_dir) / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    traj = np.asarray(run.sim.trajectory)
    r = run.result
    render_episode(path, world, art.map, art.scene_graph, traj[:, 1:3],
                   job.episode.target_ids, f"{job.episode.id}: \"{job.episode.goal}\" - "
                   f"{r.stop_reason}, {r.time_s:.0f} s", art.target)
    return str(rel)
