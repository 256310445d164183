"""Baselines on SysNav's own stack: the same perception, scene-graph object layer, target
approach and base autonomy, with the mid level replaced (as the paper compares them).

- ``FrontierAgent`` (``frontier``): nearest-frontier exploration; it goes to the first
  confirmed instance of the goal category, constraints unchecked, and stops there.
- ``SemanticFrontierAgent`` (``semantic-frontier``, VLFM-like): at every decision the
  reasoner scores the frontiers, each described by the objects seen around it (and the
  glimpses of the goal there, as SysNav's rooms are); constraints are verified as SysNav
  verifies them.

Neither asks the reasoner about rooms: there is no room layer in their decisions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sysnav.agents.sysnav_agent import AgentConfig, SysNavAgent
from sysnav.embodiments import Embodiment
from sysnav.perception.detector import Detector
from sysnav.planning.frontiers import Frontier, frontier_clusters
from sysnav.reasoning.protocol import ObjectInfo, Reasoner, RoomInfo
from sysnav.types import Observation

FRONTIER_CONTEXT = 3.0


class FrontierAgent(SysNavAgent):
    name = "frontier"
    verify_constraints = False

    def __init__(self, body: Embodiment, detector: Detector, reasoner: Reasoner,
                 config: AgentConfig = AgentConfig()) -> None:
        super().__init__(body, detector, reasoner, replace(config, early_stop=False))
        self._goal_frontier: np.ndarray | None = None

    def _type_rooms(self) -> None:
        """Baselines keep no room semantics."""

    def _check_targets(self, obs: Observation, here: np.ndarray) -> None:
        if self.verify_constraints:
            super()._check_targets(obs, here)
            return
        if self.mode == "approach" and self.target in self.builder.graph.objects:
            return
        cands = self.targets.candidates(self.builder.graph, obs.t)
        if cands:
            node = min(cands, key=lambda o: float(np.linalg.norm(np.asarray(o.center[:2]) -
                                                                 here)))
            self._select_target(obs, node, f"first detection {node.id} ({node.category})")

    def _frontiers(self, here: np.ndarray) -> list[Frontier]:
        occ = self.perception.map
        return frontier_clusters(occ.grid, occ.free(), occ.blocked(self.body), occ.known(),
                                 here, self.body.radius)

    def _choose(self, frontiers: list[Frontier], here: np.ndarray) -> Frontier:
        """Nearest frontier, keeping the current one while it lasts (no dithering)."""
        if self._goal_frontier is not None:
            d = [np.linalg.norm(f.centroid - self._goal_frontier) for f in frontiers]
            k = int(np.argmin(d))
            if d[k] < 1.0:
                return frontiers[k]
        return frontiers[0]

    def _next_waypoint(self, obs: Observation, here: np.ndarray) -> np.ndarray | None:
        frontiers = self._frontiers(here)
        if not frontiers:
            return None
        best = self._choose(frontiers, here)
        self._goal_frontier = best.centroid
        return best.goal


class SemanticFrontierAgent(FrontierAgent):
    name = "semantic-frontier"
    verify_constraints = True

    def _choose(self, frontiers: list[Frontier], here: np.ndarray) -> Frontier:
        if len(frontiers) == 1:
            return frontiers[0]
        objs = list(self.builder.graph.objects.values())
        centres = np.array([o.center[:2] for o in objs]).reshape(-1, 2)
        glimpses = self.glimpses()
        at = np.array([o.center[:2] for o in glimpses]).reshape(-1, 2)
        cands = []
        for f in frontiers[:12]:
            near = np.linalg.norm(centres - f.centroid, axis=1) < FRONTIER_CONTEXT
            infos = [ObjectInfo(o.id, o.category, o.confidence, o.center, o.size,
                                dict(o.attributes)) for o, n in zip(objs, near) if n]
            seen = np.linalg.norm(at - f.centroid, axis=1) < FRONTIER_CONTEXT
            cands.append(RoomInfo(f"frontier_{f.id}", "unknown", 0.0, infos, f.distance,
                                  float(f.size) * self.perception.map.grid.resolution ** 2,
                                  "unvisited", tuple(f.centroid),
                                  glimpses=[o for o, n in zip(glimpses, seen) if n]))
        choice = self.reasoner.room_query(cands, self.goal,
                                          np.asarray(self.trajectory[-200:]))
        by_id = {f"frontier_{f.id}": f for f in frontiers}
        return by_id.get(choice.room_id, frontiers[0])
