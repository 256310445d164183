"""Episodes (``sysnav-episodes/1``): reading, writing, and making them from worlds.

The maker draws goals of four kinds (a plain category, an attribute, a relation, a room) and
lists in ``target_ids`` every instance that satisfies the goal in truth, then draws a start for
the paper's difficulty levels: easy (a target in the start room and in view), medium (start
room, out of view), hard (no target in the start room).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from scipy import ndimage

from sysnav.embodiments import Embodiment, get_embodiment
from sysnav.grid import GridSpec
from sysnav.jsonio import Reader, read_json, write_json
from sysnav.sim.scoring import EpisodeScorer
from sysnav.sim.simulator import WorldScene
from sysnav.sim.truth import (Traversability, body_traversability, footprint_distance,
                              traversability, visible_from)
from sysnav.sim.world import World, WorldObject
from sysnav.sim.world_io import load_world
from sysnav.types import Constraint, Goal
from sysnav.vocabulary import category

EPISODES_FORMAT = "sysnav-episodes/1"
DIFFICULTIES = ("easy", "medium", "hard")
# The local planner's tightest margin (``LocalPlannerConfig.centre_margin``): the least room
# a drawn start's way to its goal leaves each side of the robot.
SNUG_MARGIN = 0.025
TIME_LIMITS = {"easy": 180.0, "medium": 240.0, "hard": 240.0}
NEAR_DISTANCE = 1.0
GOAL_KINDS = ("plain", "attribute", "relation", "room")


@dataclass
class Episode:
    id: str
    world: str
    start: tuple[float, float, float]
    goal: str
    target_ids: list[str]
    time_limit_s: float = 240.0
    difficulty: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def world_path(self, base: Path) -> Path:
        p = Path(self.world)
        return p if p.is_absolute() else (base / p)


def load_episodes(path: str | Path) -> list[Episode]:
    rd = Reader(str(path))
    doc = read_json(path)
    rd.check_format(doc, EPISODES_FORMAT)
    out = []
    seen: set[str] = set()
    for i, e in enumerate(rd.array(rd.field(doc, "episodes", "$"), "$.episodes")):
        p = f"$.episodes[{i}]"
        e = rd.obj(e, p)
        eid = rd.string(rd.field(e, "id", p), f"{p}.id")
        if eid in seen:
            raise rd.fail(f"{p}.id", f"duplicate episode id {eid!r}")
        seen.add(eid)
        world = rd.string(rd.field(e, "world", p), f"{p}.world")
        start = rd.vector(rd.field(e, "start", p), f"{p}.start", 3)
        goal = rd.string(rd.field(e, "goal", p), f"{p}.goal")
        targets = rd.array(e.get("target_ids", []), f"{p}.target_ids")
        for j, t in enumerate(targets):
            rd.string(t, f"{p}.target_ids[{j}]")
        limit = rd.number(e.get("time_limit_s", 240.0), f"{p}.time_limit_s", positive=True)
        diff = e.get("difficulty")
        if diff is not None and diff not in DIFFICULTIES:
            raise rd.fail(f"{p}.difficulty", f"expected one of {', '.join(DIFFICULTIES)}, "
                                             f"got {diff!r}")
        known = {"id", "world", "start", "goal", "target_ids", "time_limit_s", "difficulty"}
        out.append(Episode(eid, world, start, goal, list(targets), limit, diff,
                           {k: v for k, v in e.items() if k not in known}))
    return out


def save_episodes(episodes: list[Episode], path: str | Path) -> None:
    eps = []
    for e in episodes:
        d: dict[str, Any] = {"id": e.id, "world": e.world, "start": [round(v, 4) for v in e.start],
                             "goal": e.goal, "target_ids": e.target_ids,
                             "time_limit_s": e.time_limit_s}
        if e.difficulty:
            d["difficulty"] = e.difficulty
        d.update(e.extra)
        eps.append(d)
    write_json(path, {"format": EPISODES_FORMAT, "episodes": eps})


def _phrase(name: str) -> str:
    return name.replace("_", " ")


@dataclass(frozen=True)
class GoalSpec:
    """A goal as the maker knows it: the text and the truth predicate behind it."""

    text: str
    kind: str
    targets: tuple[str, ...]
    category: str = ""


def objects_near(a: WorldObject, b: WorldObject) -> bool:
    """Two objects are near when either footprint comes within ``NEAR_DISTANCE`` of the other."""
    return bool(footprint_distance(a, b.corners_xy()).min() <= NEAR_DISTANCE
                or footprint_distance(b, a.corners_xy()).min() <= NEAR_DISTANCE)


class GoalTruth:
    """The truth behind goal constraints: one definition for the episode maker, free-form
    ``sysnav run`` goals and the oracle."""

    def __init__(self, world: World) -> None:
        self.objects = world.object_by_id()
        self.rooms = world.room_by_id()
        self.by_category: dict[str, list[WorldObject]] = {}
        for o in world.objects:
            self.by_category.setdefault(o.category, []).append(o)

    def holds(self, o: WorldObject, c: Constraint) -> bool:
        if c.kind == "attribute":
            value = o.color if c.relation in (None, "color") else o.attributes.get(c.relation)
            return value == c.value
        if c.kind == "room":
            return o.room is not None and self.rooms[o.room].type == c.value
        others = self.by_category.get(c.value, [])
        if c.relation == "on":
            return o.support is not None and self.objects[o.support].category == c.value
        if c.relation == "under":
            return any(b.support == o.id for b in others)
        if c.relation in ("near", "next_to"):
            return any(objects_near(o, b) for b in others if b.id != o.id)
        return False

    def targets(self, goal: Goal) -> list[str]:
        """Every instance of the goal's category, or of the category the user's own word
        names (``sysnav.vocabulary``), that meets all its constraints."""
        names = dict.fromkeys(category(n) for n in goal.names)
        return [o.id for n in names for o in self.by_category.get(n, [])
                if all(self.holds(o, c) for c in goal.constraints)]


def goal_candidates(world: World) -> dict[str, list[GoalSpec]]:
    """Every goal the world supports, by kind, with its exact target set.

    Constraint goals are kept only where the constraint discriminates: some instances of the
    category meet it and some do not (otherwise it is a plain goal in disguise).
    """
    truth = GoalTruth(world)
    out: dict[str, list[GoalSpec]] = {k: [] for k in GOAL_KINDS}

    def add(kind: str, text: str, c: Constraint | None, pool: list[WorldObject]) -> None:
        chosen = pool if c is None else [o for o in pool if truth.holds(o, c)]
        if chosen and (kind == "plain" or len(chosen) < len(pool)) and \
                (kind != "relation" or c.relation == "on" or len(chosen) <= 3):
            out[kind].append(GoalSpec(text, kind, tuple(sorted(o.id for o in chosen)),
                                      chosen[0].category))

    for cat, pool in sorted(truth.by_category.items()):
        add("plain", cat, None, pool)
        for colour in sorted({o.color for o in pool if o.color}):
            add("attribute", f"{cat}, {colour}", Constraint("attribute", colour, "color"), pool)
        supports = sorted({truth.objects[o.support].category for o in pool if o.support})
        for sup in supports:
            add("relation", f"{cat}, on the {_phrase(sup)}", Constraint("relation", sup, "on"),
                pool)
        for other in sorted(truth.by_category):
            if other != cat and other not in supports:
                add("relation", f"{cat}, near the {_phrase(other)}",
                    Constraint("relation", other, "near"), pool)
        for rtype in sorted({truth.rooms[o.room].type for o in pool if o.room}):
            if rtype not in ("unknown", "corridor"):
                add("room", f"{cat}, in the {_phrase(rtype)}", Constraint("room", rtype), pool)
    return out


class EpisodeMaker:
    """Draws episodes from worlds with an explicit generator: a seed reproduces the file."""

    def __init__(self, embodiment: Embodiment | str = "wheeled") -> None:
        self.body = get_embodiment(embodiment) if isinstance(embodiment, str) else embodiment
        self._trav: dict[str, Traversability] = {}
        self._snug: dict[str, tuple[np.ndarray, GridSpec]] = {}
        self._goal_parts: dict[tuple[str, tuple[str, ...]], set[int]] = {}

    def _starts(self, scene: WorldScene, trav: Traversability
                ) -> tuple[np.ndarray, np.ndarray]:
        """Candidate start cells (the main free component, off walls) and their rooms."""
        inner = trav.largest_component() & (trav.clearance > self.body.radius + 0.15)
        rows, cols = np.nonzero(inner)
        xy = trav.grid.to_world(rows, cols)
        room_of = np.full(len(xy), "", dtype=object)
        for room in scene.world.rooms:
            room_of[shapely.contains_xy(room.shape, xy[:, 0], xy[:, 1])] = room.id
        return xy, room_of.astype(str)

    def make(self, worlds: list[tuple[str, World]], n: int, seed: int,
             difficulties: tuple[str, ...] = DIFFICULTIES,
             kinds: tuple[str, ...] = GOAL_KINDS, id_prefix: str | None = None,
             categories: tuple[str, ...] | None = None, balanced: bool = False
             ) -> list[Episode]:
        """``n`` episodes, cycling over the worlds; ``categories`` restricts the goal
        categories (a benchmark's fixed list, e.g. HM3D's six).

        ``balanced`` (what suites use) takes difficulties in turn and, within a world, a goal
        of a category drawn least so far: otherwise the easy-to-draw cases crowd out medium
        episodes and rare categories.
        """
        rng = np.random.default_rng(seed)
        prepared = []
        for ref, world in worlds:
            scene = WorldScene(world)
            trav = self._trav[ref] = body_traversability(world, self.body)
            snug = traversability(world, self.body.radius + SNUG_MARGIN, 0.025,
                                  self.body.height, self.body.step_height)
            self._snug[ref] = (ndimage.label(snug.free, structure=np.ones((3, 3)))[0],
                               snug.grid)
            starts, start_rooms = self._starts(scene, trav)
            goals = goal_candidates(world)
            if categories is not None:
                goals = {k: [g for g in v if g.category in categories] for k, v in goals.items()}
            prepared.append((ref, world, scene, starts, start_rooms, goals))
        episodes: list[Episode] = []
        used: dict[str, int] = {}
        attempts = fails = shift = 0
        while len(episodes) < n and attempts < n * 40:
            attempts += 1
            if fails >= 8:  # this world cannot give this case: the next world tries
                shift, fails = shift + 1, 0
            ref, world, scene, starts, start_rooms, goals = prepared[(len(episodes) + shift) %
                                                                     len(prepared)]
            kind = str(rng.choice(kinds))
            if not goals.get(kind):
                continue
            pool = goals[kind]
            if balanced and fails < 3:
                least = min(used.get(g.category, 0) for g in pool)
                pool = [g for g in pool if used.get(g.category, 0) == least]
            spec = pool[int(rng.integers(len(pool)))]
            difficulty = (difficulties[len(episodes) % len(difficulties)] if balanced
                          else str(rng.choice(difficulties)))
            ep = self._draw_start(rng, ref, world, scene, starts, start_rooms, spec, difficulty,
                                  len(episodes), id_prefix)
            if ep is None:
                fails += 1
                continue
            fails = 0
            episodes.append(ep)
            used[spec.category] = used.get(spec.category, 0) + 1
        if len(episodes) < n:
            raise RuntimeError(f"could only draw {len(episodes)} of {n} episodes from these "
                               f"worlds")
        return episodes

    def _feasible(self, ref: str, scene: WorldScene, spec: GoalSpec, start: np.ndarray
                  ) -> bool:
        """Whether the scorer has a pose this body can reach from ``start`` within reach and
        in view of a target: a book lying on top of a 1.96 m bookshelf is seen from no pose
        within 1 m of it, and no agent can succeed. The way there must leave ``SNUG_MARGIN``
        to spare (judged on a 2.5 cm grid): a start in a pocket behind a wardrobe whose one
        way out is 0.62 m wide is no start for a 0.6 m robot."""
        key = (ref, tuple(spec.targets))
        if key not in self._goal_parts:
            scorer = EpisodeScorer(scene, self.body, list(spec.targets), trav=self._trav[ref])
            rows, cols = np.nonzero(scorer.success_mask())
            labels, grid = self._snug[ref]
            r, c = grid.to_index(scorer.trav.grid.to_world(rows, cols))
            inside = grid.contains(r, c)
            self._goal_parts[key] = set(np.unique(labels[r[inside], c[inside]])) - {0}
        labels, grid = self._snug[ref]
        r, c = grid.to_index(np.asarray(start, dtype=float))
        return bool(grid.contains(r, c)) and int(labels[r, c]) in self._goal_parts[key]

    def _draw_start(self, rng: np.random.Generator, ref: str, world: World, scene: WorldScene,
                    starts: np.ndarray, start_rooms: np.ndarray, spec: GoalSpec,
                    difficulty: str, k: int, id_prefix: str | None) -> Episode | None:
        objs = world.object_by_id()
        targets = [objs[t] for t in spec.targets]
        target_rooms = {t.room for t in targets}
        if difficulty == "hard":
            pool = np.flatnonzero(~np.isin(start_rooms, list(target_rooms)) & (start_rooms != ""))
        else:
            pool = np.flatnonzero(np.isin(start_rooms, list(target_rooms)))
        if pool.size == 0:
            return None
        pick = rng.choice(pool, size=min(pool.size, 64), replace=False)
        eyes = np.column_stack([starts[pick], np.full(len(pick), self.body.camera_height)])
        seen = np.zeros(len(pick), dtype=bool)
        for t in targets:
            seen |= visible_from(scene.caster, t, eyes)
        if difficulty == "easy":
            ok = seen
        elif difficulty == "medium":
            ok = ~seen
        else:
            ok = np.ones(len(pick), dtype=bool)
        near = np.zeros(len(pick), dtype=bool)
        for t in targets:
            near |= footprint_distance(t, starts[pick]) <= 1.5
        ok &= ~near
        if not ok.any():
            return None
        i = int(pick[np.flatnonzero(ok)[0]])
        if not self._feasible(ref, scene, spec, starts[i]):
            return None
        yaw = float(rng.uniform(-math.pi, math.pi))
        name = id_prefix or Path(ref).stem
        return Episode(f"{name}-{k:04d}", ref, (round(float(starts[i, 0]), 3),
                                                 round(float(starts[i, 1]), 3), round(yaw, 4)),
                       spec.text, list(spec.targets), TIME_LIMITS[difficulty], difficulty,
                       {"goal_kind": spec.kind, "category": spec.category})


def make_episodes_file(world_files: list[str | Path], n: int, seed: int, out: str | Path,
                       embodiment: str = "wheeled",
                       difficulties: tuple[str, ...] = DIFFICULTIES,
                       kinds: tuple[str, ...] = GOAL_KINDS) -> list[Episode]:
    """Make ``n`` episodes over the worlds and write them, with world paths relative to
    ``out``'s folder so that the pair can be moved together."""
    out = Path(out)
    base = out.resolve().parent
    worlds = []
    for wf in world_files:
        wf = Path(wf)
        rel = os.path.relpath(wf.resolve(), base)
        worlds.append((rel, load_world(wf)))
    episodes = EpisodeMaker(embodiment).make(worlds, n, seed, difficulties, kinds)
    save_episodes(episodes, out)
    return episodes


DEMO_SEED = 11


def demo_episode(embodiment: str = "wheeled") -> tuple[World, Episode]:
    """``sysnav demo``'s episode (and the benchmark's): a hard one in a built-in apartment."""
    from sysnav.sim.generator import generate_world

    world = generate_world("apartment", DEMO_SEED, 7)
    ep = EpisodeMaker(embodiment).make([("builtin-apartment", world)], 3, DEMO_SEED,
                                       difficulties=("hard",), kinds=("plain",))[2]
    return world, ep
