"""Floor plans: a footprint tiled by axis-aligned cells, cells grouped into rooms, and links.

A plan is turned into rooms, whole wall segments and doors by one generic step
(``plan_to_structure``), so apartments and corridor buildings share every line of geometry.
Walls lie on the boundaries between cells of different rooms and on the outer boundary; cells
of one room (an L-shaped room is two cells) have no wall between them. An ``opening`` link is a
full-height, wall-wide door: the open-plan kitchen that flows into the living room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

from sysnav.sim.world import Door, Room, Wall

SNAP = 0.1


@dataclass(frozen=True)
class Rect:
    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @property
    def w(self) -> float:
        return self.xmax - self.xmin

    @property
    def h(self) -> float:
        return self.ymax - self.ymin

    @property
    def area(self) -> float:
        return self.w * self.h


@dataclass
class Link:
    """A door (or a wall-wide ``opening``) between rooms ``a`` and ``b``; ``width`` sets an
    opening narrower than its wall (a hallway's end), ``corner`` puts a door by a corner."""

    a: int
    b: int
    kind: str = "door"
    count: int = 1
    width: float | None = None
    corner: bool = False


@dataclass
class Plan:
    cells: list[Rect]
    cell_room: list[int]
    room_types: list[str]
    links: list[Link] = field(default_factory=list)
    exterior_thickness: float = 0.2
    interior_thickness: float = 0.12
    door_width: float = 0.9


@dataclass(frozen=True)
class Shared:
    """A stretch of boundary shared by two cells: the line ``axis = coord`` from lo to hi."""

    axis: str
    coord: float
    lo: float
    hi: float

    @property
    def length(self) -> float:
        return self.hi - self.lo


def snap(v: float, step: float = SNAP) -> float:
    return round(round(v / step) * step, 3)


def shared_edge(a: Rect, b: Rect, eps: float = 1e-6) -> Shared | None:
    """The boundary two touching cells share, if it has positive length."""
    for axis, (a_hi, b_lo, a_lo, b_hi) in (("x", (a.xmax, b.xmin, a.xmin, b.xmax)),
                                           ("y", (a.ymax, b.ymin, a.ymin, b.ymax))):
        for line in ((a_hi, b_lo), (b_hi, a_lo)):
            if abs(line[0] - line[1]) < eps:
                if axis == "x":
                    lo, hi = max(a.ymin, b.ymin), min(a.ymax, b.ymax)
                else:
                    lo, hi = max(a.xmin, b.xmin), min(a.xmax, b.xmax)
                if hi - lo > eps:
                    return Shared(axis, round(line[0], 3), round(lo, 3), round(hi, 3))
    return None


def _merge(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if out and lo <= out[-1][1] + 1e-6:
            out[-1][1] = max(out[-1][1], hi)
        else:
            out.append([lo, hi])
    return [(a, b) for a, b in out]


def _subtract(intervals: list[tuple[float, float]], cut: list[tuple[float, float]]
              ) -> list[tuple[float, float]]:
    out = []
    for lo, hi in intervals:
        pieces = [(lo, hi)]
        for clo, chi in cut:
            nxt = []
            for plo, phi in pieces:
                if chi <= plo + 1e-6 or clo >= phi - 1e-6:
                    nxt.append((plo, phi))
                    continue
                if clo > plo + 1e-6:
                    nxt.append((plo, clo))
                if chi < phi - 1e-6:
                    nxt.append((chi, phi))
            pieces = nxt
        out.extend(pieces)
    return out


def room_adjacency(plan: Plan) -> dict[tuple[int, int], list[Shared]]:
    """Shared boundaries between rooms (keys ordered a < b)."""
    adj: dict[tuple[int, int], list[Shared]] = {}
    for i, a in enumerate(plan.cells):
        for j in range(i + 1, len(plan.cells)):
            ra, rb = plan.cell_room[i], plan.cell_room[j]
            if ra == rb:
                continue
            s = shared_edge(a, plan.cells[j])
            if s is not None:
                adj.setdefault((min(ra, rb), max(ra, rb)), []).append(s)
    return adj


def room_polygon(plan: Plan, room: int) -> Polygon:
    shape = unary_union([box(c.xmin, c.ymin, c.xmax, c.ymax)
                         for c, r in zip(plan.cells, plan.cell_room) if r == room])
    if not isinstance(shape, Polygon):
        raise ValueError(f"room {room} is not one polygon")
    return shapely.geometry.polygon.orient(shape.simplify(0.0), 1.0)


def plan_walls(plan: Plan) -> list[Wall]:
    """Whole wall segments: every cell edge, less the edges between cells of one room."""
    lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for c in plan.cells:
        lines.setdefault(("x", round(c.xmin, 3)), []).append((c.ymin, c.ymax))
        lines.setdefault(("x", round(c.xmax, 3)), []).append((c.ymin, c.ymax))
        lines.setdefault(("y", round(c.ymin, 3)), []).append((c.xmin, c.xmax))
        lines.setdefault(("y", round(c.ymax, 3)), []).append((c.xmin, c.xmax))
    inner: dict[tuple[str, float], list[tuple[float, float]]] = {}
    between: dict[tuple[str, float], list[tuple[float, float]]] = {}
    for i, a in enumerate(plan.cells):
        for j in range(i + 1, len(plan.cells)):
            s = shared_edge(a, plan.cells[j])
            if s is None:
                continue
            target = inner if plan.cell_room[i] == plan.cell_room[j] else between
            target.setdefault((s.axis, s.coord), []).append((s.lo, s.hi))
    walls = []
    for (axis, coord), ivs in sorted(lines.items()):
        for lo, hi in _merge(_subtract(_merge(ivs), _merge(inner.get((axis, coord), [])))):
            interior = _merge(between.get((axis, coord), []))
            is_interior = any(blo <= lo + 1e-6 and bhi >= hi - 1e-6 for blo, bhi in interior)
            thick = plan.interior_thickness if is_interior else plan.exterior_thickness
            if axis == "x":
                walls.append(Wall((coord, round(lo, 3)), (coord, round(hi, 3)), thick))
            else:
                walls.append(Wall((round(lo, 3), coord), (round(hi, 3), coord), thick))
    return walls


def plan_to_structure(plan: Plan, rng: np.random.Generator, wall_height: float
                      ) -> tuple[list[Room], list[Wall], list[Door]]:
    """Rooms, walls and doors for a plan; doors go on the longest boundary of each link."""
    rooms = []
    for r, rtype in enumerate(plan.room_types):
        poly = room_polygon(plan, r)
        pts = [(round(x, 3), round(y, 3)) for x, y in list(poly.exterior.coords)[:-1]]
        rooms.append(Room(f"room_{r}", rtype, pts))
    walls = plan_walls(plan)
    for w in walls:
        w.height = wall_height
    adj = room_adjacency(plan)
    doors: list[Door] = []
    for link in plan.links:
        key = (min(link.a, link.b), max(link.a, link.b))
        s = max(adj[key], key=lambda e: (e.length, e.axis, e.coord, e.lo))
        ids = [f"room_{key[0]}", f"room_{key[1]}"]
        yaw = math.pi / 2 if s.axis == "x" else 0.0
        if link.kind == "opening":
            width = round(link.width if link.width is not None else s.length - 0.6, 3)
            centres = [(s.lo + s.hi) / 2]
            height = wall_height
        else:
            width, height = plan.door_width, 2.05
            margin = width / 2 + (0.15 if link.corner else 0.35)
            if link.corner and link.count == 1:
                centres = [snap(s.lo + margin if rng.random() < 0.5 else s.hi - margin, 0.05)]
            else:
                centres = _door_slots(rng, s.lo + margin, s.hi - margin, link.count,
                                      width + 0.6)
        for c in centres:
            c = round(c, 3)
            centre = (s.coord, c) if s.axis == "x" else (c, s.coord)
            extra = {"kind": "opening"} if link.kind == "opening" else {}
            doors.append(Door(centre, width, height, yaw, list(ids), extra))
    return rooms, walls, doors


def _door_slots(rng: np.random.Generator, lo: float, hi: float, n: int, spacing: float
                ) -> list[float]:
    """``n`` door centres in [lo, hi], at least ``spacing`` apart (fewer if they do not fit)."""
    if hi < lo:
        return [(lo + hi) / 2]
    n = max(1, min(n, int((hi - lo) // spacing) + 1))
    if n == 1:
        return [snap(float(rng.uniform(lo, hi)), 0.05)]
    return [snap(lo + k * (hi - lo) / (n - 1), 0.05) for k in range(n)]


def can_host_door(s: Shared, width: float) -> bool:
    return s.length >= width + 0.7 + 0.1


def split_partition(rng: np.random.Generator, outer: Rect, n: int, min_side: float
                    ) -> list[Rect]:
    """Guillotine cuts of ``outer`` into ``n`` cells, each side at least ``min_side``."""
    rects = [outer]
    while len(rects) < n:
        cand = [i for i, r in enumerate(rects) if max(r.w, r.h) >= 2 * min_side]
        if not cand:
            break
        areas = np.array([rects[i].area for i in cand])
        i = cand[int(rng.choice(len(cand), p=areas / areas.sum()))]
        r = rects.pop(i)
        vertical = r.w > r.h if abs(r.w - r.h) > 0.5 else bool(rng.random() < 0.5)
        if vertical and r.w < 2 * min_side:
            vertical = False
        if not vertical and r.h < 2 * min_side:
            vertical = True
        span = r.w if vertical else r.h
        lo, hi = min_side / span, 1 - min_side / span
        f = float(rng.uniform(max(lo, 0.35), min(hi, 0.65))) if lo < 0.65 else 0.5
        if vertical:
            x = snap(r.xmin + f * r.w)
            rects[i:i] = [Rect(r.xmin, r.ymin, x, r.ymax), Rect(x, r.ymin, r.xmax, r.ymax)]
        else:
            y = snap(r.ymin + f * r.h)
            rects[i:i] = [Rect(r.xmin, r.ymin, r.xmax, y), Rect(r.xmin, y, r.xmax, r.ymax)]
    return rects


APARTMENT_TYPES = ["living_room", "kitchen", "bedroom", "bathroom"]
APARTMENT_EXTRA = ["bedroom", "dining_room", "office", "hallway", "bathroom", "laundry",
                   "bedroom", "office"]
_SIZE_RANK = {"living_room": 6, "dining_room": 4, "kitchen": 3.5, "bedroom": 4.5, "office": 3,
              "hallway": 2, "laundry": 1, "bathroom": 1.5}


def _first_plan(attempt, rng: np.random.Generator, n_rooms: int, what: str) -> Plan:
    """The first of up to 50 drawn plans that ``attempt`` does not reject (None)."""
    for _ in range(50):
        plan = attempt(rng, n_rooms)
        if plan is not None:
            return plan
    raise RuntimeError(f"could not lay out {what} of {n_rooms} rooms")


def apartment_plan(rng: np.random.Generator, n_rooms: int) -> Plan:
    """A flat or house of ``n_rooms`` rooms, with L-shaped rooms and open-plan spaces."""
    return _first_plan(_try_apartment, rng, n_rooms, "an apartment")


def _try_apartment(rng: np.random.Generator, n_rooms: int) -> Plan | None:
    n_l = 0
    if n_rooms >= 4 and rng.random() < 0.6:
        n_l = 1 + int(n_rooms >= 7 and rng.random() < 0.4)
    n_cells = n_rooms + n_l
    area = n_cells * float(rng.uniform(12.0, 18.0))
    aspect = float(rng.uniform(1.0, 1.7))
    w = snap(math.sqrt(area * aspect))
    h = snap(area / w)
    cells = split_partition(rng, Rect(0.0, 0.0, w, h), n_cells, 2.6)
    if len(cells) < n_cells:
        return None
    cell_room = list(range(n_cells))
    merged = 0
    used: set[int] = set()
    for i in rng.permutation(n_cells):
        if merged == n_l:
            break
        for j in rng.permutation(n_cells):
            if i == j or i in used or j in used:
                continue
            s = shared_edge(cells[i], cells[j])
            if s is None:
                continue
            union = unary_union([box(c.xmin, c.ymin, c.xmax, c.ymax) for c in (cells[i],
                                                                               cells[j])])
            if isinstance(union, Polygon) and len(union.simplify(0).exterior.coords) == 7:
                cell_room[j] = int(i)
                used |= {int(i), int(j)}
                merged += 1
                break
    if merged < n_l:
        return None
    roots = sorted(set(cell_room))
    remap = {r: k for k, r in enumerate(roots)}
    cell_room = [remap[r] for r in cell_room]
    if n_rooms == 3:
        types = ["living_room", str(rng.choice(["kitchen", "bedroom"])), "bathroom"]
    else:
        types = list(APARTMENT_TYPES)
    extra = list(rng.permutation(APARTMENT_EXTRA))
    while len(types) < n_rooms:
        types.append(str(extra.pop()))
    plan = Plan(cells, cell_room, [""] * n_rooms)
    areas = [room_polygon(plan, r).area for r in range(n_rooms)]
    by_area = np.argsort(-np.asarray(areas), kind="stable")
    by_rank = sorted(types, key=lambda t: (-_SIZE_RANK.get(t, 2), t))
    for room, t in zip(by_area, by_rank):
        plan.room_types[int(room)] = t
    adj = {k: v for k, v in room_adjacency(plan).items()
           if any(can_host_door(s, plan.door_width) for s in v)}
    g = nx.Graph()
    g.add_nodes_from(range(n_rooms))
    hubs = {"living_room", "hallway", "dining_room"}
    for (a, b), _ in sorted(adj.items()):
        hub = (plan.room_types[a] in hubs) + (plan.room_types[b] in hubs)
        wet = (plan.room_types[a] in {"bathroom", "laundry"}) + (plan.room_types[b] in
                                                                 {"bathroom", "laundry"})
        g.add_edge(a, b, weight=float(rng.random()) - 0.4 * hub + 0.6 * wet)
    if not nx.is_connected(g):
        return None
    tree = nx.minimum_spanning_tree(g, algorithm="kruskal")
    links = []
    open_plan = {"living_room", "kitchen", "dining_room"}
    for a, b in sorted(tree.edges()):
        a, b = min(a, b), max(a, b)
        kind = "door"
        both = {plan.room_types[a], plan.room_types[b]}
        if len(both) == 2 and both <= open_plan and rng.random() < 0.5:
            longest = max(s.length for s in adj[(a, b)])
            if longest >= 2.2:
                kind = "opening"
        links.append(Link(a, b, kind))
    wet_types = {"bathroom", "laundry"}
    for a, b in sorted(g.edges()):
        a, b = min(a, b), max(a, b)
        if tree.has_edge(a, b):
            continue
        if plan.room_types[a] in wet_types or plan.room_types[b] in wet_types:
            continue
        if rng.random() < 0.3:
            links.append(Link(a, b))
    plan.links = links
    return plan


REALISTIC_SIDE_EXTRA = ["bedroom", "office", "bedroom", "laundry", "bathroom", "bedroom"]
_SIDE_WIDTH = {"bedroom": (2.9, 4.2), "bathroom": (1.9, 2.6), "laundry": (1.9, 2.3),
               "office": (2.5, 3.4)}


def realistic_apartment_plan(rng: np.random.Generator, n_rooms: int) -> Plan:
    """A flat as real ones are drawn: a hallway with a door every few metres (bedrooms,
    bathrooms, a study, a laundry; doors by the corners) that ends in a doorway to an
    L-shaped living room, the kitchen open to it (or behind a door), rooms of real sizes."""
    if not 5 <= n_rooms <= 10:
        raise ValueError(f"realistic apartments have 5 to 10 rooms, not {n_rooms}")
    return _first_plan(_try_realistic, rng, n_rooms, "a realistic apartment")


def _try_realistic(rng: np.random.Generator, n_rooms: int) -> Plan | None:
    hall_w = snap(float(rng.uniform(1.1, 1.5)))
    depth_s, depth_n = (snap(float(rng.uniform(3.0, 4.4))) for _ in range(2))
    side = n_rooms - 3
    types = ["bedroom", "bathroom"] + [str(t) for t in rng.permutation(REALISTIC_SIDE_EXTRA)]
    types = [str(t) for t in rng.permutation(types[:side])]
    widths = [float(rng.uniform(*_SIDE_WIDTH[t])) for t in types]
    # Each room to the band with less frontage so far, widest first, so that both bands
    # come out nearly as long and stretching them to one length keeps the rooms' sizes.
    bands: list[tuple[list[str], list[float]]] = [([], []), ([], [])]
    for k in sorted(range(side), key=lambda k: -widths[k]):
        band = bands[int(sum(bands[0][1]) > sum(bands[1][1]))]
        band[0].append(types[k])
        band[1].append(widths[k])
    for band_types, band_widths in bands:
        order = rng.permutation(len(band_types))
        band_types[:] = [band_types[k] for k in order]
        band_widths[:] = [band_widths[k] for k in order]
    length = snap(max(sum(w) for _, w in bands))
    live_w = snap(float(rng.uniform(4.2, 6.0)))
    kitchen_w = snap(float(rng.uniform(2.6, min(3.6, live_w - 1.6))))
    y_hall, y_north = depth_s, snap(depth_s + hall_w)
    top = snap(y_north + depth_n)
    cells = [Rect(0.0, 0.0, live_w, y_north), Rect(kitchen_w, y_north, live_w, top),
             Rect(0.0, y_north, kitchen_w, top), Rect(live_w, y_hall, live_w + length, y_north)]
    cell_room = [0, 0, 1, 2]
    room_types = ["living_room", "kitchen", "hallway"]
    links = [Link(0, 1, "opening", width=round(min(kitchen_w, depth_n) - 0.6, 3))
             if rng.random() < 0.6 else Link(0, 1, corner=True),
             Link(0, 2, "opening", width=snap(float(rng.uniform(0.9, 1.0)), 0.05))]
    for (band_types, band_widths), (lo, hi) in zip(bands, [(0.0, y_hall), (y_north, top)]):
        if not band_types:
            continue
        scale = length / sum(band_widths)
        x = live_w
        for k, (t, w) in enumerate(zip(band_types, band_widths)):
            x1 = live_w + length if k == len(band_types) - 1 else snap(x + w * scale)
            cells.append(Rect(x, lo, x1, hi))
            cell_room.append(len(room_types))
            room_types.append(t)
            links.append(Link(2, len(room_types) - 1, corner=bool(rng.random() < 0.7)))
            x = x1
    plan = Plan(cells, cell_room, room_types, links)
    adj = room_adjacency(plan)
    for link in links:
        key = (min(link.a, link.b), max(link.a, link.b))
        if link.kind == "door" and not any(can_host_door(s, plan.door_width)
                                           for s in adj.get(key, [])):
            return None
    return plan


BUILDING_MIX = [("office", 0.34), ("classroom", 0.1), ("conference_room", 0.1), ("lab", 0.1),
                ("lounge", 0.08), ("pantry", 0.08), ("restroom", 0.1), ("storage", 0.1)]
_BUILDING_RANK = {"classroom": 6, "conference_room": 5, "lab": 5, "lounge": 4.5, "office": 3,
                  "pantry": 2, "storage": 1.5, "restroom": 1}


def building_plan(rng: np.random.Generator, n_rooms: int) -> Plan:
    """A corridor building: bands of rooms on one corridor, or on a ring of four corridors."""
    ring = n_rooms >= 30
    corr_w = snap(float(rng.uniform(2.2, 2.8)))
    n_corr = 4 if ring else 1
    n_band = n_rooms - n_corr
    n_bands = 4 if ring else 2
    depths = [snap(float(rng.uniform(7.0, 9.0))) for _ in range(n_bands)]
    per = int(math.ceil(n_band / n_bands))
    length = snap(per * float(rng.uniform(6.2, 7.2)) + (2 * corr_w if ring else 0.0))
    cells: list[Rect] = []
    cell_room: list[int] = []
    types: list[str] = []
    corridors: list[int] = []

    def add(rect: Rect, rtype: str) -> int:
        cells.append(rect)
        cell_room.append(len(types))
        types.append(rtype)
        return len(types) - 1

    ys = [0.0]
    layout = (["band", "corr", "band", "band", "corr", "band"] if ring
              else ["band", "corr", "band"])
    band_depth = iter(depths)
    spans = []
    for part in layout:
        d = corr_w if part == "corr" else next(band_depth)
        spans.append((part, ys[-1], snap(ys[-1] + d)))
        ys.append(snap(ys[-1] + d))
    band_spans = [(lo, hi) for p, lo, hi in spans if p == "band"]
    corr_spans = [(lo, hi) for p, lo, hi in spans if p == "corr"]
    for lo, hi in corr_spans:
        corridors.append(add(Rect(0.0, lo, length, hi), "corridor"))
    links: list[Link] = []
    if ring:
        link_lo, link_hi = corr_spans[0][1], corr_spans[1][0]
        left = add(Rect(0.0, link_lo, corr_w, link_hi), "corridor")
        right = add(Rect(snap(length - corr_w), link_lo, length, link_hi), "corridor")
        for side in (left, right):
            links += [Link(side, corridors[0], "opening"), Link(side, corridors[1], "opening")]
    counts = _share(n_band, [length if (not ring or k in (0, 3)) else length - 2 * corr_w
                             for k in range(n_bands)])
    band_rooms: list[list[int]] = []
    for k, ((lo, hi), cnt) in enumerate(zip(band_spans, counts)):
        x0, x1 = (corr_w, snap(length - corr_w)) if ring and k in (1, 2) else (0.0, length)
        weights = rng.uniform(0.75, 1.25, cnt)
        cuts = np.concatenate([[0.0], np.cumsum(weights) / weights.sum()])
        xs = [x0] + [snap(x0 + c * (x1 - x0)) for c in cuts[1:-1]] + [x1]
        band_rooms.append([add(Rect(xs[i], lo, xs[i + 1], hi), "") for i in range(cnt)])
    mix = []
    for t, share in BUILDING_MIX:
        mix += [t] * max(1, int(round(share * n_band)))
    mix = list(rng.permutation(mix))[:n_band]
    while len(mix) < n_band:
        mix.append("office")
    everyone = [r for band in band_rooms for r in band]
    areas = np.array([cells[r].area for r in everyone]) * rng.uniform(0.85, 1.15, n_band)
    ranked = sorted(mix, key=lambda t: (-_BUILDING_RANK[t], t))
    for room_idx, t in zip(np.argsort(-areas, kind="stable"), ranked):
        types[everyone[int(room_idx)]] = str(t)
    plan = Plan(cells, cell_room, types, links, exterior_thickness=0.25,
                interior_thickness=0.15, door_width=1.0)
    facing = [corridors[0], corridors[0], corridors[1], corridors[1]] if ring else \
        [corridors[0], corridors[0]]
    for k, band in enumerate(band_rooms):
        for i, r in enumerate(band):
            big = types[r] in {"classroom", "conference_room", "lab", "lounge"}
            links.append(Link(r, facing[k], count=2 if big and cells[r].w >= 5.5 else 1))
            if i + 1 < len(band) and rng.random() < 0.15 and "restroom" not in (
                    types[r], types[band[i + 1]]):
                links.append(Link(r, band[i + 1]))
    return plan


def _share(n: int, lengths: list[float]) -> list[int]:
    """Split ``n`` rooms over bands in proportion to their lengths."""
    total = sum(lengths)
    raw = [n * l / total for l in lengths]
    counts = [int(math.floor(r)) for r in raw]
    for k in sorted(range(len(raw)), key=lambda k: -(raw[k] - counts[k]))[: n - sum(counts)]:
        counts[k] += 1
    return counts
