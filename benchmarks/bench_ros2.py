"""The ROS 2 navigator's processing latency per scan and per panorama, in real time.

``sysnav ros2 sim`` serves the demo apartment in real time on one core and ``sysnav ros2
navigate`` runs on the other (each process pinned to its core), as a robot's computer runs
the navigator beside its drivers; the navigator's own figures (``--stats``) are printed with
the episode's result, for each output mode.

Run: ``python -m benchmarks.bench_ros2``. Prints figures; asserts nothing.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path


def _pinned(core: int):
    def pin() -> None:
        if hasattr(os, "sched_setaffinity"):
            cores = sorted(os.sched_getaffinity(0))
            os.sched_setaffinity(0, {cores[core % len(cores)]})
    return pin


def run(mode: str, tmp: Path, domain: int) -> dict:
    from sysnav.eval.episodes import demo_episode
    from sysnav.sim.world_io import save_world

    world, ep = demo_episode("wheeled")
    path = tmp / "demo.json"
    save_world(world, path)
    out = tmp / mode
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), HF_HUB_OFFLINE="1")
    cli = [sys.executable, "-m", "sysnav.cli.main", "ros2"]
    nav = subprocess.Popen(cli + ["navigate", "--world", str(path), "--output", mode,
                                  "--stats", str(tmp / f"{mode}.json")],
                           env=env, preexec_fn=_pinned(0), stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    follow = "cmd_vel" if mode == "cmd_vel" else "way_point"
    subprocess.run(cli + ["sim", "--world", str(path), "--start",
                          ",".join(map(str, ep.start)), "--goal", ep.goal, "--follow", follow,
                          "--out", str(out)], env=env, preexec_fn=_pinned(1), check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    nav.send_signal(signal.SIGINT)
    nav.wait(30)
    res = json.loads((out / "episode.json").read_text())
    res["navigator"] = json.loads((tmp / f"{mode}.json").read_text())["latency"]
    return res


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="sysnav-bench-ros2-") as tmp:
        for k, mode in enumerate(("waypoint", "cmd_vel")):
            res = run(mode, Path(tmp), 90 + k)
            lat = res["navigator"]
            print(f"{mode:9s} {res['stop_reason']} SPL {res['spl']:.3f} {res['time_s']:.1f} s; "
                  f"per scan {lat['scan_ms']['mean']:.1f} ms mean, "
                  f"{lat['scan_ms']['p95']:.1f} ms p95 (n {lat['scan_ms']['n']}); "
                  f"per panorama {lat['panorama_ms']['mean']:.1f} ms mean, "
                  f"{lat['panorama_ms']['p95']:.1f} ms p95 (n {lat['panorama_ms']['n']}); "
                  f"scans dropped {lat['scans_dropped']}")


if __name__ == "__main__":
    main()
