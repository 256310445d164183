"""``SysNavAgent``: the three levels assembled (paper Sec. IV).

Per step: perception updates the map (and, at panorama rate, detections and instances); the
scene graph takes viewpoints at panorama rate and re-segments rooms once a second; a candidate
target, once its constraints hold, is approached, looked at again from within reach, and the
agent stops if it still reads as the goal (one with no way to it yet is put off and tried
again later); otherwise the room policy decides which room to explore (early stop, room
query) and the in-room explorer hands the next coverage viewpoint to the base autonomy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from sysnav.control.base_autonomy import BaseAutonomy
from sysnav.control.motion import as_discrete
from sysnav.embodiments import Embodiment
from sysnav.perception.detector import Detector
from sysnav.perception.pipeline import Perception
from sysnav.planning.exploration import ExplorerConfig, InRoomExplorer
from sysnav.planning.room_policy import RoomPolicy, RoomPolicyConfig, room_info
from sysnav.planning.targets import (TargetManager, approach_pose, box_gap, closer_pose,
                                     in_reach, stop_tolerance)
from sysnav.reasoning.goal import GoalParser
from sysnav.reasoning.protocol import ObjectInfo, Reasoner
from sysnav.scene.builder import SceneGraphBuilder, coverage_mask, realign
from sysnav.scene.graph import ObjectNode
from sysnav.types import Command, Goal, Observation


def merge_sorted(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.union1d(a, b)`` for ``a`` already sorted and unique (the cells seen so far): the new
    cells are inserted where they belong instead of the whole union being sorted again."""
    b = np.unique(b)
    at = np.searchsorted(a, b)
    new = at == len(a)
    new[~new] = a[at[~new]] != b[~new]
    return np.insert(a, at[new], b[new])


