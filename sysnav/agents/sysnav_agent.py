"""``SysNavAgent``: the three levels assembled (paper Sec. IV).

Per step: perception updates the map (and, at panorama rate, detections and instances); the
scene graph takes viewpoints at panorama rate and re-segments rooms once a second; a candidate
target, once its constraints hold, is approached and the agent stops within reach; otherwise
the room policy decides which room to explore (early stop, room query) and the in-room
explorer hands the next coverage viewpoint to the base autonomy.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from sysnav.control.base_autonomy import BaseAutonomy
from sysnav.embodiments import Embodiment
from sysnav.perception.detector import Detector
from sysnav.perception.pipeline import Perception
from sysnav.planning.exploration import ExplorerConfig, InRoomExplorer
from sysnav.planning.room_policy import RoomPolicy, RoomPolicyConfig, room_info
from sysnav.planning.targets import (APPROACH_TOLERANCE, TargetManager, approach_pose,
                                     closer_pose)
from sysnav.reasoning.goal import GoalParser
from sysnav.reasoning.protocol import Reasoner
from sysnav.scene.builder import SceneGraphBuilder, coverage_mask, realign
from sysnav.types import Command, Goal, Observation


@dataclass(frozen=True)
class AgentConfig:
    early_stop: bool = True
    graph_period: float = 1.0
    rooms_period: float = 1.0
    plan_period: float = 2.0
    d_cover: float = 3.0
    warmup: float = 3.0
    seed: int = 0


@dataclass
class AgentLog:
    events: list[tuple[float, str]] = field(default_factory=list)
    step_ms: list[float] = field(default_factory=list)
    panorama_ms: list[float] = field(default_factory=list)


class SysNavAgent:
    name = "sysnav"

    def __init__(self, body: Embodiment, detector: Detector, reasoner: Reasoner,
                 config: AgentConfig = AgentConfig(), parser: GoalParser | None = None) -> None:
        self.body = body
        self.detector = detector
        self.reasoner = reasoner
        self.config = config
        self.parser = parser
        self.log = AgentLog()

    def reset(self, goal: Goal) -> None:
        cfg = self.config
        self.goal = goal
        self.reasoner.reset(goal)
        self.perception = Perception(self.body, self.detector, [goal.category] + [
            c.value for c in goal.constraints if c.kind == "relation"], seed=cfg.seed)
        self.builder = SceneGraphBuilder()
        self.nav = BaseAutonomy(self.body)
        self.explorer = InRoomExplorer(self.body.radius, ExplorerConfig(d_cover=cfg.d_cover),
                                       np.random.default_rng(cfg.seed))
        self.policy = RoomPolicy(self.reasoner, goal, RoomPolicyConfig(early_stop=cfg.early_stop))
        self.targets = TargetManager(self.reasoner, goal)
        self.mode = "explore"
        self.target: str | None = None
        self._approach_goal: np.ndarray | None = None
        self._approach_final = True
        self.stop_reason: str | None = None
        self.seen = np.zeros(0, dtype=np.int64)
        self._seen_grid = None
        self._graph_at = -1e9
        self._rooms_at = -1e9
        self._plan_at = -1e9
        self._typed: dict[str, int] = {}
        self.trajectory: list[tuple[float, float]] = []
        self.log = AgentLog()

    def _event(self, t: float, text: str) -> None:
        self.log.events.append((round(t, 1), text))

    def _update_seen(self, obs: Observation) -> None:
        occ = self.perception.map
        if self._seen_grid is not None and occ.grid != self._seen_grid:
            self.seen = realign(self.seen, self._seen_grid, occ.grid)
        self._seen_grid = occ.grid
        cov = coverage_mask(occ, (obs.pose.x, obs.pose.y), self.config.d_cover, 180)
        self.seen = np.union1d(self.seen, cov)

    def _type_rooms(self) -> None:
        g = self.builder.graph
        for room in g.rooms.values():
            n = len(g.objects_in(room.id))
            if n == 0 or self._typed.get(room.id) == n:
                continue
            self._typed[room.id] = n
            info = room_info(g, room, np.zeros(2))
            ans = self.reasoner.room_category(info)
            room.type, room.type_confidence = ans.type, ans.confidence

    def act(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        cmd = self._act(obs)
        self.log.step_ms.append((time.perf_counter() - t0) * 1000)
        return cmd

    def _act(self, obs: Observation) -> Command:
        if self.stop_reason is not None:
            return Command.halt()
        here = np.array([obs.pose.x, obs.pose.y])
        self.trajectory.append((obs.pose.x, obs.pose.y))
        upd = self.perception.update(obs)
        occ = self.perception.map
        if upd.panorama:
            tp = time.perf_counter()
            self.builder.maybe_add_viewpoint(obs.pose, obs.panorama, occ)
            self._update_seen(obs)
            self.log.panorama_ms.append((time.perf_counter() - tp) * 1000)
        if obs.t - self._graph_at >= self.config.graph_period:
            self._graph_at = obs.t
            new: list[str] = []
            if obs.t - self._rooms_at >= self.config.rooms_period:
                self._rooms_at = obs.t
                new = self.builder.update_rooms(occ, obs.t)
            self.builder.update_objects(self.perception.fusion.confirmed())
            self._type_rooms()
            g = self.builder.graph
            robot_room = self.builder.room_at(here)
            if self.policy.current is None or self.policy.current not in g.rooms:
                self.policy.current = robot_room
            if self.policy.current in g.rooms and g.rooms[self.policy.current].state == \
                    "unvisited":
                g.rooms[self.policy.current].state = "exploring"
            if new and self.mode == "explore" and self.policy.on_new_rooms(g, new, here):
                self._event(obs.t, f"early stop: switch to {self.policy.current}")
                self._plan_at = -1e9
            self._check_targets(obs, here)
        if self.mode == "approach":
            return self._approach(obs, here)
        return self._explore(obs, here)

    def _check_targets(self, obs: Observation, here: np.ndarray) -> None:
        if self.mode == "approach" and self.target in self.builder.graph.objects:
            return
        g = self.builder.graph
        insts = self.perception.fusion.instances
        cands = sorted(self.targets.candidates(g),
                       key=lambda o: np.linalg.norm(np.asarray(o.center[:2]) - here))
        for node in cands:
            verdict = self.targets.verify(node, g, insts)
            if verdict:
                self.mode, self.target = "approach", node.id
                self._approach_goal = None
                self._event(obs.t, f"target candidate {node.id} ({node.category})")
                return
        if self.mode == "approach":
            self.mode, self.target = "explore", None

    def _approach(self, obs: Observation, here: np.ndarray) -> Command:
        g = self.builder.graph
        node = g.objects.get(self.target or "")
        occ = self.perception.map
        if node is None:
            self.mode, self.target = "explore", None
            return self._explore(obs, here)
        if self._approach_goal is None or obs.t - self._plan_at >= self.config.plan_period:
            self._plan_at = obs.t
            goal = approach_pose(occ.grid, occ.free(), occ.occupied(), node, here,
                                 self.body.radius)
            self._approach_final = goal is not None
            if goal is None:
                # Seen from afar, the floor round the object is not mapped yet: head for
                # its unmapped surroundings and look again.
                goal = closer_pose(occ.grid, occ.free(), occ.occupied(), node, here,
                                   self.body.radius)
                if goal is None or np.linalg.norm(goal - here) < 0.5:
                    return self._reject(obs, node, "no approach pose")
            self._approach_goal = goal
            self.nav.set_waypoint(goal, APPROACH_TOLERANCE if self._approach_final else None)
        cmd = self.nav.step(obs.pose, occ, obs.t, obs.bumped, obs.lidar)
        if self.nav.status == "reached" and not self._approach_final:
            self._plan_at = -1e9
            return Command()
        if self.nav.status == "reached":
            self.stop_reason = "stopped"
            self._event(obs.t, f"stop at {node.id}")
            return Command.halt()
        if self.nav.status in ("stuck", "unreachable"):
            return self._reject(obs, node, self.nav.status)
        return cmd

    def _reject(self, obs: Observation, node, why: str) -> Command:
        node.rejected = True
        self.targets.verdicts[node.id] = False
        self._event(obs.t, f"reject {node.id}: {why}")
        self.nav.set_waypoint(None)
        self.mode, self.target = "explore", None
        self._plan_at = -1e9
        return Command()

    def _explore(self, obs: Observation, here: np.ndarray) -> Command:
        occ = self.perception.map
        need_plan = obs.t - self._plan_at >= self.config.plan_period or \
            self.nav.status in ("reached", "stuck", "unreachable", "idle")
        if need_plan and occ.grid is not None:
            if self.nav.status in ("stuck", "unreachable") and self.nav.waypoint is not None:
                self.explorer.reject(self.nav.waypoint)
                self._event(obs.t, f"viewpoint {np.round(self.nav.waypoint, 1)} "
                                   f"{self.nav.status}")
            self._plan_at = obs.t
            waypoint = self._next_waypoint(obs, here)
            if waypoint is None and obs.t < self.config.warmup:
                self._plan_at = -1e9
                return Command(wz=0.5 * self.body.max_wz)
            if waypoint is None:
                self.stop_reason = "gave_up"
                self._event(obs.t, "nothing left to explore")
                return Command.halt()
            self.nav.set_waypoint(waypoint)
        return self.nav.step(obs.pose, occ, obs.t, obs.bumped, obs.lidar)

    def _next_waypoint(self, obs: Observation, here: np.ndarray) -> np.ndarray | None:
        occ = self.perception.map
        g = self.builder.graph
        covered = np.zeros(occ.grid.shape, dtype=bool)
        covered.flat[self.seen[(self.seen >= 0) & (self.seen < covered.size)]] = True
        for _ in range(len(g.rooms) + 1):
            rid = self.policy.current
            if rid is None or rid not in g.rooms:
                break
            room = g.rooms[rid]
            mask = self.builder.dense_mask(room.mask, occ.grid)
            if self.builder.room_at(here) != rid and room.state == "unvisited":
                return self._room_entry(room, mask, here)
            plan = self.explorer.plan(occ.grid, occ.free(), occ.blocked(self.body), mask,
                                     covered, here)
            if len(plan.waypoints):
                room.state = "exploring"
                return plan.waypoints[0]
            room.state = "covered"
            self._event(obs.t, f"{rid} covered")
            nxt = self.policy.choose_next(g, here, np.asarray(self.trajectory[-200:]))
            if nxt is None:
                break
            self._event(obs.t, f"room query: go to {nxt}")
        return self._frontier(here)

    def _room_entry(self, room, mask: np.ndarray, here: np.ndarray) -> np.ndarray:
        """The room's most open cell near its centroid: a safe first waypoint inside it."""
        occ = self.perception.map
        clearance = ndimage.distance_transform_edt(~occ.occupied()) * occ.grid.resolution
        ok = mask & (clearance > self.body.radius + 0.2)
        rr, cc = np.nonzero(ok if ok.any() else mask)
        xy = occ.grid.to_world(rr, cc)
        score = np.linalg.norm(xy - np.asarray(room.centroid), axis=1) - clearance[rr, cc]
        return xy[int(np.argmin(score))]

    def _frontier(self, here: np.ndarray) -> np.ndarray | None:
        """Frontier fallback: the nearest free cell next to unknown space, other than where
        the base autonomy already failed to go."""
        occ = self.perception.map
        free = occ.free()
        unknown = ~occ.known()
        frontier = free & ndimage.binary_dilation(unknown) & \
            (ndimage.distance_transform_edt(~occ.occupied()) * occ.grid.resolution >
             self.body.radius + 0.1)
        rr, cc = np.nonzero(frontier)
        if len(rr) < 5:
            return None
        xy = occ.grid.to_world(rr, cc)
        d = np.linalg.norm(xy - here, axis=1)
        far = (d > 1.0) & ~self.explorer.near_rejected(xy)
        if not far.any():
            return None
        return xy[far][int(np.argmin(d[far]))]

    def summary(self) -> dict[str, Any]:
        return {"agent": self.name, "stop_reason": self.stop_reason,
                "reasoner_calls": self.reasoner.log.calls,
                "reasoner_fallbacks": self.reasoner.log.fallbacks,
                "rooms": len(self.builder.graph.rooms),
                "viewpoints": len(self.builder.graph.viewpoints),
                "objects": len(self.builder.graph.objects), "events": self.log.events}
