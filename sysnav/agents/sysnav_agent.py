"""``SysNavAgent``: the three levels assembled (paper Sec. IV), with the mid level plugged in.

Per step: perception updates the map (and, at panorama rate, detections and instances); the
scene graph takes viewpoints at panorama rate and re-segments rooms once a second; then the
handler of the current mode (``Mode``) returns the command and the next mode:

- explore: the mid level (``MidLevel``: rooms for SysNav, frontiers for the baselines)
  hands the next waypoint to the base autonomy; a narrow camera looks round first;
- approach: a candidate the mid level chose is driven to (``TargetApproach``); one with no
  way to it yet is put off and tried again later;
- confirm: close up, the robot holds until the instance is detected again
  (``TargetConfirm``) and stops if it still reads as the goal;
- done: stopped at a target, or nothing is left to explore.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from sysnav.agents.config import SysNavConfig
from sysnav.agents.mid_level import AgentParts, MidLevel
from sysnav.agents.protocol import AgentArtifacts, Mode, Phase, StopReason
from sysnav.control.base_autonomy import BaseAutonomy, NavStatus
from sysnav.control.motion import as_discrete
from sysnav.embodiments import Embodiment
from sysnav.perception.detector import Detector, prompt_list
from sysnav.perception.pipeline import Perception
from sysnav.planning.approach import (Outcome, PlanClock, Step, TargetApproach,
                                      TargetConfirm)
from sysnav.planning.targets import TargetManager
from sysnav.reasoning.protocol import Reasoner
from sysnav.scene.builder import SceneGraphBuilder
from sysnav.scene.graph import ObjectNode
from sysnav.types import Command, Goal, Observation


@dataclass
class LookAround:
    """Turns still to make to show a narrow camera the rest of the way round, and where the
    robot last looked round (a panorama robot sees everything at once: no turns)."""

    pending: int = -1
    at: np.ndarray | None = None


# A mode's handler: the command for this step, or None to hand the same step to the next
# mode at once (a target that vanished mid-approach: explore now).
Handler = Callable[[Observation, np.ndarray], tuple[Command | None, Mode]]


class SysNavAgent:
    def __init__(self, name: str, mid: MidLevel, body: Embodiment, detector: Detector,
                 reasoner: Reasoner, config: SysNavConfig = SysNavConfig(), seed: int = 0
                 ) -> None:
        self.name = name
        self.mid = mid
        self.body = body
        self.detector = detector
        self.reasoner = reasoner
        self.config = config
        self.seed = seed
        self.parts: AgentParts | None = None
        self.mode = Mode.EXPLORE
        self.stop_reason: StopReason | None = None
        self._handlers: dict[Mode, Handler] = {
            Mode.EXPLORE: self._explore, Mode.APPROACH: self._approach,
            Mode.CONFIRM: self._confirm, Mode.DONE: self._done}

    def reset(self, goal: Goal) -> None:
        cfg = self.config
        self.goal = goal
        self.reasoner.reset(goal)
        perception = Perception(self.body, self.detector, [goal.category] + [
            c.value for c in goal.constraints if c.kind == "relation"],
            map_config=cfg.map, fusion_config=cfg.fusion, seed=self.seed,
            aliases={w: goal.category for w in goal.names[1:]})
        self.parts = AgentParts(
            self.body, goal, self.reasoner, cfg, self.seed, perception,
            SceneGraphBuilder(cfg.scene, cfg.exploration.d_cover),
            BaseAutonomy(self.body, cfg.autonomy, cfg.planner, cfg.local_planner),
            TargetManager(self.reasoner, goal))
        self._panoramas = 0
        self._last: tuple[float, Command] | None = None
        self._search(goal)

    def _search(self, goal: Goal) -> None:
        """A search for ``goal`` from the start of the state machine, on the parts as they
        are."""
        cfg = self.config
        self.mid.reset(self.parts)
        self.approach = TargetApproach(self.body, cfg.agent.plan_period,
                                       cfg.agent.approach_patience)
        self.confirm = TargetConfirm(self.body, goal.category, cfg.agent.confirm_views)
        self.mode = Mode.EXPLORE
        self.target: str | None = None
        self.stop_reason = None
        self.look = LookAround()
        self.plan_clock = PlanClock(pace=cfg.agent.pace, max_wait=cfg.agent.pace_wait)
        self._graph_at = -1e9
        self._rooms_at = -1e9
        self._phase: tuple[Phase | None, float, np.ndarray] | None = None
        self._path_by_phase: dict[str, float] = {}
        self._time_by_phase: dict[str, float] = {}

    def artifacts(self) -> AgentArtifacts:
        parts = self.parts
        if parts is None:
            return AgentArtifacts(self.name, self.mode, self.stop_reason, None, None, None,
                                  None, np.zeros((0, 2)), NavStatus.IDLE, [])
        timings = dict(parts.timings)
        timings.update(map=parts.perception.timings.map_ms,
                       fusion=parts.perception.timings.fusion_ms, local=parts.nav.local_ms)
        return AgentArtifacts(
            self.name, self.mode, self.stop_reason, parts.perception.map,
            parts.builder.graph, self.target, self.mid.current_room,
            parts.trajectory.array(), parts.nav.status,
            list(parts.events), self.reasoner.log.calls, self.reasoner.log.fallbacks,
            timings, list(parts.detections),
            None if parts.nav.waypoint is None else np.array(parts.nav.waypoint, dtype=float),
            dict(self.reasoner.log.by_kind()),
            None if parts.nav.path is None else np.array(parts.nav.path, dtype=float),
            {k: round(v, 3) for k, v in self._path_by_phase.items()},
            {k: round(v, 2) for k, v in self._time_by_phase.items()})

    def retarget(self, goal: Goal) -> None:
        """The next goal on the same map and scene graph. Rejections are cleared (they
        answered the last goal); rooms keep their types, and keep their coverage when the
        detector was already looking for every category the new goal names (a covered room
        holds no unseen instance of them), else every room is to be searched again."""
        parts = self.parts
        if parts is None:
            self.reset(goal)
            return
        perception = parts.perception
        wanted = [goal.category] + [c.value for c in goal.constraints if c.kind == "relation"]
        searched = set(perception.prompts)
        perception.aliases.update({w: goal.category for w in goal.names[1:]})
        perception.prompts = prompt_list(perception.prompts + wanted + list(perception.aliases))
        graph = parts.builder.graph
        graph.clear_rejections()
        if not set(wanted) <= searched:
            for rid in graph.rooms:
                graph.set_room_state(rid, "unvisited")
        self.goal = parts.goal = goal
        self.reasoner.reset(goal)
        parts.targets = TargetManager(self.reasoner, goal)
        parts.nav.set_waypoint(None)
        self._search(goal)
        parts.event(self._last[0] if self._last else 0.0, f"new goal: {goal.text}")

    def act(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        here = np.array([obs.pose.x, obs.pose.y])
        self._account(obs.t, here)
        cmd = as_discrete(self._act(obs), self.body)
        self._last = (obs.t, cmd)
        self._phase = (self._phase_now(here), obs.t, here)
        self.parts.timings.setdefault("step", []).append((time.perf_counter() - t0) * 1000)
        return cmd

    def _account(self, t: float, here: np.ndarray) -> None:
        """The move and time since the last step, to the phase that step was in."""
        if self._phase is None or self._phase[0] is None:
            return
        phase, t_last, at = self._phase
        self._path_by_phase[phase] = self._path_by_phase.get(phase, 0.0) + \
            float(np.linalg.norm(here - at))
        self._time_by_phase[phase] = self._time_by_phase.get(phase, 0.0) + (t - t_last)

    def _phase_now(self, here: np.ndarray) -> Phase | None:
        if self.mode is Mode.APPROACH:
            return Phase.APPROACH
        if self.mode is Mode.CONFIRM:
            return Phase.CONFIRM
        if self.mode is Mode.EXPLORE:
            return self.mid.phase(here)
        return None

    def _tried(self, obs: Observation) -> tuple[float, float] | None:
        """The move the last command asked for, as a world heading and a distance (None for
        a discrete body: its forward step, along its yaw)."""
        if self.body.discrete or self._last is None:
            return None
        t, cmd = self._last
        speed = math.hypot(cmd.vx, cmd.vy)
        if speed < 1e-6:
            return None
        return obs.pose.yaw + math.atan2(cmd.vy, cmd.vx), speed * max(obs.t - t, 0.0)

    def _act(self, obs: Observation) -> Command:
        if self.mode is Mode.DONE:
            return Command.halt()
        parts = self.parts
        here = np.array([obs.pose.x, obs.pose.y])
        parts.trajectory.append(obs.pose.x, obs.pose.y)
        upd = parts.perception.update(obs, self._tried(obs))
        self.plan_clock.new_step(heavy=upd.panorama)
        if upd.panorama:
            self._panoramas += 1
            parts.detections = upd.detections
            with parts.timed("panorama"):
                with parts.timed("viewpoint"):
                    parts.builder.maybe_add_viewpoint(obs.pose, parts.perception.panorama,
                                                      parts.perception.map)
                self.mid.on_panorama(obs)
                if self.look.pending < 0:
                    self.look.pending = self._look_around_turns()
        deciding = self.mode in (Mode.APPROACH, Mode.CONFIRM)
        wait = 0.0 if deciding else self.plan_clock.wait()
        if obs.t - self._graph_at >= self.config.agent.graph_period + wait:
            self._update_graph(obs, here)
            self.plan_clock.heavy()
        mode = self.mode
        for _ in range(len(Mode) + 2):
            cmd, mode = self._handlers[mode](obs, here)
            self.mode = mode
            if cmd is not None:
                return cmd
        raise RuntimeError(f"agent modes did not settle on a command (last: {mode})")

    def _update_graph(self, obs: Observation, here: np.ndarray) -> None:
        parts = self.parts
        self._graph_at = obs.t
        new: list[str] = []
        if obs.t - self._rooms_at >= self.config.agent.rooms_period:
            self._rooms_at = obs.t
            with parts.timed("rooms"):
                new = parts.builder.update_rooms(parts.perception.map, obs.t)
        with parts.timed("objects"):
            parts.builder.update_objects(parts.perception.fusion.confirmed())
        if self.mid.on_graph(obs.t, new, here, self.mode is Mode.EXPLORE):
            self.plan_clock.expire()
        approaching = self.mode in (Mode.APPROACH, Mode.CONFIRM)
        if approaching and self.target in parts.builder.graph.objects:
            return
        choice = self.mid.choose_target(obs.t, here)
        if choice is not None:
            node, event = choice
            self.mode, self.target = Mode.APPROACH, node.id
            self.approach.start(obs.t)
            parts.event(obs.t, event)
        elif approaching:
            self.mode, self.target = Mode.EXPLORE, None

    def _look_around_turns(self) -> int:
        """Turns that show a camera narrower than a full turn the rest of the way round (0
        with a panorama): a Habitat agent looks round where it starts and at each coverage
        viewpoint, where a panorama robot sees everything at once."""
        pano = self.parts.perception.panorama
        if pano is None or not pano.partial:
            return 0
        return int(math.ceil((2 * math.pi - pano.fov) / self.body.turn_step))

    def _node(self) -> ObjectNode | None:
        return self.parts.builder.graph.objects.get(self.target or "")

    def _approach(self, obs: Observation, here: np.ndarray) -> tuple[Command | None, Mode]:
        parts = self.parts
        node = self._node()
        if node is None:
            self.target = None
            return None, Mode.EXPLORE
        step = self.approach.step(obs, here, node, parts.builder.graph, parts.perception.map,
                                  parts.nav, parts.perception.scan, self.plan_clock)
        if step.outcome is Outcome.PUT_OFF:
            return self._put_off(obs, node, step.why)
        if step.outcome is Outcome.ARRIVED:
            self.confirm.start(self._panoramas, obs.t)
            return self.confirm.hold(obs.pose, node), Mode.CONFIRM
        return step.command, Mode.APPROACH

    def _confirm(self, obs: Observation, here: np.ndarray) -> tuple[Command | None, Mode]:
        node = self._node()
        if node is None:
            self.target = None
            return None, Mode.EXPLORE
        step: Step = self.confirm.step(obs, node,
                                       self.parts.perception.fusion.instances.get(node.id),
                                       self._panoramas)
        if step.outcome is Outcome.REJECTED:
            return self._reject(obs, node, step.why)
        if step.outcome is Outcome.CONFIRMED:
            self.stop_reason = StopReason.STOPPED
            self.parts.event(obs.t, f"stop at {node.id}")
            return step.command, Mode.DONE
        return step.command, Mode.CONFIRM

    def _done(self, obs: Observation, here: np.ndarray) -> tuple[Command | None, Mode]:
        return Command.halt(), Mode.DONE

    def _put_off(self, obs: Observation, node: ObjectNode, why: str
                 ) -> tuple[Command | None, Mode]:
        """A candidate the robot found no way to, or got stuck on the way to, is tried again
        later (the map will have grown); one that still fails after a few tries is
        rejected."""
        if not self.parts.targets.defer(self.parts.builder.graph, node, obs.t):
            return self._reject(obs, node, why)
        return self._resume_search(obs, f"put off {node.id}: {why}")

    def _reject(self, obs: Observation, node: ObjectNode, why: str
                ) -> tuple[Command | None, Mode]:
        self.parts.targets.reject(self.parts.builder.graph, node)
        return self._resume_search(obs, f"reject {node.id}: {why}")

    def _resume_search(self, obs: Observation, event: str) -> tuple[Command | None, Mode]:
        self.parts.event(obs.t, event)
        self.parts.nav.set_waypoint(None)
        self.target = None
        self.plan_clock.expire()
        return Command(), Mode.EXPLORE

    def _explore(self, obs: Observation, here: np.ndarray) -> tuple[Command | None, Mode]:
        parts = self.parts
        nav, occ, look = parts.nav, parts.perception.map, self.look
        if look.pending > 0:
            look.pending -= 1
            return Command(wz=self.body.max_wz), Mode.EXPLORE
        need_plan = self.plan_clock.due(obs.t, self.config.agent.plan_period) or \
            nav.status is not NavStatus.MOVING
        if not need_plan or occ.grid is None:
            return self._drive(obs), Mode.EXPLORE
        if nav.status is NavStatus.REACHED and nav.waypoint is not None and (
                look.at is None or not np.array_equal(look.at, nav.waypoint)):
            look.at = nav.waypoint
            look.pending = self._look_around_turns()
            if look.pending > 0:
                return None, Mode.EXPLORE
        if nav.status is NavStatus.REACHED and nav.waypoint is not None:
            self.mid.reached(nav.waypoint)
        if nav.status.failed and nav.waypoint is not None:
            self.mid.failed(nav.waypoint)
            parts.event(obs.t, f"viewpoint {np.round(nav.waypoint, 1)} {nav.status}")
        self.plan_clock.planned(obs.t)
        waypoint = self.mid.next_waypoint(obs.t, here)
        if waypoint is None and obs.t < self.config.agent.warmup:
            self.plan_clock.expire()
            return Command(wz=0.5 * self.body.max_wz), Mode.EXPLORE
        if waypoint is None and parts.targets.release(obs.t):
            parts.event(obs.t, "nothing left to explore: retry put-off candidates")
            self._graph_at = -1e9
            return Command(), Mode.EXPLORE
        if waypoint is None and (best := parts.targets.fallback(parts.builder.graph)) \
                is not None:
            parts.event(obs.t, f"nothing left to explore: reconsider {best.id}, the nearest "
                               f"to meeting the goal's constraints")
            self._graph_at = -1e9
            return Command(), Mode.EXPLORE
        if waypoint is None and self._look_around_turns() > 0 and (
                look.at is None or np.linalg.norm(look.at - here) > 0.5):
            # A narrow camera may not have looked behind it here yet: look before giving up.
            look.at = here
            look.pending = self._look_around_turns()
            self.plan_clock.expire()
            return None, Mode.EXPLORE
        if waypoint is None:
            self.stop_reason = StopReason.GAVE_UP
            parts.event(obs.t, "nothing left to explore")
            return Command.halt(), Mode.DONE
        nav.set_waypoint(waypoint)
        return self._drive(obs), Mode.EXPLORE

    def _drive(self, obs: Observation) -> Command:
        parts = self.parts
        return parts.nav.step(obs.pose, parts.perception.map, obs.t, obs.bumped,
                              parts.perception.scan, replan_wait=self.plan_clock.wait())
