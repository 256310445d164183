"""``sysnav ros2 navigate`` and ``sysnav ros2 sim``: SysNav on ROS 2 (extra ``ros2``).

Without the extra each says in one line how to install it (exit status 2).
"""

from __future__ import annotations

import argparse
import json
import signal
from pathlib import Path

from sysnav.errors import SysNavInputError

INSTALL = "sysnav ros2 needs ROS 2's Python packages: pip install 'sysnav[ros2]'"


def _rclpy():
    try:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
    except ImportError:
        raise SysNavInputError(INSTALL) from None
    from sysnav.ros2.transport import configure_transport
    configure_transport()
    return rclpy, SingleThreadedExecutor


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def register(sub: argparse._SubParsersAction) -> None:
    from sysnav.cli.run_cmd import _common, _start

    ros = sub.add_parser("ros2", help="SysNav as ROS 2 nodes (extra ros2)")
    nodes = ros.add_subparsers(dest="node", required=True, parser_class=type(ros))
    nav = nodes.add_parser("navigate", help="the navigator node on the CMU autonomy stack's "
                                            "topics")
    nav.add_argument("--goal", default=None,
                     help="the first goal (else: wait for /target_object_instruction)")
    nav.add_argument("--output", choices=["waypoint", "cmd_vel"], default="waypoint",
                     help="waypoints for the robot's base autonomy (default), or velocity "
                          "commands from SysNav's own")
    nav.add_argument("--world", default=None,
                     help="the world the simulated detector reads (with sysnav ros2 sim)")
    nav.add_argument("--weights", default=None,
                     help="an open-vocabulary detector's weights (YOLO-World, ultralytics): "
                          "the detector for a real robot")
    nav.add_argument("--remap", action="append", default=[], metavar="NAME:=TOPIC",
                     help="a topic of another name, e.g. scan:=/velodyne_cloud (repeatable)")
    nav.add_argument("--lookahead", type=_positive, default=3.0,
                     help="metres along the path for each waypoint (default: %(default)s)")
    nav.add_argument("--best-effort", action="store_true",
                     help="subscribe to the sensors best-effort (a driver that publishes so); "
                          "default: reliable, as the CMU stack publishes")
    nav.add_argument("--stats", default=None, metavar="JSON",
                     help="write the latency per scan and per panorama here on exit")
    _common(nav, "any")
    nav.set_defaults(handler=_navigate)
    sim = nodes.add_parser("sim", help="the simulator as a ROS 2 robot")
    sim.add_argument("--world", required=True)
    sim.add_argument("--start", type=_start, default=None, help="x,y,yaw (default: drawn)")
    sim.add_argument("--embodiment", default="wheeled",
                     choices=["wheeled", "quadruped", "humanoid"])
    sim.add_argument("--goal", default=None, help="announced on /target_object_instruction "
                                                  "and scored")
    sim.add_argument("--follow", choices=["way_point", "cmd_vel"], default="way_point")
    sim.add_argument("--rate", type=_positive, default=1.0,
                     help="simulated seconds per wall-clock second (default: real time)")
    sim.add_argument("--lockstep", action="store_true",
                     help="each step waits for the navigator's answer to the last one")
    sim.add_argument("--time-limit", type=_positive, default=240.0)
    sim.add_argument("--stay", action="store_true",
                     help="keep running after an answer (for further goals)")
    sim.add_argument("--out", default="runs/ros2")
    sim.add_argument("--record", default=None, metavar="FILE.mcap",
                     help="every topic as a rosbag2 MCAP file")
    sim.add_argument("--remap", action="append", default=[], metavar="NAME:=TOPIC")
    sim.add_argument("--seed", type=int, default=0)
    sim.set_defaults(handler=_sim)


def _interruptible() -> None:
    """SIGTERM ends a node as Ctrl-C does (a launcher or a test stops it so)."""
    def stop(signum, frame) -> None:
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, stop)


def _detector(args: argparse.Namespace, seed: int):
    if args.weights is not None:
        from sysnav.perception.ultralytics_detector import (UltralyticsConfig,
                                                            UltralyticsDetector)
        return UltralyticsDetector(UltralyticsConfig(weights=args.weights)), False
    if args.world is None:
        raise SysNavInputError("a detector is needed: --weights FILE (a robot's camera) or "
                               "--world FILE (the simulated detector, with sysnav ros2 sim)")
    from sysnav.sim.sim_detector import SimDetector
    from sysnav.sim.simulator import WorldScene
    from sysnav.sim.world_io import load_world

    scene = WorldScene(load_world(args.world))
    return SimDetector(scene.world, scene.mesh, args.detector, seed=seed), True


