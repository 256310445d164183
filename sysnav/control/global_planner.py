"""Global paths on the robot's own map: a minimum-cost route over the inflated grid.

Uses scikit-image's ``MCP_Geometric`` (Dijkstra on a grid, in C, stopping at the goal).
Blocked cells inflated by the robot radius are impassable; unknown cells are passable at a
higher cost (optimistic exploration); cells near obstacles cost more, so paths keep to the
middle of corridors and doorways.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skimage.graph import MCP_Geometric

from sysnav.grid import GridSpec, distance_transform


ESCAPE_COST = 50.0


@dataclass(frozen=True)
class PlannerConfig:
    unknown_cost: float = 3.0
    clearance_weight: float = 2.0
    clearance_soft: float = 0.6
    margin: float = 0.05
    tight_margin: float = -0.08
    tight_weight: float = 40.0
    detour: float = 1.5
    window_margin: float = 8.0

    def limit(self, tight: bool) -> float:
        """The clearance beyond the radius below which a cell is impassable."""
        return min(self.tight_margin, self.margin) if tight else self.margin


def cost_grid(blocked: np.ndarray, known_free: np.ndarray, resolution: float, radius: float,
              cfg: PlannerConfig = PlannerConfig(), tight: bool = False
              ) -> tuple[np.ndarray, np.ndarray]:
    """Per-cell traversal cost (inf where the robot does not fit) and the clearance field.

    ``tight`` lets the robot into cells down to ``tight_margin``, at a cost that rises from
    nothing at ``margin`` to ``tight_weight`` at ``tight_margin``: among passages that all
    look tight on the map, the route takes the widest unless it is much longer (with one
    flat cost the shortest wins: a gap 2.5 cm wider than the robot over a door with 7 cm to
    spare a few metres further)."""
    clearance = distance_transform(~blocked) * resolution
    cost = np.where(known_free, 1.0, cfg.unknown_cost)
    soft = np.clip((cfg.clearance_soft - (clearance - radius)) / cfg.clearance_soft, 0.0, 1.0)
    cost = cost + cfg.clearance_weight * soft
    limit = cfg.limit(tight)
    if limit < cfg.margin:
        band = (radius + cfg.margin - clearance) / (cfg.margin - cfg.tight_margin)
        cost = cost + cfg.tight_weight * np.clip(band, 0.0, 1.0)
    cost[clearance <= radius + limit] = np.inf
    return cost, clearance


def plan_path(grid: GridSpec, blocked: np.ndarray, known_free: np.ndarray, start: np.ndarray,
              goal: np.ndarray, radius: float, cfg: PlannerConfig = PlannerConfig()
              ) -> np.ndarray | None:
    """World-frame waypoints (N x 2) from ``start`` to ``goal``, or None if there is no route.

    Planning runs in a window around the two points; a start inside the inflated zone (the
    robot brushed an obstacle) is allowed to leave it. When no route keeps ``margin`` clear,
    one more try inflates obstacles by the radius plus ``tight_margin`` (less than the
    radius): a doorway that one stray occupied cell narrows by a few centimetres is then
    still a route, and the local planner, which checks the real footprint against the live
    scan, decides whether the robot fits (its squeeze tier creeps through such gaps).

    The tight route is also taken when the roomy one costs ``detour`` times as much (checked
    only when the roomy path is that much longer than the straight line): a robot half-way
    into a gap with 6 cm to spare a side sees the gap's sides close in on the map, the roomy
    route turns into a long walk round, and the robot drives back out at every second
    replan. Tight cells cost extra (``tight_weight``),
    the more the narrower, so a tight route wins only where the way round is much longer,
    and a gap that the map shows narrower than the robot hardly ever.
    """
    roomy = _plan(grid, blocked, known_free, start, goal, radius, cfg)
    if cfg.tight_margin >= cfg.margin:
        return None if roomy is None else roomy[0]
    if roomy is not None and _length(roomy[0]) <= cfg.detour * float(np.linalg.norm(
            np.asarray(goal) - np.asarray(start))):
        return roomy[0]
    tight = _plan(grid, blocked, known_free, start, goal, radius, cfg, tight=True)
    if tight is None:
        return None if roomy is None else roomy[0]
    return tight[0] if roomy is None or cfg.detour * tight[1] < roomy[1] else roomy[0]


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _plan(grid: GridSpec, blocked: np.ndarray, known_free: np.ndarray, start: np.ndarray,
          goal: np.ndarray, radius: float, cfg: PlannerConfig, tight: bool = False
          ) -> tuple[np.ndarray, float] | None:
    """The route's waypoints and its cost, or None."""
    pts = np.vstack([start, goal])
    lo = pts.min(0) - cfg.window_margin
    hi = pts.max(0) + cfg.window_margin
    (r0, c0), (r1, c1) = [np.asarray(grid.to_index(p)) for p in (lo, hi)]
    r0, c0 = max(int(r0), 0), max(int(c0), 0)
    r1, c1 = min(int(r1) + 1, grid.rows), min(int(c1) + 1, grid.cols)
    sub = (slice(r0, r1), slice(c0, c1))
    cost, _ = cost_grid(blocked[sub], known_free[sub], grid.resolution, radius, cfg, tight)
    sr, sc = grid.to_index(start)
    gr, gc = grid.to_index(goal)
    s = (int(sr) - r0, int(sc) - c0)
    g = (int(gr) - r0, int(gc) - c0)
    shape = cost.shape
    if not (0 <= s[0] < shape[0] and 0 <= s[1] < shape[1] and 0 <= g[0] < shape[0]
            and 0 <= g[1] < shape[1]):
        return None
    g = _nearest_passable(cost, g, int(round(0.5 / grid.resolution)))
    if g is None:
        return None
    escape = int(np.ceil((radius + cfg.limit(tight)) / grid.resolution)) + 1
    cum, mcp = sweep_from(cost, s, escape, [g])
    if not np.isfinite(cum[g]):
        return None
    cells = np.asarray(mcp.traceback(g))
    xy = grid.to_world(cells[:, 0] + r0, cells[:, 1] + c0)
    xy[0] = start
    return xy, float(cum[g])


