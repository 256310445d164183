"""Scene-graph rooms on full-coverage tours: room precision and recall against the truth
(matched by IoU >= 0.5 of the room masks) and doorway recall (a truth door whose two rooms are
matched and joined by a room-room edge), apartments and buildings, with open-plan spaces
reported apart.

Rooms are matched twice: by the masks of free floor (what the segmentation sees), and by
polygon IoU of each found room's outline against the room's own polygon, floor under the
furniture included (what a room is to its walls).

Run: ``python scripts/scene_graph_eval.py [--apartments 100] [--buildings 10] [--workers 2]
[--style realistic] [--open-plans auto|on|off]``.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import networkx as nx
import numpy as np
import shapely
from shapely.geometry import Polygon

from sysnav.agents.config import SysNavConfig
from sysnav.embodiments import get_embodiment
from sysnav.eval.tour import map_tour
from sysnav.scene.builder import SceneConfig, SceneGraphBuilder
from sysnav.scene.rooms import RoomConfig
from sysnav.sim.generator import generate_world
from sysnav.sim.raster import draw


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = int((a | b).sum())
    return int((a & b).sum()) / union if union else 0.0


def _match(truth: dict[str, np.ndarray], pred: dict[str, np.ndarray]) -> dict[str, str]:
    """Each truth region's found room, where their IoU is at least 0.5 (at most one can be)."""
    return {tid: pid for tid, tm in truth.items() for pid, pm in pred.items()
            if _iou(tm, pm) >= 0.5}


def _polygon_match(truth: dict[str, Polygon], pred: dict[str, Polygon]) -> dict[str, str]:
    """Each truth room's found room, where their polygons' IoU is at least 0.5."""
    out = {}
    for tid, tp in truth.items():
        for pid, pp in pred.items():
            union = tp.union(pp).area
            if union > 0 and tp.intersection(pp).area / union >= 0.5:
                out[tid] = pid
    return out


def evaluate(kind: str, seed: int, style: str = "procedural", open_plans: str = "auto"
             ) -> dict:
    """One full-coverage tour, scored against the world's rooms and doors.

    Open plans are rooms joined by a wide opening (a living room, kitchen and dining room
    with no wall between them, only stubs at the ends). No wall divides them, so they are
    one space to a wall-based segmentation; they are scored apart: as rooms, and as one
    space per connected open plan (the union of its rooms). ``open_plans`` turns the
    segmentation's lines across open plans and its narrow-hallway seeds on or off; ``auto``
    is the agent's default, on in homes (apartments) and off in buildings."""
    world = generate_world(kind, seed, 40 if kind == "building" else None,
                           style if kind == "apartment" else "procedural")
    if open_plans == "auto":
        vocabulary = "building" if kind == "building" else "home"
        rooms = SysNavConfig().for_vocabulary(vocabulary).scene.rooms
    else:
        rooms = RoomConfig(open_plan_lines=open_plans == "on", hallway_seeds=open_plans == "on")
    builder = SceneGraphBuilder(SceneConfig(rooms=rooms))
    update_ms = []
    for k, occ, obs in map_tour(world, get_embodiment("wheeled"), seed):
        if k % 20 == 0:
            t = time.perf_counter()
            builder.update_rooms(occ, obs.t)
            update_ms.append((time.perf_counter() - t) * 1000)
    builder.update_rooms(occ, obs.t)
    g = occ.grid
    truth = {}
    for r in world.rooms:
        m = np.zeros(g.shape, dtype=bool)
        draw(m, g, r.shape)
        truth[r.id] = m & occ.free()
    openings = nx.Graph()
    for d in world.doors:
        if d.extra.get("kind") == "opening":
            openings.add_edge(*d.rooms)
    open_plan = set(openings.nodes)
    pred = {rid: builder.dense_mask(node.mask) for rid, node in builder.graph.rooms.items()}
    match = _match(truth, pred)
    outlines = {rid: shapely.make_valid(Polygon(node.polygon))
                for rid, node in builder.graph.rooms.items() if len(node.polygon) >= 3}
    poly_match = _polygon_match({r.id: r.shape for r in world.rooms}, outlines)
    # A found room belongs to the open plans if most of it lies in open-plan rooms.
    on_plan = {pid for pid, pm in pred.items()
               if max(truth, key=lambda t: int((truth[t] & pm).sum())) in open_plan}
    plans = list(nx.connected_components(openings))
    spaces = [np.logical_or.reduce([truth[r] for r in comp]) for comp in plans]
    doors = [d for d in world.doors if d.extra.get("kind") != "opening"]

    def joined(d, found: dict[str, str], unit: dict[str, str]) -> bool:
        """Whether the found rooms of the door's two sides (their ``unit``s) share an edge."""
        a, b = (found.get(unit[r]) for r in d.rooms)
        return bool(a and b and (min(a, b), max(a, b)) in builder.graph.room_edges)

    room_of = {r: r for r in truth}
    closed_doors = [d for d in doors if not set(d.rooms) & open_plan]
    # As spaces: each open plan is one unit (the union of its rooms), every other room one
    # unit of its own; a door joins the units of its two rooms. This counts the doors onto a
    # building's corridor, four segments joined by openings, which the two scores above
    # cannot: the corridor is one room to the segmentation and none of its segments matches.
    unit_of = dict(room_of)
    unit_mask = {r: m for r, m in truth.items() if r not in open_plan}
    plan_keys = []
    for comp, sm in zip(plans, spaces):
        key = min(comp)
        plan_keys.append(key)
        unit_mask[key] = sm
        unit_of.update({r: key for r in comp})
    unit_match = _match(unit_mask, pred)
    unit_doors = [d for d in doors if unit_of[d.rooms[0]] != unit_of[d.rooms[1]]]
    return {"truth": len(truth), "pred": len(pred), "tp": len(match),
            "poly_tp": len(poly_match), "poly_pred_tp": len(set(poly_match.values())),
            "truth_closed": len(truth) - len(open_plan),
            "tp_closed": sum(1 for t in match if t not in open_plan),
            "pred_closed": len(pred) - len(on_plan),
            "pred_closed_tp": len({p for t, p in match.items() if t not in open_plan}),
            "open_truth": len(open_plan), "open_tp": sum(1 for t in match if t in open_plan),
            "spaces": len(spaces),
            "spaces_tp": sum(k in unit_match for k in plan_keys),
            "doors": len(doors), "doors_found": sum(joined(d, match, room_of) for d in doors),
            "doors_closed": len(closed_doors),
            "doors_closed_found": sum(joined(d, match, room_of) for d in closed_doors),
            "units": len(unit_mask), "units_tp": len(unit_match),
            "units_pred_tp": len(set(unit_match.values())),
            "unit_doors": len(unit_doors),
            "unit_doors_found": sum(joined(d, unit_match, unit_of) for d in unit_doors),
            "update_ms": update_ms}


