"""Offline reasoner timings: model load (fresh process, imports included; budget 5 s) and one
PriorReasoner decision after load (budget 20 ms).

Run: ``python -m benchmarks.bench_reasoner``. Prints figures; asserts nothing.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

LOAD = ("import time; t = time.perf_counter(); "
        "from sysnav.reasoning.prior import PriorReasoner; PriorReasoner(); "
        "print(time.perf_counter() - t)")


def main() -> None:
    loads = [float(subprocess.run([sys.executable, "-c", LOAD], capture_output=True, text=True,
                                  check=True).stdout.strip().splitlines()[-1]) for _ in range(3)]
    print(f"model load + reasoner set-up (fresh process): mean {np.mean(loads):.2f} s, "
          f"max {max(loads):.2f} s (budget 5 s)")
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.reasoning.protocol import ObjectInfo, RoomInfo
    from sysnav.types import Goal

    r = PriorReasoner()
    rng = np.random.default_rng(0)
    cats = ["bed", "sofa", "oven", "sink", "desk", "toilet", "chair", "table", "lamp", "plant",
            "cabinet", "towel", "mirror", "book", "cup", "refrigerator"]
    goals = ["microwave", "tv_monitor", "bed", "toilet", "plant", "cup", "laptop", "sofa"]
    times: dict[str, list[float]] = {"room_query": [], "early_stop": [], "room_category": []}
    for k in range(200):
        rooms = [RoomInfo(f"room_{i}", objects=[ObjectInfo(f"o{i}{j}", str(rng.choice(cats)), 0.8,
                                                           (0, 0, 0), (1, 1, 1))
                                                for j in range(int(rng.integers(1, 8)))],
                          distance=float(rng.uniform(1, 20))) for i in range(6)]
        goal = Goal(goals[k % len(goals)], [], goals[k % len(goals)])
        for kind, call in (("room_query", lambda: r.room_query(rooms, goal)),
                           ("early_stop", lambda: r.early_stop(rooms[0], rooms[1], goal)),
                           ("room_category", lambda: r.room_category(rooms[2]))):
            t = time.perf_counter()
            call()
            times[kind].append((time.perf_counter() - t) * 1000)
    for kind, ts in times.items():
        warm = ts[len(ts) // 2:]
        print(f"{kind}: mean {np.mean(ts):.1f} ms, p95 {np.percentile(ts, 95):.1f} ms over all; "
              f"warm cache mean {np.mean(warm):.2f} ms (budget 20 ms)")


if __name__ == "__main__":
    main()