def _navigate(args: argparse.Namespace) -> int:
    rclpy, Executor = _rclpy()
    from sysnav.agents.registry import make_agent
    from sysnav.cli.run_cmd import settings_from
    from sysnav.embodiments import get_embodiment
    from sysnav.eval.assemble import check_settings, make_reasoner
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.goal import GoalParser
    from sysnav.ros2.navigator import Navigator, NavigatorConfig, Output, spin
    from sysnav.ros2.topics import Topics

    settings = settings_from(args)
    if settings.reasoner == "oracle":
        raise SysNavInputError("--reasoner oracle reads world truth; the navigator takes "
                               "prior, vlm or replay:PATH")
    check_settings(settings)
    topics = Topics().remapped(args.remap)
    body = get_embodiment(settings.embodiment)
    detector, simulated = _detector(args, settings.seed)
    reasoner = make_reasoner(settings, None, [], "ros2")
    agent = make_agent(settings.agent, body, detector, reasoner, settings.agent_config(),
                       settings.seed)
    parser = GoalParser(shared_encoder())
    if args.goal is not None:
        parser.parse(args.goal)
    config = NavigatorConfig(output=Output(args.output), lookahead=args.lookahead,
                             needs_instance=simulated, best_effort=args.best_effort)
    _interruptible()
    rclpy.init()
    node = Navigator(agent, body, parser, config, topics, args.goal)
    try:
        spin(node)
    finally:
        if args.stats:
            Path(args.stats).write_text(json.dumps(node.status(), indent=1) + "\n")
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def _sim(args: argparse.Namespace) -> int:
    rclpy, Executor = _rclpy()
    import numpy as np

    from sysnav.embodiments import EMBODIMENTS, get_embodiment
    from sysnav.eval.episodes import EpisodeMaker
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.goal import GoalParser
    from sysnav.ros2.sim_node import SimNode, SimNodeConfig
    from sysnav.ros2.topics import Topics
    from sysnav.sim.kinematics import CollisionMap
    from sysnav.sim.simulator import WorldScene
    from sysnav.sim.world_io import load_world
    from sysnav.types import Pose

    if args.embodiment not in EMBODIMENTS or args.embodiment == "habitat":
        raise SysNavInputError(f"--embodiment {args.embodiment!r}: the ROS 2 robot is one of "
                               f"{', '.join(e for e in EMBODIMENTS if e != 'habitat')}")
    world = load_world(args.world)
    body = get_embodiment(args.embodiment)
    start = args.start
    if start is None:
        start = EpisodeMaker(args.embodiment).make([("w", world)], 1, args.seed,
                                                   kinds=("plain",))[0].start
    if not CollisionMap.build(world, body).free(np.array([start[:2]]), body.radius)[0]:
        raise SysNavInputError(f"--start {start[0]:g},{start[1]:g}: a {body.radius} m robot "
                               f"does not fit there (inside or against an obstacle)")
    parser = GoalParser(shared_encoder())
    if args.goal is not None:
        parser.parse(args.goal)
    if args.record is not None and not args.record.endswith(".mcap"):
        raise SysNavInputError(f"--record {args.record}: the file must end in .mcap")
    config = SimNodeConfig(follow=args.follow, rate=args.rate, lockstep=args.lockstep,
                           time_limit=args.time_limit, stay=args.stay)
    topics = Topics().remapped(args.remap)
    _interruptible()
    rclpy.init()
    node = SimNode(WorldScene(world), body, Pose(start[0], start[1], 0.0, start[2]), parser,
                   Path(args.out), config, topics, args.goal,
                   Path(args.record) if args.record else None, args.seed)
    executor = Executor()
    executor.add_node(node)
    try:
        results = node.run(executor)
    except KeyboardInterrupt:
        results = node.results
    finally:
        if node.recorder is not None:
            node.recorder.close()
        executor.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    for r in results:
        print(f"{r['goal']!r}: {r['stop_reason']} success={r['success']} spl={r['spl']:.3f} "
              f"time={r['time_s']:.1f} s path={r['path_length_m']:.1f} m")
    return 0 if results or args.goal is None else 1

