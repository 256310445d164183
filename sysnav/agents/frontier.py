"""Baselines on SysNav's own stack: the same perception, scene-graph object layer, target
approach and base autonomy, with the mid level replaced (as the paper compares them).

- ``FrontierExploration`` (``frontier``): nearest-frontier exploration; it goes to the first
  confirmed instance of the goal category, constraints unchecked, and stops there.
- ``SemanticFrontierExploration`` (``semantic-frontier``, VLFM-like): at every decision the
  reasoner scores the frontiers, each described by the objects seen around it (and the
  glimpses of the goal there, as SysNav's rooms are); constraints are verified as SysNav
  verifies them.

Neither asks the reasoner about rooms: there is no room layer in their decisions.
"""

from __future__ import annotations

import numpy as np

from sysnav.agents.mid_level import AgentParts
from sysnav.agents.protocol import Phase
from sysnav.planning.contexts import frontier_infos
from sysnav.planning.frontiers import Frontier, frontier_clusters
from sysnav.scene.graph import ObjectNode
from sysnav.types import Observation


class FrontierExploration:
    name = "frontier"

    def reset(self, parts: AgentParts) -> None:
        self.parts = parts
        self._goal_frontier: np.ndarray | None = None

    @property
    def current_room(self) -> str | None:
        return None

    def on_panorama(self, obs: Observation) -> None:
        """No coverage bookkeeping: frontiers are read off the map."""

    def on_graph(self, t: float, new_rooms: list[str], here: np.ndarray,
                 exploring: bool) -> bool:
        """Baselines keep no room semantics."""
        return False

    def choose_target(self, t: float, here: np.ndarray) -> tuple[ObjectNode, str] | None:
        """The nearest confirmed instance of the goal category, constraints unchecked."""
        cands = self.parts.targets.candidates(self.parts.builder.graph, t)
        if not cands:
            return None
        node = self.parts.nearest_first(cands, here)[0]
        return node, f"first detection {node.id} ({node.category})"

    def reached(self, waypoint: np.ndarray) -> None:
        """A frontier reached is gone from the next map; nothing to record."""

    def failed(self, waypoint: np.ndarray) -> None:
        """The next frontier search starts from the map as it is."""

    def _frontiers(self, here: np.ndarray) -> list[Frontier]:
        occ = self.parts.perception.map
        body = self.parts.body
        return frontier_clusters(occ.grid, occ.free(), occ.blocked(body), occ.known(), here,
                                 body.radius)

    def _choose(self, frontiers: list[Frontier], here: np.ndarray) -> Frontier:
        """Nearest frontier, keeping the current one while it lasts (no dithering)."""
        if self._goal_frontier is not None:
            d = [np.linalg.norm(f.centroid - self._goal_frontier) for f in frontiers]
            k = int(np.argmin(d))
            if d[k] < 1.0:
                return frontiers[k]
        return frontiers[0]

    def phase(self, here: np.ndarray) -> Phase:
        return Phase.EXPLORE

    def next_waypoint(self, t: float, here: np.ndarray) -> np.ndarray | None:
        frontiers = self._frontiers(here)
        if not frontiers:
            return None
        best = self._choose(frontiers, here)
        self._goal_frontier = best.centroid
        return best.goal


class SemanticFrontierExploration(FrontierExploration):
    name = "semantic-frontier"

    def choose_target(self, t: float, here: np.ndarray) -> tuple[ObjectNode, str] | None:
        return self.parts.verified_target(t, here)

    def _choose(self, frontiers: list[Frontier], here: np.ndarray) -> Frontier:
        if len(frontiers) == 1:
            return frontiers[0]
        parts = self.parts
        cands = frontier_infos(frontiers[:12], list(parts.builder.graph.objects.values()),
                               parts.glimpses(), parts.perception.map.grid.resolution ** 2)
        choice = parts.reasoner.room_query(cands, parts.goal,
                                           np.asarray(parts.trajectory[-200:]))
        by_id = {f"frontier_{f.id}": f for f in frontiers}
        return by_id.get(choice.room_id, frontiers[0])
