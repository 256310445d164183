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
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from sysnav.errors import SysNavInputError
from sysnav.eval.episodes import Episode

REASONERS = ("prior", "vlm", "oracle")
DETECTOR_PRESETS = ("ideal", "realistic", "hard")


@dataclass(frozen=True)
class EvalSettings:
    """Everything besides the episode that decides a result; stored in ``run.json``."""

    agent: str = "sysnav"
    reasoner: str = "prior"
    detector: str = "realistic"
    embodiment: str = "wheeled"
    room_vocabulary: str = "any"
    early_stop: bool = True
    seed: int = 0
    pictures: bool = True
    vlm_base_url: str | None = None
    vlm_model: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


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


def make_reasoner(name: str, vocabulary: str, world, target_ids: list[str],
                  vlm_base_url: str | None = None, vlm_model: str | None = None):
    """The reasoner by name; ``oracle`` reads world truth and exists for ablations only."""
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner

    if name == "oracle":
        from sysnav.eval.oracle import OracleReasoner
        return OracleReasoner(world, target_ids)
    prior = PriorReasoner(shared_encoder(), rooms=vocabulary)
    if name == "vlm":
        from sysnav.reasoning.vlm import VLMConfig, VLMReasoner
        try:
            cfg = VLMConfig.from_env(vlm_base_url, vlm_model)
        except ValueError as exc:
            raise SysNavInputError(str(exc)) from None
        return VLMReasoner(cfg, prior)
    if name != "prior":
        raise SysNavInputError(f"unknown reasoner {name!r}; choose from {', '.join(REASONERS)}")
    return prior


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
        from sysnav.agents.registry import make_agent
        from sysnav.agents.sysnav_agent import AgentConfig
        from sysnav.embodiments import get_embodiment
        from sysnav.eval.runner import run_episode
        from sysnav.reasoning.embedding import shared_encoder
        from sysnav.reasoning.goal import GoalParser
        from sysnav.sim.sim_detector import SimDetector

        scene = _scene(job.world_json)
        body = get_embodiment(st.embodiment)
        goal = GoalParser(shared_encoder()).parse(ep.goal)
        reasoner = make_reasoner(st.reasoner, st.room_vocabulary, scene.world, ep.target_ids,
                                 st.vlm_base_url, st.vlm_model)
        agent = make_agent(st.agent, body, SimDetector(scene.world, scene.mesh, st.detector,
                                                       seed=job.seed), reasoner,
                           AgentConfig(early_stop=st.early_stop, seed=job.seed))
        run = run_episode(scene, ep, goal, agent, body, seed=job.seed)
        result = run.result
        result["category"] = goal.category
        if st.pictures and job.out_dir and not result["success"] and run.sim is not None \
                and hasattr(agent, "builder"):
            result["picture"] = _picture(job, scene.world, run)
    except Exception as exc:  # recorded in the result line; the evaluation goes on
        result = failed_result(job, f"{type(exc).__name__}: {exc}")
    result["index"] = job.index
    result["world"] = ep.world
    result["wall_time_s"] = round(time.perf_counter() - t0, 2)
    return result


def failed_result(job: EvalJob, why: str) -> dict[str, Any]:
    """The result line of an episode that did not run to an end (``stop_reason: error``)."""
    ep = job.episode
    return {"id": ep.id, "agent": job.settings.agent, "goal": ep.goal,
            "difficulty": ep.difficulty, "success": False, "spl": 0.0, "spt": 0.0,
            "time_s": 0.0, "path_length_m": 0.0, "shortest_path_m": None,
            "stop_reason": "error", "reasoner_calls": 0, "reasoner_fallbacks": 0,
            "collisions": 0, "wall_time_s": 0.0, "steps": 0, "error": why,
            "index": job.index, "world": ep.world}


def _picture(job: EvalJob, world, run) -> str:
    """A top-down picture of a failed episode for the report; its path relative to out."""
    import numpy as np

    from sysnav.viz.episode import render_episode

    agent = run.agent
    rel = Path("episodes") / f"{job.episode.id}.png"
    path = Path(job.out_dir) / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    traj = np.asarray(run.sim.trajectory)
    r = run.result
    render_episode(path, world, agent.perception.map, agent.builder.graph, traj[:, 1:3],
                   job.episode.target_ids, f"{job.episode.id}: \"{job.episode.goal}\" - "
                   f"{r['stop_reason']}, {r['time_s']:.0f} s", agent.target)
    return str(rel)
