"""``sysnav ros2 sim``: the embedded simulator served as a ROS 2 robot on the CMU autonomy
stack's topics, as that stack's own simulator serves its worlds.

Each step (``SimConfig.dt`` of simulated time) it publishes ``/clock``, the odometry and the
registered scan, and at panorama rate the panorama with its depth and instance ids (the
simulated detector's input, stamped as the image). It drives by the newest ``/cmd_vel``, or
follows ``/way_point`` with SysNav's base autonomy on a map of its own scans, as a robot's
base would. In real time (``rate`` 1) the world does not wait for the navigator; with
``lockstep`` each step waits for the navigator's answer to the last one (a command or a
waypoint stamped with its time), so a run is as reproducible as ``sysnav run``.

When the navigator answers on ``/target_object_answer`` the episode is scored as ``sysnav
run`` scores it and written to ``episode.json`` (later goals, heard on
``/target_object_instruction``, to ``episode-2.json`` and on).
"""

from __future__ import annotations

import json
import math
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, PolygonStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from sysnav.control.base_autonomy import AutonomyConfig, BaseAutonomy
from sysnav.embodiments import Embodiment
from sysnav.eval.episodes import GoalTruth
from sysnav.eval.metrics import spl, spt
from sysnav.eval.runner import EpisodeResult
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.perception.pipeline import fold_scan
from sysnav.reasoning.goal import GoalError, GoalParser
from sysnav.ros2.convert import (BadMessage, cloud_from_points, command_from_twist,
                                 image_from_array, image_from_rgb, odometry_from_pose, seconds,
                                 stamp, xy_from_point)
from sysnav.ros2.recorder import BagRecorder
from sysnav.ros2.topics import Topics
from sysnav.sim.scoring import EpisodeScorer
from sysnav.sim.simulator import Simulator, WorldScene
from sysnav.types import Command, Observation, Pose

RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.RELIABLE)
FOLLOW_TOLERANCE = 0.05
HISTORY = 600


@dataclass(frozen=True)
class SimNodeConfig:
    follow: str = "way_point"
    rate: float = 1.0
    lockstep: bool = False
    step_timeout: float = 5.0
    time_limit: float = 240.0
    stay: bool = False
    command_timeout: float = 0.5


@dataclass(frozen=True)
class Snapshot:
    """The world's counters after a step, so that an answer is scored at the step it
    answers, however late it arrives."""

    t: float
    pose: Pose
    path: float
    collisions: int
    steps: int


@dataclass
class Scoring:
    """One goal's episode: the world when it was given (where the robot was, the counters)."""

    goal: str
    index: int
    target_ids: list[str]
    start: Snapshot
    shortest: float


