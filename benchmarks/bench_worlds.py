"""World generation timings: budgets are 1 s for an apartment and 10 s for a 40-room building.

Run: ``python -m benchmarks.bench_worlds``. Prints figures; asserts nothing.
"""

from __future__ import annotations

import statistics
import time

from sysnav.sim.generator import generate_world
from sysnav.sim.mesh import build_mesh


def _time(kind: str, seeds: range, rooms: int | None) -> list[float]:
    out = []
    for s in seeds:
        t = time.perf_counter()
        generate_world(kind, s, rooms)
        out.append(time.perf_counter() - t)
    return out


def main() -> None:
    apt = _time("apartment", range(20), None)
    bld = _time("building", range(3), 40)
    print(f"apartment generate: mean {statistics.mean(apt):.3f} s, max {max(apt):.3f} s "
          f"(budget 1 s, n={len(apt)})")
    print(f"40-room building generate: mean {statistics.mean(bld):.2f} s, max {max(bld):.2f} s "
          f"(budget 10 s, n={len(bld)})")
    world = generate_world("building", 0, 40)
    t = time.perf_counter()
    mesh = build_mesh(world)
    print(f"40-room building mesh: {mesh.n_triangles} triangles in "
          f"{(time.perf_counter() - t) * 1000:.1f} ms")


if __name__ == "__main__":
    main()
