"""``sysnav bench``: per-module timings on a fixed scenario, against DESIGN.md section 8.

Two scenarios, each in its own process pinned to one core (so that the peak memory is the
scenario's own and the timings are single-core): the SysNav agent on the demo apartment's
episode, and on an episode across a 40-room building. Module times are the agent's own
(``artifacts().timings``, taken round each module's call), so the figures are those of the
real code path; the simulator's real-time factor is measured alone (no agent), as the
budget defines it.
``scan_step_ms`` is the agent step between panoramas (the map, the base autonomy, the plans
that fall there): what a robot's scan-rate loop costs once the panorama's work runs beside it.
``panorama_update_ms`` is the panorama-rate work the budget names (detection fusion and the
scene graph's updates over each panorama's period); ``panorama_step_ms``, with no budget of
its own, is the whole agent step on a panorama tick, with the map update, the simulated
detector and the plans that happen to fall on it.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from sysnav.eval.provenance import environment
from sysnav.eval.threads import child_threads, thread_environment

BUDGETS = {"agent_step_ms": 20.0, "scan_step_ms": None, "panorama_update_ms": 100.0,
           "panorama_step_ms": None,
           "map_update_ms": 10.0,
           "fusion_update_ms": 50.0, "graph_update_ms": 100.0, "local_planner_ms": 5.0,
           "exploration_plan_ms": None,
           "building_step_ratio": 2.0, "peak_memory_mb": 1024.0, "sim_realtime_factor": 10.0}
SIM_SECONDS = 60.0


def _pin() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    import torch
    torch.set_num_threads(1)


WARM_UP_S = 6.0


def _warm_up(parts, start) -> None:
    """A few simulated seconds with a throwaway agent first, so that compiled kernels are
    loaded (or compiled, in a tree whose kernel cache is cold, such as a fresh ``--against``
    worktree) before anything is timed: the figures are steady-state costs for every tree."""
    from sysnav.sim.simulator import Simulator

    sim = Simulator(parts.scene, parts.body, parts.sim_config, seed=0)
    obs = sim.reset(start)
    parts.agent.reset(parts.goal)
    while sim.t < WARM_UP_S:
        cmd = parts.agent.act(obs)
        if cmd.stop:
            break
        obs = sim.step(cmd)


def _scenario(kind: str, seconds: float = SIM_SECONDS) -> dict[str, list[float]]:
    from sysnav.eval.assemble import EvalSettings, assemble
    from sysnav.eval.episodes import EpisodeMaker, demo_episode
    from sysnav.sim.generator import generate_world
    from sysnav.sim.simulator import Simulator, WorldScene
    from sysnav.types import Pose

    _pin()
    if kind == "apartment":
        world, ep = demo_episode("wheeled")
        vocab = "home"
    else:
        world = generate_world("building", 5, 40)
        ep = EpisodeMaker("wheeled").make([("w", world)], 1, 5, difficulties=("hard",),
                                          kinds=("plain",))[0]
        vocab = "building"
    scene = WorldScene(world)
    settings = EvalSettings(room_vocabulary=vocab)
    start = Pose(ep.start[0], ep.start[1], 0.0, ep.start[2])
    _warm_up(assemble(scene, ep, settings, 0), start)
    parts = assemble(scene, ep, settings, 0)
    sim = Simulator(parts.scene, parts.body, parts.sim_config, seed=0)
    agent = parts.agent
    obs = sim.reset(start)
    agent.reset(parts.goal)
    t: dict[str, list[float]] = {"pano": [], "pano_step": [], "step": []}
    # Panorama-rate work as DESIGN.md section 8 names it: detection fusion and the scene
    # graph's updates (viewpoints, rooms, objects), summed over each panorama's period
    # from the agent's own timings.
    period = ("fusion", "viewpoint", "rooms", "objects")
    since = 0.0
    started = False
    while sim.t < seconds:
        pano = obs.panorama is not None
        if pano:
            total = sum(sum(agent.artifacts().timings.get(k, [])) for k in period)
            if started:
                t["pano"].append(float(total - since))
            since = total
            started = True
        t0 = time.perf_counter()
        cmd = agent.act(obs)
        (t["pano_step"] if pano else t["step"]).append((time.perf_counter() - t0) * 1000)
        if cmd.stop:
            break
        obs = sim.step(cmd)
    timings = agent.artifacts().timings
    t["agent"] = list(timings.get("step", []))
    t["map"] = list(timings.get("map", []))
    t["fusion"] = list(timings.get("fusion", []))
    t["graph"] = list(timings.get("rooms", []))
    t["local"] = list(timings.get("local", []))
    t["explore"] = list(timings.get("explore", []))
    t["peak_mb"] = [resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0]
    return t


def _sim_factor() -> list[float]:
    from sysnav.eval.episodes import DEMO_SEED, EpisodeMaker
    from sysnav.sim.generator import generate_world
    from sysnav.sim.simulator import Simulator
    from sysnav.types import Command, Pose

    _pin()
    world = generate_world("apartment", DEMO_SEED, 7)
    ep = EpisodeMaker("wheeled").make([("w", world)], 1, DEMO_SEED, kinds=("plain",))[0]
    sim = Simulator(world, "wheeled")
    sim.reset(Pose(ep.start[0], ep.start[1], 0.0, ep.start[2]))
    t0 = time.perf_counter()
    for i in range(300):
        sim.step(Command(vx=0.6, wz=0.8 if (i // 25) % 2 else -0.8))
    return [sim.t / (time.perf_counter() - t0)]


def _stats(xs: list[float]) -> dict[str, float]:
    a = np.asarray(xs, dtype=float)
    if not len(a):
        return {"mean": float("nan"), "p95": float("nan"), "n": 0}
    return {"mean": round(float(a.mean()), 2), "p95": round(float(np.percentile(a, 95)), 2),
            "n": int(len(a))}


def run_bench(seconds: float = SIM_SECONDS) -> dict[str, Any]:
    ctx = mp.get_context("spawn")
    # One core each, so one thread in each native pool (``sysnav.eval.threads``).
    with child_threads(1):
        with ctx.Pool(1, maxtasksperchild=1) as pool:
            apt = pool.apply(_scenario, ("apartment", seconds))
        with ctx.Pool(1, maxtasksperchild=1) as pool:
            bld = pool.apply(_scenario, ("building", seconds))
        with ctx.Pool(1, maxtasksperchild=1) as pool:
            factor = pool.apply(_sim_factor)[0]
    out: dict[str, Any] = {
        "agent_step_ms": _stats(apt["agent"]),
        "scan_step_ms": _stats(apt["step"]),
        "panorama_update_ms": _stats(apt["pano"]),
        "panorama_step_ms": _stats(apt["pano_step"]),
        "map_update_ms": _stats(apt["map"]),
        "fusion_update_ms": _stats(apt["fusion"]),
        "graph_update_ms": _stats(apt["graph"]),
        "local_planner_ms": _stats(apt["local"]),
        "exploration_plan_ms": _stats(apt["explore"]),
        "building_step_ratio": round(float(np.mean(bld["agent"]) / np.mean(apt["agent"])), 2),
        "peak_memory_mb": round(bld["peak_mb"][0], 1),
        "sim_realtime_factor": round(factor, 1),
        "building": {"agent_step_ms": _stats(bld["agent"]),
                     "panorama_update_ms": _stats(bld["pano"]),
                     "panorama_step_ms": _stats(bld["pano_step"]),
                     "graph_update_ms": _stats(bld["graph"])},
        "scenario": {"apartment": "demo apartment (seed 11, 7 rooms), its hard episode",
                     "building": "40-room building (seed 5), a hard episode",
                     "simulated_s": seconds, "cores": 1},
        "budgets": BUDGETS,
        "environment": environment(),
    }
    return out


def format_table(res: dict[str, Any]) -> str:
    rows = [f"{'measure':24s} {'mean':>9s} {'p95':>9s} {'budget':>9s}  ok"]
    for key, budget in BUDGETS.items():
        v = res[key]
        mean, p95 = (v["mean"], v["p95"]) if isinstance(v, dict) else (v, None)
        if budget is None:
            ok = ""
        elif key == "sim_realtime_factor":
            ok = "yes" if mean >= budget else "NO"
        else:
            ok = "yes" if mean <= budget else "NO"
        rows.append(f"{key:24s} {mean:9.2f} {'' if p95 is None else f'{p95:9.2f}':>9s} "
                    f"{'-' if budget is None else f'{budget:9.1f}':>9s}  {ok}")
    return "\n".join(rows)


def _figure(res: dict[str, Any], key: str) -> dict[str, float]:
    v = res[key]
    return {"mean": v["mean"], "p95": v["p95"]} if isinstance(v, dict) else {"mean": v}


def _bench_process(root: Path, seconds: float) -> dict[str, Any]:
    """``sysnav bench --json`` of the source tree at ``root``, in a fresh interpreter."""
    # Pools of one thread for either tree, also one from before ``sysnav.eval.threads``.
    env = dict(thread_environment(1), PYTHONPATH=str(root), HF_HUB_OFFLINE="1")
    res = subprocess.run([sys.executable, "-m", "sysnav.cli.main", "bench", "--json",
                          "--seconds", str(seconds)], cwd=root, env=env, capture_output=True,
                         text=True)
    if res.returncode != 0:
        tail = (res.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"bench of {root} failed: {tail}")
    return json.loads(res.stdout)


def compare_bench(rev: str, seconds: float = SIM_SECONDS, rounds: int = 2) -> dict[str, Any]:
    """This source tree and revision ``rev`` benchmarked in turn, ``rounds`` times each (this,
    rev, this, rev, ...), so that both see the same machine load; per figure the mean over
    runs, each run's p95, and this tree's mean over rev's (below 1: faster, except the
    simulator's real-time factor, where above 1 is faster); ``runs`` holds every run's
    whole result."""
    from sysnav.errors import SysNavInputError

    here = Path(__file__).resolve().parents[2]
    top = subprocess.run(["git", "-C", str(here), "rev-parse", "--show-toplevel"],
                         capture_output=True, text=True)
    if top.returncode != 0:
        raise SysNavInputError(f"--against needs the sources in a git checkout; {here} is not")
    repo = Path(top.stdout.strip())
    commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "--verify", "--quiet",
                             f"{rev}^{{commit}}"], capture_output=True, text=True)
    if commit.returncode != 0:
        raise SysNavInputError(f"--against {rev!r}: no such revision in {repo}")
    sha = commit.stdout.strip()
    runs: dict[str, list[dict[str, Any]]] = {"this": [], "against": []}
    with tempfile.TemporaryDirectory(prefix="sysnav-bench-") as tmp:
        other = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", str(other), sha],
                       check=True, capture_output=True)
        try:
            if "WARM_UP_S" not in (other / "sysnav" / "eval" / "bench.py").read_text():
                # An older tree times its first calls, compiling its kernels into a cold
                # cache among them: one throwaway run, long enough to reach the first
                # exploration plans, fills that cache first.
                _bench_process(other, min(seconds, 10.0))
            for _ in range(rounds):
                runs["this"].append(_bench_process(here, seconds))
                runs["against"].append(_bench_process(other, seconds))
        finally:
            subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force",
                            str(other)], capture_output=True)
    out: dict[str, Any] = {"against": rev, "against_commit": sha, "rounds": rounds,
                           "simulated_s": seconds, "environment": environment(),
                           "figures": {}, "runs": runs}
    for key in BUDGETS:
        if not all(key in r for side in runs.values() for r in side):
            continue  # a figure one of the trees does not measure
        fig: dict[str, Any] = {}
        for side in ("this", "against"):
            vals = [_figure(r, key) for r in runs[side]]
            fig[side] = {"mean": round(float(np.mean([v["mean"] for v in vals])), 2),
                         "p95": [v.get("p95") for v in vals]}
        other_mean = fig["against"]["mean"]
        fig["ratio"] = round(fig["this"]["mean"] / other_mean, 3) if other_mean else None
        out["figures"][key] = fig
    return out


def format_comparison(res: dict[str, Any]) -> str:
    rows = [f"this tree against {res['against']} ({res['against_commit'][:9]}), "
            f"{res['rounds']} run(s) each in turn, {res['simulated_s']:g} simulated s",
            f"{'measure':24s} {'this':>9s} {'against':>9s} {'ratio':>7s}"]
    for key, fig in res["figures"].items():
        ratio = "-" if fig["ratio"] is None else f"{fig['ratio']:.3f}"
        rows.append(f"{key:24s} {fig['this']['mean']:9.2f} {fig['against']['mean']:9.2f} "
                    f"{ratio:>7s}")
    return "\n".join(rows)