class SimNode(Node):
    def __init__(self, scene: WorldScene, body: Embodiment, start: Pose, parser: GoalParser,
                 out: Path, config: SimNodeConfig = SimNodeConfig(), topics: Topics = Topics(),
                 goal: str | None = None, record: Path | None = None, seed: int = 0) -> None:
        super().__init__("sysnav_sim")
        self.scene, self.body, self.parser = scene, body, parser
        self.out, self.config, self.topics = out, config, topics
        self.sim = Simulator(scene, body, seed=seed)
        self.scorer_cache: dict[tuple[str, ...], EpisodeScorer] = {}
        self.obs = self.sim.reset(start)
        self.history: deque[Snapshot] = deque(maxlen=HISTORY)
        self._remember()
        self.recorder = BagRecorder(record) if record is not None else None
        self.goal = goal
        self.scoring: Scoring | None = None
        self.results: list[dict[str, Any]] = []
        self.finished = False
        self.status: dict[str, Any] = {}
        self._twist: tuple[float, Command] | None = None
        self._waypoint: np.ndarray | None = None
        self._response = -math.inf
        self._announced = -math.inf
        self.map = OccupancyMap(MapConfig().resolved(body), seed=seed)
        # A base that stops where it is sent: the navigator's approach poses are exact to
        # a few centimetres (the CMU local planner's stop distance is a parameter too).
        self.nav = BaseAutonomy(body, AutonomyConfig(goal_tolerance=FOLLOW_TOLERANCE))
        # Sensor streams keep one message: a reliable writer with a deeper history holds
        # back its acknowledgements for a heartbeat period (seconds), which lockstep waits on.
        pubs = {"clock": (Clock, topics.clock), "odometry": (Odometry, topics.odometry),
                "scan": (PointCloud2, topics.scan), "image": (Image, topics.image),
                "depth": (Image, topics.depth), "instance": (Image, topics.instance),
                "instruction": (String, topics.instruction)}
        self.pubs = {k: (self.create_publisher(cls, name, SENSOR if k in (
            "scan", "image", "depth", "instance", "odometry") else RELIABLE), name)
            for k, (cls, name) in pubs.items()}
        self._listen(TwistStamped, topics.cmd_vel, self._on_twist)
        self._listen(PointStamped, topics.way_point, self._on_waypoint)
        self._listen(String, topics.answer, self._on_answer)
        self._listen(String, topics.status, self._on_status)
        self._listen(String, topics.instruction, self._on_instruction)
        self._listen(PolygonStamped, topics.boundary, None)
        self._listen(MarkerArray, topics.scene_graph, None)
        if goal is not None:
            self._begin(goal)

    def _listen(self, cls, name: str, handler) -> None:
        def on(msg) -> None:
            if self.recorder is not None:
                self.recorder.write(name, msg, self.sim.t)
            if handler is not None:
                handler(msg)
        self.create_subscription(cls, name, on, RELIABLE)

    def _publish(self, key: str, msg) -> None:
        pub, name = self.pubs[key]
        pub.publish(msg)
        if self.recorder is not None:
            self.recorder.write(name, msg, self.sim.t)

    # -- goals and scoring -----------------------------------------------------------

    def _begin(self, text: str) -> None:
        try:
            goal = self.parser.parse(text)
        except GoalError as exc:
            self.get_logger().warning(f"goal {text!r} does not parse ({exc}); not scored")
            self.goal = text
            self.scoring = None
            return
        targets = GoalTruth(self.scene.world).targets(goal)
        if not targets:
            self.get_logger().warning(f"no instance in the world satisfies {text!r}; scored "
                                      f"as a search that cannot succeed")
        start = self.history[-1]
        self.goal = text
        self.scoring = Scoring(text, len(self.results) + 1, targets, start,
                               self._scorer(targets).shortest_path(start.pose))

    def _scorer(self, targets: list[str]) -> EpisodeScorer:
        key = tuple(targets)
        if key not in self.scorer_cache:
            self.scorer_cache[key] = EpisodeScorer(self.scene, self.body, targets)
        return self.scorer_cache[key]

    def _on_instruction(self, msg: String) -> None:
        if msg.data != self.goal:
            self._begin(msg.data)

    def _on_status(self, msg: String) -> None:
        try:
            self.status = json.loads(msg.data)
        except ValueError:
            self.status = {}

    def _on_answer(self, msg: String) -> None:
        try:
            body = json.loads(msg.data)
        except ValueError:
            self.get_logger().warning("an answer that is not JSON; ignored")
            return
        if self.scoring is None or body.get("goal") != self.scoring.goal:
            return
        self._finish("stopped" if body.get("stop_reason") == "stopped" else
                     str(body.get("stop_reason") or "gave_up"), body)

    def _remember(self) -> None:
        sim = self.sim
        self.history.append(Snapshot(sim.t, sim.true_pose, sim.path_length, sim.collisions,
                                     sim.steps))

    def _at(self, t: float | None) -> Snapshot:
        """The world as it was at step ``t`` (the newest where ``t`` is unknown or gone)."""
        now = self.history[-1]
        if t is None:
            return now
        best = min(self.history, key=lambda h: abs(h.t - t))
        return best if abs(best.t - t) <= self.sim.config.dt / 2 else now

    def _finish(self, reason: str, answer: dict[str, Any] | None = None) -> None:
        s = self.scoring
        if s is None:
            return
        self.scoring = None
        answer = answer or {}
        t = answer.get("t")
        at = self._at(float(t) if isinstance(t, (int, float)) else None)
        success = False
        if reason == "stopped":
            success = self._scorer(s.target_ids).check(at.pose).success
            reason = "success" if success else "wrong_object"
        length = at.path - s.start.path
        elapsed = at.t - s.start.t
        finite = math.isfinite(s.shortest)
        res = EpisodeResult(f"ros2-{s.index:04d}", "sysnav", s.goal, None)
        res.success = bool(success)
        res.spl = spl(success, s.shortest, length) if finite else 0.0
        res.spt = spt(success, elapsed, self.config.time_limit)
        res.time_s = round(elapsed, 2)
        res.path_length_m = round(length, 3)
        res.shortest_path_m = round(s.shortest, 3) if finite else None
        res.stop_reason = reason
        counts = answer if "reasoner_calls" in answer else self.status
        res.reasoner_calls = int(counts.get("reasoner_calls", 0))
        res.reasoner_calls_by_kind = dict(counts.get("reasoner_calls_by_kind", {}))
        res.collisions = at.collisions - s.start.collisions
        res.steps = at.steps - s.start.steps
        out = res.to_dict()
        out["follow"] = self.config.follow
        out["latency"] = self.status.get("latency")
        self.out.mkdir(parents=True, exist_ok=True)
        name = "episode.json" if s.index == 1 else f"episode-{s.index}.json"
        (self.out / name).write_text(json.dumps(out, indent=1) + "\n")
        self.results.append(out)
        self.get_logger().info(f"{s.goal!r}: {reason}, SPL {res.spl:.3f}, "
                               f"{elapsed:.1f} s -> {self.out / name}")
        if not self.config.stay:
            self.finished = True

    # -- the robot -------------------------------------------------------------------

    def _on_twist(self, msg: TwistStamped) -> None:
        try:
            self._twist = (seconds(msg.header.stamp), command_from_twist(msg))
        except BadMessage as exc:
            self.get_logger().warning(str(exc))
            return
        self._response = max(self._response, seconds(msg.header.stamp))

    def _on_waypoint(self, msg: PointStamped) -> None:
        try:
            xy = xy_from_point(msg)
        except BadMessage as exc:
            self.get_logger().warning(str(exc))
            return
        if self._waypoint is None or np.linalg.norm(xy - self._waypoint) > 0.02:
            self._waypoint = xy
            self.nav.set_waypoint(xy)
        self._response = max(self._response, seconds(msg.header.stamp))

    def _publish_observation(self, obs: Observation) -> None:
        t = obs.t
        self._publish("clock", Clock(clock=stamp(t)))
        pano = obs.panorama
        if pano is not None:
            self._publish("image", image_from_rgb(pano.rgb, t))
            self._publish("depth", image_from_array(pano.depth, "32FC1", t))
            if pano.instance is not None:
                self._publish("instance", image_from_array(pano.instance, "32SC1", t))
        self._publish("odometry", odometry_from_pose(obs.pose, t))
        if self.config.lockstep:
            self._delivered("odometry", *(("image", "depth", "instance") if pano else ()))
        self._publish("scan", cloud_from_points(obs.lidar, t))
        if self.goal is not None and self.status.get("goal") != self.goal and \
                time.monotonic() - self._announced > 1.0:
            self._announced = time.monotonic()
            self._publish("instruction", String(data=self.goal))

    def _delivered(self, *keys: str) -> None:
        """Wait until every reliable subscriber holds what was just published on ``keys``:
        DDS orders nothing across topics, and over UDP a megabyte panorama can land after
        the scan of its step, which the navigator would then take without it."""
        wait = Duration(seconds=self.config.step_timeout)
        for key in keys:
            pub, name = self.pubs[key]
            if not pub.wait_for_all_acked(wait):
                self.get_logger().warning(f"{name} not acknowledged within "
                                          f"{self.config.step_timeout:.1f} s", once=True)

    def _command(self, obs: Observation) -> Command:
        if self.config.follow == "cmd_vel":
            if self._twist is None or obs.t - self._twist[0] > self.config.command_timeout:
                return Command()
            return self._twist[1]
        origin = np.array([obs.pose.x, obs.pose.y, obs.pose.z + self.body.lidar_height])
        fold_scan(self.map, self.body, obs.lidar, origin, obs.pose, obs.bumped)
        return self.nav.step(obs.pose, self.map, obs.t, obs.bumped, obs.lidar)

    def run(self, executor: SingleThreadedExecutor) -> list[dict[str, Any]]:
        """Step the world until the goal is answered (or every goal, with ``stay``, until
        interrupted) or the time limit passes."""
        cfg = self.config
        period = self.sim.config.dt / cfg.rate if cfg.rate > 0 else 0.0
        while not self.finished:
            obs = self.obs
            self._publish_observation(obs)
            wait = cfg.step_timeout if cfg.lockstep else period
            deadline = time.monotonic() + wait
            again = time.monotonic() + 1.0
            while not self.finished:
                if cfg.lockstep and self._response >= obs.t - 1e-6:
                    break
                now = time.monotonic()
                if self._response == -math.inf:
                    # Nobody has answered yet: the navigator is starting (or has not got
                    # the goal). The world waits, offering the first step again, so that
                    # the episode's clock starts with the navigator.
                    deadline = now + wait
                    if now >= again:
                        again = now + 1.0
                        self._publish_observation(obs)
                if now >= deadline:
                    break
                executor.spin_once(timeout_sec=min(deadline - now, 0.02))
            if self.finished:
                break
            if self.scoring is not None and self.sim.t - self.scoring.start.t >= cfg.time_limit:
                self._finish("time_limit")
                if self.finished:
                    break
            self.obs = self.sim.step(self._command(obs))
            self._remember()
        if self.recorder is not None:
            self.recorder.close()
        return self.results
