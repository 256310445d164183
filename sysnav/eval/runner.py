"""Running one episode: simulator, agent, scorer; the result line of DESIGN.md section 4.

A failure inside the episode is caught and recorded (``stop_reason: error``) so that an
evaluation goes on with the next episode.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass
from typing import Any, Callable

from sysnav.embodiments import Embodiment
from sysnav.eval.episodes import Episode
from sysnav.eval.metrics import spl, spt
from sysnav.eval.scoring import EpisodeScorer
from sysnav.sim.simulator import SimConfig, Simulator, WorldScene
from sysnav.types import Goal, Pose


@dataclass
class EpisodeRun:
    result: dict[str, Any]
    sim: Simulator | None
    agent: Any


def run_episode(scene: WorldScene, episode: Episode, goal: Goal, agent: Any, body: Embodiment,
                sim_config: SimConfig | None = None, seed: int = 0,
                progress: Callable[[float, str], None] | None = None) -> EpisodeRun:
    t0 = time.perf_counter()
    base: dict[str, Any] = {"id": episode.id, "agent": getattr(agent, "name", "agent"),
                            "goal": episode.goal, "difficulty": episode.difficulty,
                            "success": False, "spl": 0.0, "spt": 0.0, "time_s": 0.0,
                            "path_length_m": 0.0, "shortest_path_m": None,
                            "stop_reason": "error", "reasoner_calls": 0,
                            "reasoner_fallbacks": 0, "collisions": 0, "wall_time_s": 0.0,
                            "steps": 0}
    sim = None
    try:
        sim = Simulator(scene, body, sim_config, seed)
        scorer = EpisodeScorer(scene, body, episode.target_ids)
        start = Pose(episode.start[0], episode.start[1], 0.0, episode.start[2])
        shortest = scorer.shortest_path(start)
        obs = sim.reset(start)
        agent.reset(goal)
        reason = "time_limit"
        next_report = 0.0
        while sim.t < episode.time_limit_s:
            cmd = agent.act(obs)
            if cmd.stop:
                reason = agent.summary().get("stop_reason") or "stopped"
                break
            obs = sim.step(cmd)
            if progress is not None and sim.t >= next_report:
                next_report += 10.0
                progress(sim.t, getattr(agent, "status_line", lambda: "")())
        summary = agent.summary()
        success = False
        if reason == "stopped":
            check = scorer.check(sim.true_pose)
            success = check.success
            reason = "success" if success else "wrong_object"
        elif reason == "time_limit" and getattr(getattr(agent, "nav", None), "status",
                                                "") == "stuck":
            reason = "stuck"
        length = sim.path_length
        finite = math.isfinite(shortest)
        base.update({
            "success": bool(success),
            "spl": spl(success, shortest, length) if finite else 0.0,
            "spt": spt(success, sim.t, episode.time_limit_s),
            "time_s": round(sim.t, 2), "path_length_m": round(length, 3),
            "shortest_path_m": round(shortest, 3) if finite else None,
            "stop_reason": reason, "reasoner_calls": summary.get("reasoner_calls", 0),
            "reasoner_fallbacks": summary.get("reasoner_fallbacks", 0),
            "collisions": sim.collisions, "steps": sim.steps})
    except Exception as exc:  # a failed episode is recorded, the evaluation goes on
        base["error"] = f"{type(exc).__name__}: {exc}"
        base["traceback"] = traceback.format_exc(limit=6)
    base["wall_time_s"] = round(time.perf_counter() - t0, 2)
    return EpisodeRun(base, sim, agent)
