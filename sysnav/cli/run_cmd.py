"""``sysnav run`` and ``sysnav demo``: one episode, with a progress display and four files.

Writes into ``--out``: ``episode.json`` (the result line), ``scene_graph.json``,
``topdown.png`` and ``trajectory.csv``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from sysnav.errors import SysNavInputError


def _start(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,yaw numbers, got {text!r}") from None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected x,y[,yaw], got {text!r}")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)


def _common(p: argparse.ArgumentParser, default_rooms: str) -> None:
    from sysnav.embodiments import EMBODIMENTS
    p.add_argument("--embodiment", default="wheeled", choices=list(EMBODIMENTS),
                   help="habitat: the Habitat profile (discrete actions, pinhole RGB-D alone)")
    p.add_argument("--reasoner", default="prior", choices=["prior", "vlm", "oracle"])
    p.add_argument("--detector", default="realistic", choices=["ideal", "realistic", "hard"])
    p.add_argument("--no-early-stop", action="store_true", help="disable early-stop mode")
    p.add_argument("--vlm-base-url", default=None)
    p.add_argument("--vlm-model", default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--room-vocabulary", choices=["home", "building", "any"],
                   default=default_rooms,
                   help="room types the offline reasoner names (default: %(default)s)")


def register(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="one episode in a world file")
    run.add_argument("--world", required=True)
    run.add_argument("--goal", required=True, help='e.g. "chair, red"')
    run.add_argument("--start", type=_start, default=None, help="x,y,yaw (default: drawn)")
    run.add_argument("--time-limit", type=float, default=240.0)
    run.add_argument("--out", default="runs/run")
    _common(run, "any")
    run.set_defaults(handler=_run)
    demo = sub.add_parser("demo", help="one episode in a built-in apartment, offline")
    demo.add_argument("--out", default="runs/demo")
    _common(demo, "home")
    demo.set_defaults(handler=_demo)


def execute(args, world, episode, out: Path) -> int:
    from sysnav.agents.sysnav_agent import AgentConfig, SysNavAgent
    from sysnav.embodiments import get_embodiment
    from sysnav.eval.job import make_reasoner
    from sysnav.eval.runner import run_episode
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.goal import GoalParser
    from sysnav.sim.sim_detector import SimDetector
    from sysnav.sim.simulator import WorldScene
    from sysnav.viz.episode import render_episode

    t0 = time.perf_counter()
    goal = GoalParser(shared_encoder()).parse(episode.goal)
    body = get_embodiment(args.embodiment)
    scene = WorldScene(world)
    reasoner = make_reasoner(args.reasoner, args.room_vocabulary, world, episode.target_ids,
                             args.vlm_base_url, args.vlm_model)
    agent = SysNavAgent(body, SimDetector(world, scene.mesh, args.detector, seed=args.seed),
                        reasoner, AgentConfig(early_stop=not args.no_early_stop, seed=args.seed))

    def progress(t: float, _line: str) -> None:
        if args.quiet:
            return
        g = agent.builder.graph
        room = agent.policy.current or "-"
        sys.stderr.write(f"\r  t={t:5.0f} s  mode={agent.mode:8s} room={room:8s} "
                         f"rooms={len(g.rooms):2d} objects={len(g.objects):3d} "
                         f"wall={time.perf_counter() - t0:5.1f} s")
        sys.stderr.flush()

    if not args.quiet:
        print(f"goal {episode.goal!r} -> {goal.category}"
              f"{''.join(f', {c.kind} {c.value}' for c in goal.constraints)}; "
              f"{len(world.rooms)} rooms, start {episode.start}")
    run = run_episode(scene, episode, goal, agent, body, seed=args.seed, progress=progress)
    if not args.quiet:
        sys.stderr.write("\n")
    res = run.result
    out.mkdir(parents=True, exist_ok=True)
    res_out = {k: v for k, v in res.items() if k != "traceback"}
    (out / "episode.json").write_text(json.dumps(res_out, indent=1) + "\n")
    if not hasattr(agent, "builder"):
        print(f"episode failed before it began: {res.get('error')}", file=sys.stderr)
        return 1
    graph = agent.builder.graph
    (out / "scene_graph.json").write_text(json.dumps(graph.to_dict(), indent=1) + "\n")
    traj = np.asarray(run.sim.trajectory) if run.sim is not None else np.zeros((0, 4))
    with open(out / "trajectory.csv", "w", encoding="utf-8") as f:
        f.write("t,x,y,yaw\n")
        for t, x, y, yaw in traj:
            f.write(f"{t:.2f},{x:.3f},{y:.3f},{yaw:.4f}\n")
    title = (f"{world.name}: \"{episode.goal}\" - {res['stop_reason']}, "
             f"{res['time_s']:.0f} s, SPL {res['spl']:.2f}")
    render_episode(out / "topdown.png", world, agent.perception.map, graph,
                   traj[:, 1:3] if len(traj) else np.zeros((0, 2)), episode.target_ids, title,
                   agent.target)
    print(f"{res['stop_reason']}: success={res['success']} spl={res['spl']:.3f} "
          f"time={res['time_s']:.1f} s path={res['path_length_m']:.1f} m "
          f"(shortest {res['shortest_path_m']}) reasoner calls={res['reasoner_calls']} "
          f"collisions={res['collisions']} wall={time.perf_counter() - t0:.1f} s -> {out}/")
    if res["stop_reason"] == "error":
        print(f"episode failed: {res.get('error')}", file=sys.stderr)
        return 1
    return 0


def _run(args: argparse.Namespace) -> int:
    from sysnav.eval.episodes import Episode, EpisodeMaker, GoalTruth
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.goal import GoalParser
    from sysnav.sim.world_io import load_world

    world = load_world(args.world)
    goal = GoalParser(shared_encoder()).parse(args.goal)
    if args.time_limit <= 0:
        raise SysNavInputError(f"--time-limit must be positive, got {args.time_limit}")
    targets = GoalTruth(world).targets(goal)
    if not targets:
        print(f"note: no instance in {args.world} satisfies {args.goal!r}; the run is scored "
              f"as a search that cannot succeed", file=sys.stderr)
    start = args.start
    if start is None:
        made = EpisodeMaker(args.embodiment).make([("w", world)], 1, args.seed,
                                                  kinds=("plain",))[0]
        start = made.start
    from sysnav.embodiments import get_embodiment
    from sysnav.sim.kinematics import CollisionMap
    body = get_embodiment(args.embodiment)
    if not CollisionMap.build(world, body).free(np.array([start[:2]]), body.radius)[0]:
        raise SysNavInputError(f"--start {start[0]:g},{start[1]:g}: a {body.radius} m robot "
                               f"does not fit there (inside or against an obstacle)")
    ep = Episode("run-0000", str(args.world), start, args.goal, targets, args.time_limit)
    return execute(args, world, ep, Path(args.out))


DEMO_SEED = 11


def _demo(args: argparse.Namespace) -> int:
    from sysnav.eval.episodes import EpisodeMaker
    from sysnav.sim.generator import generate_world

    world = generate_world("apartment", DEMO_SEED, 7)
    ep = EpisodeMaker(args.embodiment).make([("builtin-apartment", world)], 3, DEMO_SEED,
                                            difficulties=("hard",), kinds=("plain",))[2]
    return execute(args, world, ep, Path(args.out))
