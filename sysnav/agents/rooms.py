"""SysNav's mid level (paper Sec. IV-B): rooms as the planning unit.

Rooms are typed only when a room constraint asks (``RoomTyping``); the room policy decides which
room to explore (early stop, room query) and the in-room explorer hands out the next
coverage viewpoint inside it; a room not entered yet is entered at its most open cell near
its centroid; when the policy sends the robot into the unexplored (``UNEXPLORED``), the
nearest place the map opens onto unknown space; when no room has anything left, the nearest
frontier. Corridors and hallways (passages) are walked through, never searched: a robot in
one asks the room query where to go.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy import ndimage

from sysnav.agents.mid_level import AgentParts
from sysnav.agents.protocol import Phase
from sysnav.grid import GridSpec, clear_of, distance_transform
from sysnav.planning.contexts import frontier_infos
from sysnav.planning.exploration import InRoomExplorer, goal_cover
from sysnav.planning.frontiers import Frontier, frontier_cells, frontier_clusters
from sysnav.planning.room_policy import RoomPolicy
from sysnav.reasoning.protocol import UNEXPLORED, ObjectInfo
from sysnav.scene.builder import coverage_mask, realign
from sysnav.scene.graph import ObjectNode, RoomNode, SceneGraph
from sysnav.scene.rooms import is_passage
from sysnav.types import Observation
from sysnav.vocabulary import SUPPORTS

# How far round a support's footprint its surface counts as the support's (metres).
SUPPORT_REACH = 0.4
# The unexplored opens where at least this share of the square of side ``OPEN_SIDE`` round a
# frontier cell is unknown: a doorway onto an unseen room, a corridor's unseen end, not the
# shadow behind a desk.
OPEN_SHARE = 0.4
OPEN_SIDE = 2.0
# Frontier cells whose clearance is looked up at a time, nearest first.
FRONTIER_BATCH = 256
# The place the robot is heading for in the unexplored is kept while a frontier cell stays
# within ``KEEP_RADIUS`` of it and is no more than ``KEEP_MARGIN`` farther than the nearest
# (metres).
KEEP_RADIUS = 0.5
KEEP_MARGIN = 1.0
# The opening the reasoner chose is kept while an open frontier cell lies within this of
# it (metres); the open frontier clusters put to it, nearest first.
OPENING_KEEP = 1.5
OPENING_CHOICES = 12


def merge_sorted(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.union1d(a, b)`` for ``a`` already sorted and unique (the cells seen so far): the new
    cells are inserted where they belong instead of the whole union being sorted again."""
    b = np.unique(b)
    at = np.searchsorted(a, b)
    new = at == len(a)
    new[~new] = a[at[~new]] != b[~new]
    return np.insert(a, at[new], b[new])


def nearest_frontier(grid: GridSpec, free: np.ndarray, known: np.ndarray,
                     occupied: np.ndarray, here: np.ndarray, radius: float,
                     rejected: Callable[[np.ndarray], np.ndarray],
                     keep: np.ndarray | None = None) -> np.ndarray | None:
    """The nearest free cell next to unknown space with room for the robot, more than a
    metre away and not ``rejected``; ``None`` only when there is none: however few such
    cells are left, they may be the only way on (the edge of a room seen through its
    door). Where the robot is heading (``keep``) still is such a cell (one lies within
    ``KEEP_RADIUS`` of it) and is at most ``KEEP_MARGIN`` farther than the nearest, it is
    kept: two openings nearly as near by a straight line, each reached round a wall by a
    path that first goes toward the other, would otherwise take turns at being the nearer,
    and the robot would drive between them. Kept whatever the nearest, it held the robot
    to openings a long way round while nearer ones turned up."""
    rr, cc = np.nonzero(frontier_cells(free, known))
    xy = grid.to_world(rr, cc)
    d = np.linalg.norm(xy - here, axis=1)
    far = np.flatnonzero(d > 1.0)
    far = far[~rejected(xy[far])]
    # Nearest first, clearance looked up a batch at a time: the nearest clear cell is
    # almost always among the first few.
    order = far[np.argsort(d[far], kind="stable")]
    nearest = None
    for start in range(0, len(order), FRONTIER_BATCH):
        batch = order[start:start + FRONTIER_BATCH]
        clear = clear_of(occupied, rr[batch], cc[batch], grid.resolution, radius + 0.1)
        if clear.any():
            nearest = batch[int(np.argmax(clear))]
            break
    if nearest is None or keep is None:
        return None if nearest is None else xy[nearest]
    gap = np.linalg.norm(xy[far] - keep, axis=1)
    near = (gap <= KEEP_RADIUS) & (d[far] <= d[nearest] + KEEP_MARGIN)
    held = far[near][np.argsort(gap[near], kind="stable")]
    clear = clear_of(occupied, rr[held], cc[held], grid.resolution, radius + 0.1)
    return xy[held[int(np.argmax(clear))]] if clear.any() else xy[nearest]