@dataclass(frozen=True)
class AgentConfig:
    early_stop: bool = True
    graph_period: float = 1.0
    rooms_period: float = 1.0
    plan_period: float = 2.0
    d_cover: float = 3.0
    warmup: float = 3.0
    approach_patience: float = 30.0
    confirm_views: int = 3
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
            c.value for c in goal.constraints if c.kind == "relation"], seed=cfg.seed,
            aliases={w: goal.category for w in goal.names[1:]})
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
        self._closest = (np.inf, 0.0)
        self._confirm_from: tuple[int, float] | None = None
        self._panoramas = 0
        self._spin = -1
        self._spun_at: np.ndarray | None = None
        self.stop_reason: str | None = None
        self.seen = np.zeros(0, dtype=np.int64)
        self._seen_grid = None
        self._view: tuple[np.ndarray, np.ndarray] | None = None
        self._graph_at = -1e9
        self._rooms_at = -1e9
        self._plan_at = -1e9
        self._typed: dict[str, int] = {}
        self.trajectory: list[tuple[float, float]] = []
        self.log = AgentLog()

    def _event(self, t: float, text: str) -> None:
        self.log.events.append((round(t, 1), text))

    def _add_seen(self, cells: np.ndarray) -> None:
        """Add flat cell indices on the map's current grid to ``seen`` (realigned first when
        the map has grown)."""
        grid = self.perception.map.grid
        if self._seen_grid is not None and grid != self._seen_grid:
            self.seen = realign(self.seen, self._seen_grid, grid)
        self._seen_grid = grid
        self.seen = merge_sorted(self.seen, cells)

    def _update_seen(self, obs: Observation) -> None:
        occ = self.perception.map
        pano = self.perception.panorama
        if occ.grid is None:
            return
        self._add_seen(coverage_mask(occ, (obs.pose.x, obs.pose.y), self.config.d_cover, 180,
                                     pano.pose.yaw, pano.fov))

    def _look_around_turns(self) -> int:
        """Turns that show a camera narrower than a full turn the rest of the way round (0
        with a panorama): a Habitat agent looks round where it starts and at each coverage
        viewpoint, where a panorama robot sees everything at once."""
        pano = self.perception.panorama
        if pano is None or not pano.partial:
            return 0
        return int(math.ceil((2 * math.pi - pano.fov) / self.body.turn_step))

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

    def glimpses(self) -> list[ObjectInfo]:
        """Instances of the goal category detected but not confirmed yet. The detector
        reports a shelf across the building once, at the edge of its range, and fusion waits
        for a second view before it makes an object node; until then the glimpse is evidence
        for where to look (in building-0029 three bookshelves were seen once each in the
        first 16 s, 7 to 9 m away, and the robot covered three other rooms before it came
        back to them)."""
        fusion = self.perception.fusion
        return [ObjectInfo(inst.id, inst.category, float(inst.confidence),
                           tuple(float(v) for v in inst.center),
                           tuple(float(v) for v in inst.size))
                for inst in fusion.instances.values()
                if inst.category == self.goal.category and not inst.confirmed(fusion.config)]

    def _glimpses_by_room(self) -> dict[str, list[ObjectInfo]]:
        """The glimpses by room."""
        out: dict[str, list[ObjectInfo]] = {}
        for info in self.glimpses():
            rid = self.builder.room_at(info.center[:2])
            if rid is not None:
                out.setdefault(rid, []).append(info)
        return out

    def act(self, obs: Observation) -> Command:
        t0 = time.perf_counter()
        cmd = as_discrete(self._act(obs), self.body)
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
            self._panoramas += 1
            tp = time.perf_counter()
            self.builder.maybe_add_viewpoint(obs.pose, self.perception.panorama, occ)
            self._update_seen(obs)
            if self._spin < 0:
                self._spin = self._look_around_turns()
            self.log.panorama_ms.append((time.perf_counter() - tp) * 1000)
        if obs.t - self._graph_at >= self.config.graph_period:
            self._graph_at = obs.t
            new: list[str] = []
            if obs.t - self._rooms_at >= self.config.rooms_period:
                self._rooms_at = obs.t
                new = self.builder.update_rooms(occ, obs.t)
            self.builder.update_objects(self.perception.fusion.confirmed())
            self._type_rooms()
            self.policy.glimpses = self._glimpses_by_room()
            g = self.builder.graph
            robot_room = self.builder.room_at(here)
            if self.policy.current is None or self.policy.current not in g.rooms:
                self.policy.current = robot_room
            if self.policy.current in g.rooms and g.rooms[self.policy.current].state == \
                    "unvisited":
                g.rooms[self.policy.current].state = "exploring"
            if self.mode == "explore" and self.policy.on_news(g, new, here):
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
        cands = sorted(self.targets.candidates(g, obs.t),
                       key=lambda o: np.linalg.norm(np.asarray(o.center[:2]) - here))
        for node in cands:
            verdict = self.targets.verify(node, g, insts)
            if verdict:
                self._select_target(obs, node, f"target candidate {node.id} ({node.category})")
                return
        if self.mode == "approach":
            self.mode, self.target = "explore", None

    def _select_target(self, obs: Observation, node: ObjectNode, event: str) -> None:
        self.mode, self.target = "approach", node.id
        self._approach_goal = None
        self._closest, self._confirm_from = (np.inf, obs.t), None
        self._event(obs.t, event)

    def _approach(self, obs: Observation, here: np.ndarray) -> Command:
        g = self.builder.graph
        node = g.objects.get(self.target or "")
        occ = self.perception.map
        if node is None:
            self.mode, self.target, self._confirm_from = "explore", None, None
            return self._explore(obs, here)
        if self._confirm_from is not None:
            return self._confirm(obs, node)
        if self._approach_goal is None or obs.t - self._plan_at >= self.config.plan_period:
            self._plan_at = obs.t
            near = self.body.camera_min_range
            goal = approach_pose(occ.grid, occ.free(), occ.occupied(), node, here,
                                 self.body.radius, occ.top, min_gap=near)
            self._approach_final = goal is not None
            if goal is None:
                # Seen from afar, the floor round the object is not mapped yet: head for
                # its unmapped surroundings and look again.
                seen = [g.viewpoints[v].position[:2] for v, o in g.viewpoint_objects
                        if o == node.id and v in g.viewpoints]
                goal = closer_pose(occ.grid, occ.free(), occ.occupied(), node, here,
                                   self.body.radius, occ.top, np.array(seen).reshape(-1, 2),
                                   near)
                if goal is None or np.linalg.norm(goal - here) < 0.5:
                    return self._put_off(obs, node, "no approach pose")
            self._approach_goal = goal
            self.nav.set_waypoint(goal, stop_tolerance(node, goal) if self._approach_final
                                  else None)
        gap = float(box_gap(node, here[None])[0])
        if gap < self._closest[0] - 0.2:
            self._closest = (gap, obs.t)
        elif obs.t - self._closest[1] > self.config.approach_patience:
            return self._put_off(obs, node, "no progress")
        cmd = self.nav.step(obs.pose, occ, obs.t, obs.bumped, self.perception.scan)
        if self.nav.status == "reached" and not self._approach_final:
            self._plan_at = -1e9
            return Command()
        if self.nav.status == "reached" or (
                self._approach_final and in_reach(occ.grid, occ.free(), occ.occupied(),
                                                  occ.top, node, here, self._approach_goal)):
            return self._confirm(obs, node)
        if self.nav.status in ("unreachable", "stuck"):
            return self._put_off(obs, node, self.nav.status)
        return cmd

    def _confirm(self, obs: Observation, node: ObjectNode) -> Command:
        """Stand still for up to ``confirm_views`` more panoramas, close up, and stop once
        the instance is detected again and still reads as the goal category. A picture
        taken for a mirror from across the room is seen for what it is from here (labels
        are fused per instance); a false detection on a bare wall is not detected again."""
        if self._confirm_from is None:
            self._confirm_from = (self._panoramas, obs.t)
            return self._hold(obs, node)
        start_views, start_t = self._confirm_from
        inst = self.perception.fusion.instances.get(node.id)
        if inst is not None and inst.category != self.goal.category:
            return self._reject(obs, node, f"seen close up as {inst.category}")
        if inst is None or inst.last_seen < start_t:
            if self._panoramas - start_views < self.config.confirm_views and \
                    obs.t - start_t < 3.0 * self.config.confirm_views:
                return self._hold(obs, node)
            return self._reject(obs, node, "not seen again close up")
        self._confirm_from = None
        self.stop_reason = "stopped"
        self._event(obs.t, f"stop at {node.id}")
        return Command.halt()

    def _hold(self, obs: Observation, node: ObjectNode) -> Command:
        """Stand still; a robot that cannot (Habitat's actions all move) turns toward the
        object instead, so that its narrow camera keeps it in view."""
        if not self.body.discrete:
            return Command()
        p = obs.pose
        bearing = math.remainder(math.atan2(node.center[1] - p.y, node.center[0] - p.x) - p.yaw,
                                 2 * math.pi)
        return Command(wz=-1.0 if bearing < 0 else 1.0)

    def _put_off(self, obs: Observation, node: ObjectNode, why: str) -> Command:
        """A candidate the robot found no way to, or got stuck on the way to, is tried again
        later (the map will have grown); one that still fails after a few tries is
        rejected."""
        if not self.targets.defer(node, obs.t):
            return self._reject(obs, node, why)
        return self._resume_search(obs, f"put off {node.id}: {why}")

    def _reject(self, obs: Observation, node: ObjectNode, why: str) -> Command:
        node.rejected = True
        self.targets.verdicts[node.id] = False
        return self._resume_search(obs, f"reject {node.id}: {why}")

    def _resume_search(self, obs: Observation, event: str) -> Command:
        self._event(obs.t, event)
        self._confirm_from = None
        self.nav.set_waypoint(None)
        self.mode, self.target = "explore", None
        self._plan_at = -1e9
        return Command()

    def _explore(self, obs: Observation, here: np.ndarray) -> Command:
        occ = self.perception.map
        if self._spin > 0:
            self._spin -= 1
            return Command(wz=self.body.max_wz)
        need_plan = obs.t - self._plan_at >= self.config.plan_period or \
            self.nav.status in ("reached", "stuck", "unreachable", "idle")
        if need_plan and occ.grid is not None:
            if self.nav.status == "reached" and self.nav.waypoint is not None and (
                    self._spun_at is None or
                    not np.array_equal(self._spun_at, self.nav.waypoint)):
                self._spun_at = self.nav.waypoint
                self._spin = self._look_around_turns()
                if self._spin > 0:
                    return self._explore(obs, here)
            if self.nav.status == "reached":
                self._credit_view()
            if self.nav.status in ("stuck", "unreachable") and self.nav.waypoint is not None:
                self.explorer.reject(self.nav.waypoint)
                self._event(obs.t, f"viewpoint {np.round(self.nav.waypoint, 1)} "
                                   f"{self.nav.status}")
            self._plan_at = obs.t
            waypoint = self._next_waypoint(obs, here)
            if waypoint is None and obs.t < self.config.warmup:
                self._plan_at = -1e9
                return Command(wz=0.5 * self.body.max_wz)
            if waypoint is None and self.targets.release(obs.t):
                self._event(obs.t, "nothing left to explore: retry put-off candidates")
                self._graph_at = -1e9
                return Command()
            if waypoint is None and self._look_around_turns() > 0 and (
                    self._spun_at is None or np.linalg.norm(self._spun_at - here) > 0.5):
                # A narrow camera may not have looked behind it here yet: look before
                # giving up (habitat-profile-0007: "nothing left" 45 s in, the sofa 2 m off).
                self._spun_at = here
                self._spin = self._look_around_turns()
                self._plan_at = -1e9
                return self._explore(obs, here)
            if waypoint is None:
                self.stop_reason = "gave_up"
                self._event(obs.t, "nothing left to explore")
                return Command.halt()
            self.nav.set_waypoint(waypoint)
        return self.nav.step(obs.pose, occ, obs.t, obs.bumped, self.perception.scan)

    def _credit_view(self) -> None:
        """The coverage viewpoint just reached counts as having seen what the explorer
        expected it to (see ``InRoomExplorer``)."""
        if self._view is None or self.nav.waypoint is None or \
                np.linalg.norm(self._view[0] - self.nav.waypoint) > 1e-6:
            return
        grid = self.perception.map.grid
        r, c = grid.to_index(self._view[1])
        ok = grid.contains(r, c)
        self._add_seen(r[ok] * grid.cols + c[ok])
        self._view = None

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
                self._view = (plan.waypoints[0], plan.views[0])
                return plan.waypoints[0]
            if room.state != "covered":
                self._event(obs.t, f"{rid} covered")
            room.state = "covered"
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
