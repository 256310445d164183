"""Running one episode: simulator, agent, scorer; the result line of DESIGN.md section 4.

The agent is driven through ``reset``/``act`` alone and read through ``artifacts()``. A
failure inside the episode is caught and recorded (``stop_reason: error``) so that an
evaluation goes on with the next episode.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable

from sysnav.agents.protocol import Agent, AgentArtifacts, StopReason
from sysnav.control.base_autonomy import NavStatus
from sysnav.eval.assemble import Assembled
from sysnav.eval.episodes import Episode
from sysnav.eval.metrics import spl, spt
from sysnav.eval.timeline import TargetTimeline
from sysnav.reasoning.transcript import TranscriptWriter
from sysnav.sim.scoring import BeliefObject, EpisodeScorer, failure_kind
from sysnav.sim.simulator import SimConfig, Simulator
from sysnav.types import Goal, Pose

OPTIONAL = ("failure", "error", "traceback", "category", "goal_kind", "picture", "index",
            "world", "reasoner_budget_spent", "path_by_phase", "time_by_phase", "target")


@dataclass
class EpisodeResult:
    """One result line (DESIGN.md section 4); the optional fields are left out when unset."""

    id: str
    agent: str
    goal: str
    difficulty: str | None
    success: bool = False
    spl: float = 0.0
    spt: float = 0.0
    time_s: float = 0.0
    path_length_m: float = 0.0
    shortest_path_m: float | None = None
    stop_reason: str = "error"
    reasoner_calls: int = 0
    reasoner_fallbacks: int = 0
    reasoner_calls_by_kind: dict[str, int] = field(default_factory=dict)
    rooms_discovered: int | None = None
    reasoner_tokens_in: int = 0
    reasoner_tokens_out: int = 0
    reasoner_cost: float = 0.0
    reasoner_budget_spent: dict[str, Any] | None = None
    collisions: int = 0
    wall_time_s: float = 0.0
    steps: int = 0
    first_contact: dict[str, float] | None = None
    # Path (m) and time (s) per ``agents.protocol.Phase``, and the target's room and when
    # it was first in view, glimpsed and confirmed (``eval.timeline``).
    path_by_phase: dict[str, float] | None = None
    time_by_phase: dict[str, float] | None = None
    target: dict[str, Any] | None = None
    failure: str | None = None
    error: str | None = None
    traceback: str | None = None
    category: str | None = None
    goal_kind: str | None = None
    picture: str | None = None
    index: int | None = None
    world: str | None = None

    @staticmethod
    def failed(episode: Episode, agent: str, why: str) -> "EpisodeResult":
        """An episode that did not run to an end."""
        return EpisodeResult(episode.id, agent, episode.goal, episode.difficulty,
                             failure="error", error=why)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name not in OPTIONAL or getattr(self, f.name) is not None}


def _failure(parts: Assembled, episode: Episode, art: AgentArtifacts, reason: str
             ) -> str | None:
    """The failure kind (``sim.scoring.failure_kind``), when the detector keeps a record of
    what it reported (the simulated one does; a real detector has no truth to keep)."""
    reported = getattr(parts.detector, "reported", None)
    if reported is None:
        return None
    graph = art.scene_graph
    believed = [BeliefObject(o.category, o.center, o.rejected)
                for o in (graph.objects.values() if graph is not None else ())]
    return failure_kind(parts.scene.world.object_by_id(), episode.target_ids,
                        parts.goal.category, reported, believed, reason)


def goal_kind(goal: Goal) -> str:
    """``plain``, or the goal's constraint kinds (``attribute``, ``relation``, ``room``)."""
    return "+".join(sorted({c.kind for c in goal.constraints})) or "plain"


@dataclass
class EpisodeRun:
    result: EpisodeResult
    sim: Simulator | None
    agent: Agent