def sweep_from(cost: np.ndarray, start: tuple[int, int], escape: int,
               ends: list[tuple[int, int]] | None = None) -> tuple[np.ndarray, MCP_Geometric]:
    """Dijkstra path costs from ``start`` over ``cost`` (inf: impassable), stopping early
    once ``ends`` are reached, and the search for tracing paths back.

    A robot that brushed an obstacle starts inside the inflated zone; so that it may leave
    it, impassable cells within ``escape`` cells of the start cost ``ESCAPE_COST`` instead
    (``cost`` is changed in place). Shared by the global planner, the explorer's sweep and
    the frontier search, so all three agree on what is reachable."""
    r_lo, c_lo = max(start[0] - escape, 0), max(start[1] - escape, 0)
    patch = cost[r_lo:start[0] + escape + 1, c_lo:start[1] + escape + 1]
    patch[~np.isfinite(patch)] = ESCAPE_COST
    mcp = MCP_Geometric(np.where(np.isfinite(cost), cost, -1.0))
    cum, _ = mcp.find_costs([start], ends)
    return cum, mcp


def _nearest_passable(cost: np.ndarray, cell: tuple[int, int], reach: int
                      ) -> tuple[int, int] | None:
    """``cell`` if the robot fits there, else the nearest cell within ``reach`` where it does
    (a waypoint on the edge of the inflated zone is moved, not refused)."""
    if np.isfinite(cost[cell]):
        return cell
    r0, c0 = max(cell[0] - reach, 0), max(cell[1] - reach, 0)
    win = np.isfinite(cost[r0:cell[0] + reach + 1, c0:cell[1] + reach + 1])
    if not win.any():
        return None
    rr, cc = np.nonzero(win)
    k = int(np.argmin((rr + r0 - cell[0]) ** 2 + (cc + c0 - cell[1]) ** 2))
    return int(rr[k] + r0), int(cc[k] + c0)