def open_cells(grid: GridSpec, known: np.ndarray) -> np.ndarray:
    """Cells with at least ``OPEN_SHARE`` of the ``OPEN_SIDE`` square round them unknown."""
    side = max(3, int(round(OPEN_SIDE / grid.resolution)) | 1)
    unknown = ndimage.uniform_filter((~known).astype(np.float32), size=side, mode="constant",
                                     cval=1.0)
    return unknown >= OPEN_SHARE


def open_frontier(grid: GridSpec, free: np.ndarray, known: np.ndarray, occupied: np.ndarray,
                  here: np.ndarray, radius: float,
                  rejected: Callable[[np.ndarray], np.ndarray],
                  keep: np.ndarray | None = None) -> np.ndarray | None:
    """``nearest_frontier`` among the frontier cells that open onto unknown space
    (``OPEN_SHARE`` of the ``OPEN_SIDE`` square round them unknown): where the unexplored
    part of the building begins."""
    return nearest_frontier(grid, free & open_cells(grid, known), known, occupied, here,
                            radius, rejected, keep)


def choose_opening(grid: GridSpec, free: np.ndarray, known: np.ndarray, blocked: np.ndarray,
                   here: np.ndarray, radius: float,
                   rejected: Callable[[np.ndarray], np.ndarray], keep: np.ndarray | None,
                   ask: Callable[[list[Frontier]], Frontier | None]
                   ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The next waypoint into the unexplored and the opening to keep. The opening chosen
    before (``keep``) is kept while an open frontier cell lies within ``OPENING_KEEP`` of
    it more than a metre from the robot (the waypoint is the nearest such cell to it);
    else ``ask`` chooses among the open frontier clusters (frontier clusters that open
    onto unknown space, ``open_cells``), nearest first, the nearest where it chooses
    none. ``(None, None)`` where no opening is left."""
    opening = frontier_cells(free, known) & open_cells(grid, known)
    if keep is not None:
        rr, cc = np.nonzero(opening)
        xy = grid.to_world(rr, cc)
        gap = np.linalg.norm(xy - keep, axis=1)
        ok = (gap <= OPENING_KEEP) & (np.linalg.norm(xy - here, axis=1) > 1.0)
        ok[ok] = ~rejected(xy[ok])
        if ok.any():
            return xy[np.flatnonzero(ok)[int(np.argmin(gap[ok]))]], keep
    clusters = [f for f in frontier_clusters(grid, free, blocked, known, here, radius)
                if (opening[grid.to_index(f.goal)] or opening[grid.to_index(f.centroid)])
                and not rejected(f.goal[None])[0]]
    if not clusters:
        return None, None
    chosen = (ask(clusters[:OPENING_CHOICES]) if len(clusters) > 1 else None) or clusters[0]
    goal = np.asarray(chosen.goal, dtype=float)
    return goal, goal


class RoomExploration:
    name = "rooms"

    def reset(self, parts: AgentParts) -> None:
        self.parts = parts
        cfg = parts.config
        # A room is covered for this goal: a cup is seen from nearer than a sofa.
        self.d_cover = goal_cover(cfg.exploration, parts.goal.category)
        self.explorer = InRoomExplorer(parts.body.radius,
                                       replace(cfg.exploration, d_cover=self.d_cover),
                                       np.random.default_rng(parts.seed))
        self.policy = RoomPolicy(parts.reasoner, parts.goal, cfg.room_policy)
        self.policy.coverage = self.coverage
        self.policy.beyond = self._beyond
        self.seen = np.zeros(0, dtype=np.int64)
        self._seen_grid = None
        self._view: tuple[np.ndarray, np.ndarray] | None = None
        self._purpose = Phase.TRANSIT
        # Where in the unexplored (or, with no room left, which frontier) the robot is
        # heading; None while it covers or enters a room.
        self._ahead: np.ndarray | None = None
        # The opening into the unexplored the reasoner chose (``opening_query``).
        self._opening: np.ndarray | None = None
        # Rooms found to be passages, and per other room what it was judged on (its floor
        # and doors), so that it is judged again only once either has changed.
        self.passages: set[str] = set()
        self._judged: dict[str, tuple[int, int]] = {}

    @property
    def current_room(self) -> str | None:
        return self.policy.current

    def _add_seen(self, cells: np.ndarray) -> None:
        """Add flat cell indices on the map's current grid to ``seen`` (realigned first when
        the map has grown)."""
        grid = self.parts.perception.map.grid
        if self._seen_grid is not None and grid != self._seen_grid:
            self.seen = realign(self.seen, self._seen_grid, grid)
        self._seen_grid = grid
        self.seen = merge_sorted(self.seen, cells)

    def coverage(self, rid: str) -> float:
        """The share of the room's floor cells that a viewpoint has covered."""
        room = self.parts.builder.graph.rooms.get(rid)
        grid = self.parts.builder.grid
        if room is None or not len(room.mask) or self._seen_grid is None or grid is None:
            return 0.0
        cells, sg = room.mask, self._seen_grid
        if grid != sg:
            r, c = np.divmod(room.mask, grid.cols)
            r = r + int(round((grid.origin_y - sg.origin_y) / sg.resolution))
            c = c + int(round((grid.origin_x - sg.origin_x) / sg.resolution))
            ok = (r >= 0) & (r < sg.rows) & (c >= 0) & (c < sg.cols)
            cells = r[ok] * sg.cols + c[ok]
        if not len(self.seen) or not len(cells):
            return 0.0
        at = np.minimum(np.searchsorted(self.seen, cells), len(self.seen) - 1)
        return float(np.count_nonzero(self.seen[at] == cells)) / len(room.mask)

    def on_panorama(self, obs: Observation) -> None:
        occ = self.parts.perception.map
        pano = self.parts.perception.panorama
        if occ.grid is None:
            return
        self._add_seen(coverage_mask(occ, (obs.pose.x, obs.pose.y), self.d_cover,
                                     self.parts.config.exploration.seen_rays, pano.pose.yaw,
                                     pano.fov))

    def _glimpses_by_room(self) -> dict[str, list[ObjectInfo]]:
        out: dict[str, list[ObjectInfo]] = {}
        for info in self.parts.glimpses():
            rid = self.parts.builder.room_at(info.center[:2])
            if rid is not None:
                out.setdefault(rid, []).append(info)
        return out

    def on_graph(self, t: float, new_rooms: list[str], here: np.ndarray,
                 exploring: bool) -> bool:
        self.policy.glimpses = self._glimpses_by_room()
        builder = self.parts.builder
        g = builder.graph
        if self.policy.current != UNEXPLORED and (self.policy.current is None or
                                                  self.policy.current not in g.rooms):
            self.policy.current = builder.room_at(here)
        if self.parts.config.room_policy.passages and self._find_passages(t, g) and \
                self._room_query(t, here) is not None:
            return True
        if self.policy.current in g.rooms and g.rooms[self.policy.current].state == \
                "unvisited":
            g.set_room_state(self.policy.current, "exploring")
        if exploring and self.policy.on_news(g, new_rooms, here):
            self.parts.event(t, f"early stop: switch to {self.policy.current}")
            return True
        return False

    def _find_passages(self, t: float, g: SceneGraph) -> bool:
        """Mark the rooms that became passages covered (nothing in them is left to search
        that walking them does not show); True when the current room is one."""
        for rid, room in g.rooms.items():
            if rid in self.passages or room.state == "covered":
                continue
            doors = len(g.neighbours(rid))
            key = (len(room.mask), doors)
            if self._judged.get(rid) == key:
                continue
            self._judged[rid] = key
            if is_passage(room.polygon, doors):
                self.passages.add(rid)
                g.set_room_state(rid, "covered")
                self.parts.event(t, f"{rid} is a passage")
        return self.policy.current in self.passages

    def choose_target(self, t: float, here: np.ndarray) -> tuple[ObjectNode, str] | None:
        return self.parts.verified_target(t, here)

    def reached(self, waypoint: np.ndarray) -> None:
        """The coverage viewpoint just reached counts as having seen what the explorer
        expected it to (see ``InRoomExplorer``)."""
        if self._view is None or np.linalg.norm(self._view[0] - waypoint) > 1e-6:
            return
        grid = self.parts.perception.map.grid
        r, c = grid.to_index(self._view[1])
        ok = grid.contains(r, c)
        self._add_seen(r[ok] * grid.cols + c[ok])
        self._view = None

    def failed(self, waypoint: np.ndarray) -> None:
        self.explorer.reject(waypoint)

    def next_waypoint(self, t: float, here: np.ndarray) -> np.ndarray | None:
        parts = self.parts
        occ = parts.perception.map
        builder = parts.builder
        g = builder.graph
        covered = np.zeros(occ.grid.shape, dtype=bool)
        covered.flat[self.seen[(self.seen >= 0) & (self.seen < covered.size)]] = True
        if self.policy.current != UNEXPLORED:
            self._opening = None
        if self.policy.current == UNEXPLORED:
            ahead = self._into_unexplored(here)
            if ahead is not None:
                return ahead
            parts.event(t, "nothing left unexplored")
            self.policy.current = builder.room_at(here)
            if self.policy.current is None:
                self._room_query(t, here)
        for _ in range(len(g.rooms) + 1):
            rid = self.policy.current
            if rid is None or rid not in g.rooms:
                break
            room = g.rooms[rid]
            if rid in self.passages:
                if self._room_query(t, here) is None:
                    break
                continue
            mask = builder.dense_mask(room.mask, occ.grid)
            if builder.room_at(here) != rid and room.state == "unvisited":
                self._purpose = Phase.TRANSIT
                self._ahead = None
                return self._room_entry(room, mask)
            with parts.timed("explore"):
                plan = self.explorer.plan(occ.grid, occ.free(), occ.blocked(parts.body), mask,
                                          covered, here, self._supports(rid, occ.grid))
            if len(plan.waypoints):
                g.set_room_state(rid, "exploring")
                self._view = (plan.waypoints[0], plan.views[0])
                self._purpose = Phase.COVERAGE
                self._ahead = None
                return plan.waypoints[0]
            if room.state != "covered":
                parts.event(t, f"{rid} covered")
            g.set_room_state(rid, "covered")
            if self._room_query(t, here) is None:
                break
        ahead = self._into_unexplored(here) if self.policy.current == UNEXPLORED else None
        self._purpose = Phase.EXPLORE
        return ahead if ahead is not None else self._frontier(here)

    def _room_query(self, t: float, here: np.ndarray) -> str | None:
        """The policy's room query, told the robot's recent track, with its event; the room
        chosen (None when every room is covered)."""
        nxt = self.policy.choose_next(self.parts.builder.graph, here,
                                      np.asarray(self.parts.trajectory[-200:]))
        if nxt is not None:
            self.parts.event(t, f"room query: go to {nxt}")
        return nxt

    def _supports(self, rid: str, grid: GridSpec) -> np.ndarray | None:
        """For a small goal, the cells within ``SUPPORT_REACH`` of the tables, counters,
        desks and shelves seen in the room: the surface a cup stands on is looked at first.
        ``None`` for a goal too large to stand on one, or a room without any."""
        if self.d_cover >= self.parts.config.exploration.d_cover:
            return None
        out = None
        for obj in self.parts.builder.graph.objects_in(rid):
            if obj.category not in SUPPORTS:
                continue
            half = np.asarray(obj.size[:2]) / 2 + SUPPORT_REACH
            lo = grid.to_index(np.asarray(obj.center[:2]) - half)
            hi = grid.to_index(np.asarray(obj.center[:2]) + half)
            r0, r1 = sorted((int(lo[0]), int(hi[0])))
            c0, c1 = sorted((int(lo[1]), int(hi[1])))
            r0, c0 = max(r0, 0), max(c0, 0)
            if r0 >= grid.rows or c0 >= grid.cols or r1 < 0 or c1 < 0:
                continue
            out = np.zeros(grid.shape, dtype=bool) if out is None else out
            out[r0:r1 + 1, c0:c1 + 1] = True
        return out

    def phase(self, here: np.ndarray) -> Phase:
        """Coverage while in the room being covered; on the way to it, transit."""
        if self._purpose is Phase.COVERAGE and \
                self.parts.builder.room_at(here) != self.policy.current:
            return Phase.TRANSIT
        return self._purpose

    def _room_entry(self, room: RoomNode, mask: np.ndarray) -> np.ndarray:
        """The room's most open cell near its centroid: a safe first waypoint inside it."""
        occ = self.parts.perception.map
        clearance = distance_transform(~occ.occupied()) * occ.grid.resolution
        ok = mask & (clearance > self.parts.body.radius + 0.2)
        rr, cc = np.nonzero(ok if ok.any() else mask)
        xy = occ.grid.to_world(rr, cc)
        score = np.linalg.norm(xy - np.asarray(room.centroid), axis=1) - clearance[rr, cc]
        return xy[int(np.argmin(score))]

    def _into_unexplored(self, here: np.ndarray) -> np.ndarray | None:
        """The next waypoint into the unexplored (``_beyond``, or with ``opening_query``
        the opening the reasoner chose), walked as exploration."""
        self._purpose = Phase.EXPLORE
        at = self._chosen_opening(here) if self.parts.config.room_policy.opening_query \
            else None
        self._ahead = at if at is not None else self._beyond(here)
        return self._ahead

    def _chosen_opening(self, here: np.ndarray) -> np.ndarray | None:
        """The opening the reasoner chose (``choose_opening``), each open frontier cluster
        described by the objects and glimpses seen round it (``frontier_infos``): the
        question the semantic frontier asks at every step, asked once an opening."""
        parts = self.parts
        occ = parts.perception.map

        def ask(clusters: list[Frontier]) -> Frontier | None:
            cands = frontier_infos(clusters, list(parts.builder.graph.objects.values()),
                                   parts.glimpses(), occ.grid.resolution ** 2)
            choice = parts.reasoner.room_query(cands, parts.goal,
                                               np.asarray(parts.trajectory[-200:]))
            return {f"frontier_{f.id}": f for f in clusters}.get(choice.room_id)

        at, self._opening = choose_opening(occ.grid, occ.free(), occ.known(),
                                           occ.blocked(parts.body), here, parts.body.radius,
                                           self.explorer.near_rejected, self._opening, ask)
        return at

    def _beyond(self, here: np.ndarray) -> np.ndarray | None:
        """Where the map opens onto unknown space nearest the robot (``open_frontier``), or
        the place the robot is heading for there while it still does."""
        occ = self.parts.perception.map
        if occ.grid is None:
            return None
        return open_frontier(occ.grid, occ.free(), occ.known(), occ.occupied(), here,
                             self.parts.body.radius, self.explorer.near_rejected, self._ahead)

    def _frontier(self, here: np.ndarray) -> np.ndarray | None:
        """Frontier fallback (``nearest_frontier``), other than where the base autonomy
        already failed to go."""
        occ = self.parts.perception.map
        self._ahead = nearest_frontier(occ.grid, occ.free(), occ.known(), occ.occupied(), here,
                                       self.parts.body.radius, self.explorer.near_rejected,
                                       self._ahead)
        return self._ahead
