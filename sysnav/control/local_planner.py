"""The local planner: precomputed path primitives checked against the local obstacle map.

As in the CMU local planner, a fixed set of short paths (headings x curvatures, in the robot
frame) is computed once, together with a table of which grid cells each path's swept footprint
covers and at what distance along the path. At run time the occupied cells around the robot
are rotated into the robot frame and one sparse product gives, for every path, how far it runs
free. The planner takes the free path that best approaches the carrot point, preferring
straighter paths and clearance, and reports none when every path is blocked.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from sysnav.embodiments import Embodiment


@dataclass(frozen=True)
class LocalPlannerConfig:
    length: float = 2.5
    step: float = 0.1
    headings: int = 72
    curvatures: tuple[float, ...] = (-0.8, -0.4, 0.0, 0.4, 0.8)
    cell: float = 0.05
    margin: float = 0.06
    squeeze_margin: float = 0.04
    centre_margin: float = 0.025
    centre_shift: float = 0.08
    centre_step: float = 0.02
    forward_cone: float = math.radians(75)


@dataclass
class LocalPlan:
    path: np.ndarray
    free_length: float
    clearance: float
    index: int
    squeeze: bool = False
    margin: float | None = None


@dataclass(frozen=True)
class _Primitives:
    paths: np.ndarray
    curvature: np.ndarray
    s: np.ndarray
    half: float
    side: int
    table: sparse.csr_matrix
    n: int


@functools.lru_cache(maxsize=16)
def _primitives(holonomic: bool, radius: float, cfg: LocalPlannerConfig) -> _Primitives:
    """The path set and its swept-cell table: seconds to build, so built once per body shape
    and shared by every planner (an evaluation makes one per episode)."""
    n = int(round(cfg.length / cfg.step))
    s = np.arange(1, n + 1) * cfg.step
    paths, curv = [], []
    for k in range(cfg.headings):
        h = -math.pi + 2 * math.pi * k / cfg.headings
        if not holonomic and abs(h) > cfg.forward_cone:
            continue
        for kappa in cfg.curvatures:
            if abs(kappa) < 1e-9:
                x, y = s * math.cos(h), s * math.sin(h)
            else:
                th = h + kappa * s
                x = (np.sin(th) - math.sin(h)) / kappa
                y = (math.cos(h) - np.cos(th)) / kappa
            paths.append(np.stack([x, y], axis=1))
            curv.append(abs(kappa))
    all_paths = np.asarray(paths)
    half = cfg.length + radius + cfg.margin + cfg.cell
    side = int(math.ceil(2 * half / cfg.cell))
    reach = radius + cfg.margin
    r = int(math.ceil(reach / cfg.cell))
    off = np.stack(np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij"),
                   axis=-1).reshape(-1, 2)
    ci = np.floor((all_paths + half) / cfg.cell).astype(int)
    cand = ci[:, :, None, :] + off[None, None]
    centres = (cand + 0.5) * cfg.cell - half
    keep = (np.linalg.norm(centres - all_paths[:, :, None, :], axis=-1) <= reach) & \
        ((cand >= 0) & (cand < side)).all(axis=-1)
    path_idx, point_idx, _ = np.nonzero(keep)
    hit = cand[keep]
    key = path_idx * (side * side) + hit[:, 1] * side + hit[:, 0]
    # np.nonzero runs path by path and point by point, so a cell's first occurrence is the
    # nearest point along its path that sweeps it.
    keys, first = np.unique(key, return_index=True)
    table = sparse.csr_matrix(((n - point_idx[first]).astype(np.float32),
                               (keys // (side * side), keys % (side * side))),
                              shape=(len(all_paths), side * side))
    curvature = np.asarray(curv)
    for arr in (all_paths, curvature, s):
        arr.flags.writeable = False
    return _Primitives(all_paths, curvature, s, half, side, table, n)


class LocalPlanner:
    def __init__(self, body: Embodiment, cfg: LocalPlannerConfig = LocalPlannerConfig()) -> None:
        self.body = body
        self.cfg = cfg
        prim = _primitives(body.holonomic, body.radius, cfg)
        self.paths, self.curvature, self.s = prim.paths, prim.curvature, prim.s
        self.half, self.side, self.table, self.n = prim.half, prim.side, prim.table, prim.n
        self.tree: cKDTree | None = None

    def free_lengths(self, points: np.ndarray, pose_xy: np.ndarray, yaw: float) -> np.ndarray:
        """How many path points of each primitive are collision-free from the start, for
        obstacle points (N x 2) in the world frame."""
        c, s = math.cos(-yaw), math.sin(-yaw)
        rel = (points - pose_xy) @ np.array([[c, -s], [s, c]]).T if len(points) else points
        return self.free_lengths_local(rel)

    def path_free_length(self, path: np.ndarray, tree: cKDTree | None,
                         margin: float | None = None) -> int:
        """How many points of a robot-frame path keep the robot clear of the obstacles."""
        if tree is None or len(path) == 0:
            return len(path)
        reach = self.body.radius + (self.cfg.margin if margin is None else margin)
        d, _ = tree.query(path, distance_upper_bound=reach)
        hit = np.isfinite(d)
        return int(np.argmax(hit)) if hit.any() else len(path)

    def plan(self, points: np.ndarray, pose_xy: np.ndarray, yaw: float, carrot: np.ndarray,
             guide: np.ndarray | None = None) -> LocalPlan | None:
        """The best free path toward ``carrot`` (world frame), or None if all are blocked.

        ``guide`` is the global path ahead (world frame); when its first stretch is free it is
        taken as it is (it threads doorways through their middle better than any primitive),
        else, if it clears the robot by the smaller ``squeeze_margin`` (a tight doorway, a gap
        between furniture), it is taken at creep speed (``squeeze``); else the guide moved
        sideways into the middle of the space (``centred``) is, at creep speed, if it clears
        the robot by ``centre_margin``; otherwise the best primitive is. A path in the middle
        of a gap is as far from both sides as the gap allows, so its margin has only the
        scan's noise to cover, not the path's offset; the plan carries the margin it was
        checked with for ``safe_target``.
        """
        c, s = math.cos(-yaw), math.sin(-yaw)
        rot = np.array([[c, -s], [s, c]])
        rel_pts = (points - pose_xy) @ rot.T if len(points) else np.zeros((0, 2))
        near = rel_pts[(np.abs(rel_pts[:, 0]) < self.half) & (np.abs(rel_pts[:, 1]) < self.half)]
        # Built for one step's queries: an unbalanced tree builds in half the time and gives
        # the same distances.
        tree = cKDTree(near, balanced_tree=False, compact_nodes=False) if len(near) else None
        self.tree = tree
        goal = rot @ (carrot - pose_xy)
        dist_goal = float(np.linalg.norm(goal))
        need = int(min(self.n, max(3, math.ceil(min(dist_goal, 1.2) / self.cfg.step))))
        if guide is not None and len(guide) >= 2:
            g = (guide - pose_xy) @ rot.T
            seg = np.linalg.norm(np.diff(g, axis=0), axis=1)
            arc = np.concatenate([[0.0], np.cumsum(seg)])
            keep = arc <= self.cfg.length
            if keep.sum() >= 2:
                end = min(arc[keep][-1], self.cfg.length)
                samples = np.arange(self.cfg.step, end + 1e-9, self.cfg.step)
                if not len(samples) and end > 1e-6:
                    # The goal nearer than one step: the guide's end, else the primitives
                    # (which must run free further than that) point away from a counter
                    # the goal stands in front of, and the robot dithers at one step off.
                    samples = np.array([end])
                if len(samples):
                    gp = np.stack([np.interp(samples, arc, g[:, 0]),
                                   np.interp(samples, arc, g[:, 1])], axis=1)
                    free = self.path_free_length(gp, tree)
                    if free >= min(len(gp), need):
                        return LocalPlan(gp[:free], free * self.cfg.step,
                                         self._clearance(gp[:free], tree), -1)
                    free = self.path_free_length(gp, tree, self.cfg.squeeze_margin)
                    if free >= min(len(gp), need):
                        return LocalPlan(gp[:free], free * self.cfg.step,
                                         self._clearance(gp[:free], tree), -1, squeeze=True)
                    mid = self.centred(gp, tree)
                    free = self.path_free_length(mid, tree, self.cfg.centre_margin)
                    if free >= min(len(mid), need):
                        return LocalPlan(mid[:free], free * self.cfg.step,
                                         self._clearance(mid[:free], tree), -1, squeeze=True,
                                         margin=self.cfg.centre_margin)
        free = self.free_lengths_local(near)
        ok = free >= need
        if not ok.any():
            return None
        d = np.linalg.norm(self.paths - goal, axis=2)
        k = np.arange(self.n)[None, :]
        d = np.where(k < free[:, None], d, np.inf)
        score = d.min(axis=1) + 0.15 * self.curvature + 0.3 * (1 - free / self.n)
        score[~ok] = np.inf
        i = int(np.argmin(score))
        stop = int(np.argmin(d[i])) + 1
        path = self.paths[i, :max(stop, 1)]
        return LocalPlan(path, free[i] * self.cfg.step, self._clearance(path, tree), i)

    def centred(self, path: np.ndarray, tree: cKDTree | None) -> np.ndarray:
        """``path`` (robot frame) moved sideways, point by point, by up to ``centre_shift``
        toward the middle of the space around it, the shift changing by at most
        ``centre_step`` from one point to the next (a dynamic programme over the shifts).

        The global path runs through the centres of 5 cm cells on a map whose walls read a
        few centimetres thick, so in a gap with 5 cm to spare a side it can pass 2.5 cm off
        the middle and fail the squeeze margin, and the robot turns at the mouth of the gap
        until it is declared stuck.
        Each shifted point scores its clearance up to the normal margin, so where there is
        room the path stays where it was."""
        if tree is None or len(path) < 2:
            return path
        cfg = self.cfg
        k = int(round(cfg.centre_shift / cfg.centre_step))
        shifts = np.arange(-k, k + 1) * cfg.centre_step
        tangent = np.gradient(path, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        cand = path[:, None, :] + shifts[None, :, None] * normal[:, None, :]
        d = tree.query(cand.reshape(-1, 2))[0].reshape(len(path), len(shifts))
        gain = np.minimum(d, self.body.radius + cfg.margin) - 1e-3 * np.abs(shifts)[None]
        total = gain[0].copy()
        back = np.zeros((len(path), len(shifts)), dtype=int)
        idx = np.arange(len(shifts))
        for i in range(1, len(path)):
            prev = np.stack([np.roll(total, 1), total, np.roll(total, -1)])
            prev[0, 0] = prev[2, -1] = -np.inf
            best = np.argmax(prev, axis=0)
            back[i] = idx + best - 1
            total = prev[best, idx] + gain[i]
        pick = np.zeros(len(path), dtype=int)
        pick[-1] = int(np.argmax(total))
        for i in range(len(path) - 1, 0, -1):
            pick[i - 1] = back[i, pick[i]]
        return cand[np.arange(len(path)), pick]

    def safe_target(self, path: np.ndarray, lookahead: float, squeeze: bool,
                    margin: float | None = None) -> np.ndarray:
        """The follower's target on a robot-frame ``path`` from the last ``plan``: the
        lookahead point, brought nearer while the straight line to it (which the follower
        drives, cutting the path's bends) would pass closer to an obstacle than the margin
        allows (``margin`` when given, else the squeeze or normal one), or, for a robot
        already inside the margin, closer than it is now.

        Without this the chord to a lookahead point past a door jamb clipped the jamb's end
        although every point of the path itself kept its margin (hard episodes 2015, 2022)."""
        if not len(path):
            return np.zeros(2)
        d = np.linalg.norm(path, axis=1)
        k = int(np.argmax(d >= lookahead)) if (d >= lookahead).any() else len(path) - 1
        if self.tree is None:
            return path[k]
        if margin is None:
            margin = self.cfg.squeeze_margin if squeeze else self.cfg.margin
        reach = self.body.radius + margin
        need = min(reach, float(self.tree.query(np.zeros(2))[0])) - 1e-3
        cands = np.arange(k, -1, -1)
        f = np.linspace(0.0, 1.0, 12)[1:]
        chords = (path[cands][:, None, :] * f[None, :, None]).reshape(-1, 2)
        gap = self.tree.query(chords)[0].reshape(len(cands), len(f)).min(axis=1)
        ok = np.nonzero(gap >= need)[0]
        return path[cands[ok[0]]] if len(ok) else path[0]

    def _clearance(self, path: np.ndarray, tree: cKDTree | None) -> float:
        if tree is None or len(path) == 0:
            return 3.0
        d, _ = tree.query(path)
        return float(np.min(d))

    def free_lengths_local(self, rel_points: np.ndarray) -> np.ndarray:
        """``free_lengths`` for points already in the robot frame."""
        if len(rel_points) == 0:
            return np.full(len(self.paths), self.n)
        ix = np.floor((rel_points[:, 0] + self.half) / self.cfg.cell).astype(int)
        iy = np.floor((rel_points[:, 1] + self.half) / self.cfg.cell).astype(int)
        ok = (ix >= 0) & (ix < self.side) & (iy >= 0) & (iy < self.side)
        idx = np.unique(iy[ok] * self.side + ix[ok])
        hits = self.table[:, idx]
        worst = np.asarray(hits.max(axis=1).todense()).ravel() if len(idx) else \
            np.zeros(len(self.paths))
        return np.where(worst > 0, self.n - worst, self.n).astype(int)