def run_episode(parts: Assembled, episode: Episode, sim_config: SimConfig | None = None,
                seed: int = 0, progress: Callable[[float, AgentArtifacts], None] | None = None,
                transcript: Path | None = None, record: Path | None = None) -> EpisodeRun:
    """Run the episode to its end; with ``transcript``, every reasoner decision is written
    there as it is made (``sysnav.reasoning.transcript``); with ``record``, a rerun
    recording of the episode (``sysnav.eval.recording``)."""
    t0 = time.perf_counter()
    agent = parts.agent
    res = EpisodeResult(episode.id, agent.name, episode.goal, episode.difficulty)
    sim = None
    log = parts.reasoner.log
    writer = recorder = None
    try:
        if record is not None:
            from sysnav.eval.recording import EpisodeRecorder
            recorder = EpisodeRecorder(record, episode.id)
        if transcript is not None:
            writer = TranscriptWriter(transcript, {
                "episode": episode.id, "goal": episode.goal, "agent": agent.name,
                "reasoner": parts.reasoner.name, "world": episode.world})
            log.sink = writer
        sim = Simulator(parts.scene, parts.body, sim_config or parts.sim_config, seed)
        scorer = EpisodeScorer(parts.scene, parts.body, episode.target_ids)
        timeline = TargetTimeline(parts.scene.world, parts.detector, episode.target_ids,
                                  parts.goal.category)
        start = Pose(episode.start[0], episode.start[1], 0.0, episode.start[2])
        shortest = scorer.shortest_path(start)
        obs = sim.reset(start)
        log.t = obs.t
        agent.reset(parts.goal)
        reason = "time_limit"
        next_report = 0.0
        while sim.t < episode.time_limit_s:
            log.t = obs.t
            cmd = agent.act(obs)
            timeline.step(obs.t, agent)
            if recorder is not None:
                recorder.step(obs, agent.artifacts(), log.records)
            if cmd.stop:
                reason = str(agent.artifacts().stop_reason or StopReason.STOPPED)
                break
            obs = sim.step(cmd)
            if progress is not None and sim.t >= next_report:
                next_report += 10.0
                progress(sim.t, agent.artifacts())
        art = agent.artifacts()
        if writer is not None:
            for t, text in art.events:
                writer.event(t, text)
        success = False
        if reason == StopReason.STOPPED:
            success = scorer.check(sim.true_pose).success
            reason = "success" if success else "wrong_object"
        elif reason == "time_limit" and art.nav_status is NavStatus.STUCK:
            reason = "stuck"
        length = sim.path_length
        finite = math.isfinite(shortest)
        res.success = bool(success)
        res.spl = spl(success, shortest, length) if finite else 0.0
        res.spt = spt(success, sim.t, episode.time_limit_s)
        res.time_s = round(sim.t, 2)
        res.path_length_m = round(length, 3)
        res.shortest_path_m = round(shortest, 3) if finite else None
        res.stop_reason = reason
        res.reasoner_calls = art.reasoner_calls
        res.reasoner_fallbacks = art.reasoner_fallbacks
        res.reasoner_calls_by_kind = dict(sorted(log.by_kind().items()))
        if art.scene_graph is not None:
            res.rooms_discovered = len(art.scene_graph.rooms)
        res.reasoner_tokens_in, res.reasoner_tokens_out = log.tokens()
        res.reasoner_cost = round(log.cost, 6)
        spent = next((r for r in log.records if r.budget), None)
        if spent is not None:
            res.reasoner_budget_spent = {"t": spent.t, "kind": spent.kind,
                                         "reason": spent.error}
        res.collisions = sim.collisions
        res.first_contact = sim.first_contact
        res.path_by_phase = dict(sorted(art.path_by_phase.items()))
        res.time_by_phase = dict(sorted(art.time_by_phase.items()))
        res.target = timeline.as_dict(episode.start[:2]) or None
        res.steps = sim.steps
        if not success:
            res.failure = _failure(parts, episode, art, reason)
    except Exception as exc:  # a failed episode is recorded, the evaluation goes on
        res.error = f"{type(exc).__name__}: {exc}"
        res.traceback = traceback.format_exc(limit=6)
        res.failure = "error"
    finally:
        log.sink = None
        if writer is not None:
            writer.close()
        if recorder is not None:
            recorder.close()
    res.wall_time_s = round(time.perf_counter() - t0, 2)
    return EpisodeRun(res, sim, agent)
