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
    from sysnav.agents.registry import AGENTS
    from sysnav.embodiments import EMBODIMENTS
    from sysnav.cli.reasoner_args import add_reasoner_options
    from sysnav.eval.assemble import DETECTOR_PRESETS
    from sysnav.sim.sensors import CAMERAS
    p.add_argument("--agent", default="sysnav", choices=list(AGENTS),
                   help="the mid level: SysNav's rooms or a frontier baseline")
    p.add_argument("--embodiment", default="wheeled", choices=list(EMBODIMENTS),
                   help="habitat: the Habitat profile (discrete actions, pinhole RGB-D alone)")
    p.add_argument("--detector", default="realistic", choices=list(DETECTOR_PRESETS))
    p.add_argument("--camera", default="theta-z1", choices=list(CAMERAS),
                   help="the 360 degree camera (sim-1k: 1024x512)")
    p.add_argument("--no-early-stop", action="store_true", help="disable early-stop mode")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a config value, e.g. exploration.d_cover=4.5 (repeatable)")
    add_reasoner_options(p, "prior")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--room-vocabulary", choices=["home", "building", "any"],
                   default=default_rooms,
                   help="the environment: the room types the offline reasoner names, and in homes "
                        "lines across open plans (default: %(default)s)")


def register(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="one episode in a world file")
    run.add_argument("--world", required=True)
    run.add_argument("--goal", required=True, help='e.g. "chair, red"')
    run.add_argument("--start", type=_start, default=None, help="x,y,yaw (default: drawn)")
    run.add_argument("--time-limit", type=float, default=240.0)
    run.add_argument("--out", default="runs/run")
    run.add_argument("--record", metavar="RRD", default=None,
                     help="a rerun recording of the episode (extra rerun)")
    _common(run, "any")
    run.set_defaults(handler=_run)
    demo = sub.add_parser("demo", help="one episode in a built-in apartment, offline")
    demo.add_argument("--out", default="runs/demo")
    demo.add_argument("--record", metavar="RRD", default=None,
                      help="a rerun recording of the episode (extra rerun)")
    _common(demo, "home")
    demo.set_defaults(handler=_demo)


def settings_from(args: argparse.Namespace):
    """The ``EvalSettings`` the options name (the config tree with ``--set`` applied)."""
    from sysnav.agents.config import SysNavConfig
    from sysnav.cli.reasoner_args import reasoner_settings
    from sysnav.eval.assemble import EvalSettings

    config = SysNavConfig().with_overrides(
        (["room_policy.early_stop=false"] if args.no_early_stop else []) + list(args.set))
    return EvalSettings(args.agent, detector=args.detector, camera=args.camera,
                        embodiment=args.embodiment,
                        room_vocabulary=args.room_vocabulary, seed=args.seed, config=config,
                        **reasoner_settings(args, EvalSettings()))


def execute(args, world, episode, out: Path) -> int:
    from sysnav.eval.assemble import assemble
    from sysnav.eval.report import reasoner_timeline
    from sysnav.eval.runner import run_episode
    from sysnav.sim.simulator import WorldScene
    from sysnav.viz.episode import render_episode

    t0 = time.perf_counter()
    settings = settings_from(args)
    parts = assemble(WorldScene(world), episode, settings, args.seed)
    goal = parts.goal

    def progress(t: float, art) -> None:
        if args.quiet:
            return
        g = art.scene_graph
        room = art.current_room or "-"
        sys.stderr.write(f"\r  t={t:5.0f} s  mode={art.mode:8s} room={room:8s} "
                         f"rooms={len(g.rooms):2d} objects={len(g.objects):3d} "
                         f"wall={time.perf_counter() - t0:5.1f} s")
        sys.stderr.flush()

    if not args.quiet:
        print(f"goal {episode.goal!r} -> {goal.category}"
              f"{''.join(f', {c.kind} {c.value}' for c in goal.constraints)}; "
              f"{len(world.rooms)} rooms, start {episode.start}, agent {settings.agent}")
    out.mkdir(parents=True, exist_ok=True)
    record = Path(args.record) if args.record else None
    if record is not None:
        from sysnav.eval.recording import require_rerun
        require_rerun()
    run = run_episode(parts, episode, seed=args.seed, progress=progress,
                      transcript=out / "reasoner.jsonl", record=record)
    if not args.quiet:
        sys.stderr.write("\n")
    res = run.result.to_dict()
    out.mkdir(parents=True, exist_ok=True)
    res_out = {k: v for k, v in res.items() if k != "traceback"}
    res_out["settings"] = settings.to_dict()
    (out / "episode.json").write_text(json.dumps(res_out, indent=1) + "\n")
    art = run.agent.artifacts()
    if art.scene_graph is None or art.map is None:
        print(f"episode failed before it began: {res.get('error')}", file=sys.stderr)
        return 1
    graph = art.scene_graph
    (out / "scene_graph.json").write_text(json.dumps(graph.to_dict(), indent=1) + "\n")
    traj = np.asarray(run.sim.trajectory) if run.sim is not None else np.zeros((0, 4))
    with open(out / "trajectory.csv", "w", encoding="utf-8") as f:
        f.write("t,x,y,yaw\n")
        for t, x, y, yaw in traj:
            f.write(f"{t:.2f},{x:.3f},{y:.3f},{yaw:.4f}\n")
    title = (f"{world.name}: \"{episode.goal}\" - {res['stop_reason']}, "
             f"{res['time_s']:.0f} s, SPL {res['spl']:.2f}")
    render_episode(out / "topdown.png", world, art.map, graph,
                   traj[:, 1:3] if len(traj) else np.zeros((0, 2)), episode.target_ids, title,
                   art.target)
    print(f"{res['stop_reason']}: success={res['success']} spl={res['spl']:.3f} "
          f"time={res['time_s']:.1f} s path={res['path_length_m']:.1f} m "
          f"(shortest {res['shortest_path_m']}) reasoner calls={res['reasoner_calls']} "
          f"collisions={res['collisions']} wall={time.perf_counter() - t0:.1f} s -> {out}/")
    timeline = reasoner_timeline(out / "reasoner.jsonl")
    if timeline and not args.quiet:
        print("reasoner decisions (time, question, answer; all in reasoner.jsonl):")
        print("\n".join(f"  {line}" for line in timeline))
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


def _demo(args: argparse.Namespace) -> int:
    from sysnav.eval.episodes import demo_episode

    world, ep = demo_episode(args.embodiment)
    return execute(args, world, ep, Path(args.out))