def _ratio(a: float, b: float) -> str:
    return f"{a / b:.3f}" if b else "n/a"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--apartments", type=int, default=100)
    ap.add_argument("--buildings", type=int, default=10)
    ap.add_argument("--seed", type=int, default=900)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--style", default="procedural", choices=["procedural", "realistic"],
                    help="the apartments' generator style")
    ap.add_argument("--open-plans", choices=["auto", "on", "off"], default="auto",
                    help="lines across open plans and narrow-hallway seeds: the agent's "
                         "default (auto: on in apartments, off in buildings), or on or off")
    args = ap.parse_args()
    for kind, n in (("apartment", args.apartments), ("building", args.buildings)):
        if n == 0:
            continue
        tot: dict[str, float] = {}
        ms: list[float] = []
        t0 = time.perf_counter()
        seeds = [args.seed + k for k in range(n)]
        with ProcessPoolExecutor(args.workers) as pool:
            for r in pool.map(evaluate, [kind] * n, seeds, [args.style] * n,
                              [args.open_plans] * n):
                ms += r.pop("update_ms")
                for key, v in r.items():
                    tot[key] = tot.get(key, 0) + v
        t = tot
        print(f"{n} {kind}s ({time.perf_counter() - t0:.0f} s), {t['truth']:.0f} rooms, "
              f"{t['doors']:.0f} doors:")
        print(f"  every room: precision {_ratio(t['tp'], t['pred'])}, recall "
              f"{_ratio(t['tp'], t['truth'])} ({t['tp']:.0f} matched, {t['pred']:.0f} found); "
              f"doorway recall {_ratio(t['doors_found'], t['doors'])}")
        print(f"  every room by polygon IoU (floor under furniture included): precision "
              f"{_ratio(t['poly_pred_tp'], t['pred'])}, recall "
              f"{_ratio(t['poly_tp'], t['truth'])}")
        print(f"  rooms off open plans ({t['truth_closed']:.0f}): precision "
              f"{_ratio(t['pred_closed_tp'], t['pred_closed'])}, recall "
              f"{_ratio(t['tp_closed'], t['truth_closed'])}; doorway recall between them "
              f"{_ratio(t['doors_closed_found'], t['doors_closed'])} of {t['doors_closed']:.0f}")
        print(f"  open plans: {t['open_truth']:.0f} rooms in {t['spaces']:.0f} spaces; recall "
              f"as rooms {_ratio(t['open_tp'], t['open_truth'])}, as one space each "
              f"{_ratio(t['spaces_tp'], t['spaces'])}")
        print(f"  as spaces (each open plan one unit, {t['units']:.0f} units): precision "
              f"{_ratio(t['units_pred_tp'], t['pred'])}, recall "
              f"{_ratio(t['units_tp'], t['units'])}; doorway recall over every door "
              f"{_ratio(t['unit_doors_found'], t['unit_doors'])} of {t['unit_doors']:.0f}")
        print(f"  room segmentation update: mean {np.mean(ms):.0f} ms, p95 "
              f"{np.percentile(ms, 95):.0f} ms")


if __name__ == "__main__":
    main()
