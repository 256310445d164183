"""Scene-graph room updates as the map fills a whole building: the budget is 100 ms per
panorama at apartment scale and twice that at 40 rooms.

``sysnav bench``'s building episode lasts 60 s and maps a few rooms; this tours a
generated apartment and a 40-room building to full coverage (``eval.tour.map_tour``, the
scene-graph evaluation's tour), times the room update every 20 poses on the way, and then
on the finished map, where every room is in the graph.

Run: ``python -m benchmarks.bench_scene_graph``. Prints figures; asserts nothing. Pins
itself to one core; the building tour takes a minute or two.
"""

from __future__ import annotations

import os
import time

import numpy as np

from sysnav.embodiments import get_embodiment
from sysnav.eval.tour import map_tour
from sysnav.scene.builder import SceneGraphBuilder
from sysnav.sim.generator import generate_world


def _tour(kind: str, seed: int, rooms: int | None) -> tuple[list[float], list[float], int]:
    world = generate_world(kind, seed, rooms)
    builder = SceneGraphBuilder()
    during, final = [], []
    for k, occ, obs in map_tour(world, get_embodiment("wheeled"), seed):
        if k % 20 == 0:
            t = time.perf_counter()
            builder.update_rooms(occ, obs.t)
            during.append((time.perf_counter() - t) * 1000)
    for i in range(5):
        t = time.perf_counter()
        builder.update_rooms(occ, obs.t + i)
        final.append((time.perf_counter() - t) * 1000)
    return during, final, len(builder.graph.rooms)


def main() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    for kind, seed, rooms, budget in (("apartment", 900, None, 100.0),
                                      ("building", 900, 40, 200.0)):
        during, final, found = _tour(kind, seed, rooms)
        print(f"{kind} {seed}: room update during the tour mean {np.mean(during):.0f} ms, "
              f"p95 {np.percentile(during, 95):.0f} ms (n={len(during)}); on the full map "
              f"({found} rooms) mean {np.mean(final):.0f} ms (budget {budget:.0f} ms)")


if __name__ == "__main__":
    main()
