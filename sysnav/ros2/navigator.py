"""``sysnav ros2 navigate``: the SysNav agent as a ROS 2 node on the CMU autonomy stack's
interface.

In: registered scans (``map`` frame), the robot's odometry, an equirectangular panorama, and
goals as text at any time. Out: either waypoints for the robot's own base autonomy (as the
official system drives) with the room being explored as the navigation boundary, or
velocity commands from SysNav's base autonomy; always the scene graph as markers, a JSON
status, and the answer when the search ends.

The node works at sensor rate in wall-clock time: each scan is one agent step, taken as it
arrives; the subscriptions keep only the newest message, and a scan older than the newest
odometry by more than ``max_scan_age`` is dropped rather than acted on, so a slow step
(a panorama's fusion) costs the scans that arrived meanwhile, never a growing queue. Every
problem with the input is logged once, by kind, and the status says what the node waits for.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped, PolygonStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CompressedImage, Image, PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from sysnav.agents.protocol import Agent, Mode
from sysnav.control.base_autonomy import point_along
from sysnav.embodiments import Embodiment
from sysnav.eval.metrics import latency_summary
from sysnav.perception.projection import working_image
from sysnav.reasoning.goal import GoalError, GoalParser
from sysnav.ros2.convert import (BadMessage, array_from_image, markers_from_graph,
                                 point_stamped, points_from_cloud, polygon_stamped,
                                 pose_from_odometry, rgb_from_compressed, rgb_from_image,
                                 seconds, twist_from_command)
from sysnav.ros2.topics import Topics
from sysnav.types import Command, Goal, Observation, Panorama, Pose

def sensor_qos(best_effort: bool) -> QoSProfile:
    """The newest message only (a slow step skips what arrived meanwhile). Reliable unless
    asked, as the CMU stack publishes: a panorama is megabytes, and best-effort delivery
    loses the fragments of one now and then; a best-effort driver needs ``best_effort``."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT if best_effort
                      else ReliabilityPolicy.RELIABLE)


EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)


PROBLEM_MEMORY = 10.0


class Output(StrEnum):
    WAYPOINT = "waypoint"
    CMD_VEL = "cmd_vel"


@dataclass(frozen=True)
class NavigatorConfig:
    output: Output = Output.WAYPOINT
    lookahead: float = 3.0
    max_scan_age: float = 0.5
    panorama_timeout: float = 5.0
    odometry_jump: float = 1.0
    status_period: float = 0.5
    graph_period: float = 1.0
    needs_instance: bool = False
    best_effort: bool = False
    working_width: int = 1024


@dataclass
class Latency:
    """Processing time of each agent step, split into scan-only steps and panorama steps."""

    scan_ms: list[float] = field(default_factory=list)
    panorama_ms: list[float] = field(default_factory=list)
    dropped: int = 0

    def summary(self) -> dict[str, Any]:
        return {"scan_ms": latency_summary(self.scan_ms),
                "panorama_ms": latency_summary(self.panorama_ms),
                "scans_dropped": self.dropped}


class Navigator(Node):
    def __init__(self, agent: Agent, body: Embodiment, parser: GoalParser,
                 config: NavigatorConfig = NavigatorConfig(), topics: Topics = Topics(),
                 goal: str | None = None, node_name: str = "sysnav_navigator") -> None:
        super().__init__(node_name)
        self.agent, self.body, self.parser = agent, body, parser
        self.config, self.topics = config, topics
        self.goal: Goal | None = None
        self.goal_text: str | None = None
        self.answered = False
        self.latency = Latency()
        self.problems: dict[str, tuple[str, int, float]] = {}
        self._odom: deque[tuple[float, Pose]] = deque(maxlen=200)
        self._image: tuple[float, np.ndarray] | None = None
        self._depth: tuple[float, np.ndarray] | None = None
        self._instance: tuple[float, np.ndarray] | None = None
        self._pano_used = -math.inf
        self._last_scan = -math.inf
        self._steps = 0
        self._graph_sent = -math.inf
        self._logged: set[str] = set()
        sensors = sensor_qos(config.best_effort)
        # Images first: when a step's image and scan are both waiting, the executor takes
        # the subscriptions in the order they were made.
        self.create_subscription(Image, topics.image, self._on_image, sensors)
        self.create_subscription(CompressedImage, topics.compressed, self._on_compressed,
                                 sensors)
        self.create_subscription(Image, topics.depth, self._on_depth, sensors)
        self.create_subscription(Image, topics.instance, self._on_instance, sensors)
        self.create_subscription(Odometry, topics.odometry, self._on_odometry,
                                 QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20,
                                            reliability=sensors.reliability))
        self.create_subscription(String, topics.instruction, self._on_instruction, EVENT_QOS)
        self.create_subscription(PointCloud2, topics.scan, self._on_scan, sensors)
        self.pub_waypoint = self.create_publisher(PointStamped, topics.way_point, EVENT_QOS)
        self.pub_boundary = self.create_publisher(PolygonStamped, topics.boundary, EVENT_QOS)
        self.pub_cmd = self.create_publisher(TwistStamped, topics.cmd_vel, EVENT_QOS)
        self.pub_graph = self.create_publisher(MarkerArray, topics.scene_graph, EVENT_QOS)
        self.pub_status = self.create_publisher(String, topics.status, EVENT_QOS)
        self.pub_answer = self.create_publisher(String, topics.answer, EVENT_QOS)
        self.create_timer(config.status_period, self.publish_status)
        if goal is not None:
            self.set_goal(goal)

    # -- input problems: one line per kind, and the status names them ------------------

    def problem(self, kind: str, text: str) -> None:
        """Logged the first time a kind of problem appears; the status holds the latest of
        each kind seen in the last ``PROBLEM_MEMORY`` seconds, with how often it came."""
        if kind not in self._logged:
            self._logged.add(kind)
            self.get_logger().warning(f"{kind}: {text}")
        count = self.problems.get(kind, ("", 0, 0.0))[1] + 1
        self.problems[kind] = (text, count, time.monotonic())

    def recent_problems(self) -> dict[str, dict[str, Any]]:
        now = time.monotonic()
        return {k: {"problem": text, "count": n, "seconds_ago": round(now - at, 1)}
                for k, (text, n, at) in sorted(self.problems.items())
                if now - at <= PROBLEM_MEMORY}

    # -- callbacks -------------------------------------------------------------------

    def set_goal(self, text: str) -> bool:
        try:
            goal = self.parser.parse(text)
        except GoalError as exc:
            self.problem("goal", f"{text!r} does not parse: {exc}")
            return False
        if self.goal is None:
            self.agent.reset(goal)
        else:
            self.agent.retarget(goal)
        self.goal, self.goal_text, self.answered = goal, text, False
        self.get_logger().info(f"goal {text!r} -> {goal.category}")
        return True

    def _on_instruction(self, msg: String) -> None:
        if msg.data != self.goal_text:
            self.set_goal(msg.data)

    def _on_odometry(self, msg: Odometry) -> None:
        try:
            pose = pose_from_odometry(msg)
        except BadMessage as exc:
            self.problem("odometry", str(exc))
            return
        t = seconds(msg.header.stamp)
        if self._odom:
            t0, last = self._odom[-1]
            jump = math.hypot(pose.x - last.x, pose.y - last.y)
            if t < t0:
                self.problem("odometry", f"odometry went back in time ({t0:.2f} -> {t:.2f} s)"
                             f"; history cleared")
                self._odom.clear()
            elif jump > self.config.odometry_jump and t - t0 < 0.5:
                self.problem("odometry", f"odometry jumped {jump:.2f} m in {t - t0:.2f} s; "
                             f"taken as a relocalisation")
        self._odom.append((t, pose))

    def _pose_at(self, t: float) -> Pose | None:
        if not self._odom:
            return None
        return min(self._odom, key=lambda e: abs(e[0] - t))[1]

    def _take_image(self, t: float, rgb: np.ndarray) -> None:
        if self._image is not None and rgb.shape != self._image[1].shape:
            self.problem("image", f"panorama size changed from {self._image[1].shape[1]}x"
                         f"{self._image[1].shape[0]} to {rgb.shape[1]}x{rgb.shape[0]}")
        self._image = (t, rgb)

    def _on_image(self, msg: Image) -> None:
        try:
            self._take_image(seconds(msg.header.stamp), rgb_from_image(msg))
        except BadMessage as exc:
            self.problem("image", str(exc))

    def _on_compressed(self, msg: CompressedImage) -> None:
        try:
            self._take_image(seconds(msg.header.stamp), rgb_from_compressed(msg))
        except BadMessage as exc:
            self.problem("image", str(exc))

    def _on_depth(self, msg: Image) -> None:
        try:
            self._depth = (seconds(msg.header.stamp), array_from_image(msg, "32FC1"))
        except BadMessage as exc:
            self.problem("depth", str(exc))

    def _on_instance(self, msg: Image) -> None:
        try:
            self._instance = (seconds(msg.header.stamp), array_from_image(msg, "32SC1"))
        except BadMessage as exc:
            self.problem("instance", str(exc))

    def _panorama(self) -> Panorama | None:
        """The newest panorama not used yet, once its parts (depth, and the instance ids for
        the simulated detector) with the same stamp are in."""
        if self._image is None or self._image[0] <= self._pano_used:
            return None
        t, rgb = self._image
        depth = self._depth[1] if self._depth is not None and self._depth[0] == t else None
        inst = self._instance[1] if self._instance is not None and self._instance[0] == t \
            else None
        if self.config.needs_instance and (inst is None or depth is None):
            return None
        pose = self._pose_at(t)
        if pose is None:
            return None
        h, w = rgb.shape[:2]
        for name, arr in (("depth", depth), ("instance", inst)):
            if arr is not None and arr.shape != (h, w):
                self.problem(name, f"{name} image of {arr.shape[1]}x{arr.shape[0]} for a "
                             f"{w}x{h} panorama")
                return None
        self._pano_used = t
        cam = Pose(pose.x, pose.y, pose.z + self.body.camera_height, pose.yaw)
        full = None
        if inst is None:
            # A camera's own image (a Theta Z1 streams 3840x1920): the map and the fusion
            # take it at the working width, the detector may look into the whole.
            rgb, depth, full = working_image(rgb, depth, self.config.working_width)
            h, w = rgb.shape[:2]
        return Panorama(rgb, depth if depth is not None else np.zeros((h, w), np.float32),
                        cam, inst, image_id=f"pano_{t:.3f}", full=full)

    def _on_scan(self, msg: PointCloud2) -> None:
        t = seconds(msg.header.stamp)
        if t <= self._last_scan:
            return
        if self._odom and self._odom[-1][0] - t > self.config.max_scan_age:
            self.latency.dropped += 1
            return
        try:
            points = points_from_cloud(msg)
        except BadMessage as exc:
            self.problem("scan", str(exc))
            return
        pose = self._pose_at(t)
        if pose is None or self.goal is None:
            return
        self._last_scan = t
        pano = self._panorama()
        if pano is None and t - self._pano_used > self.config.panorama_timeout and \
                math.isfinite(self._pano_used):
            self.problem("panorama", f"no panorama for {t - self._pano_used:.0f} s")
        obs = Observation(t, pose, points, pano)
        t0 = time.perf_counter()
        cmd = self.agent.act(obs)
        ms = (time.perf_counter() - t0) * 1000
        (self.latency.panorama_ms if pano is not None else self.latency.scan_ms).append(ms)
        self._steps += 1
        self._publish_step(cmd, t, pose)

    # -- outputs ---------------------------------------------------------------------

    def _publish_step(self, cmd: Command, t: float, pose: Pose) -> None:
        art = self.agent.artifacts()
        here = np.array([pose.x, pose.y])
        done = cmd.stop or art.mode is Mode.DONE
        if self.config.output is Output.CMD_VEL:
            self.pub_cmd.publish(twist_from_command(Command() if done else cmd, t))
        else:
            goal = art.waypoint if art.waypoint is not None and not done else here
            self.pub_waypoint.publish(point_stamped(
                point_along(art.path, here, self.config.lookahead, goal), pose.z, t))
            graph = art.scene_graph
            room = graph.rooms.get(art.current_room or "") if graph is not None else None
            if room is not None and len(room.polygon) >= 3:
                self.pub_boundary.publish(polygon_stamped(room.polygon, pose.z, t))
        if art.scene_graph is not None and t - self._graph_sent >= self.config.graph_period:
            self._graph_sent = t
            self.pub_graph.publish(markers_from_graph(art.scene_graph, t, art.target))
        if done and not self.answered:
            self.answered = True
            self._answer(art, t)
            self.publish_status()

    def _answer(self, art, t: float) -> None:
        graph = art.scene_graph
        node = graph.objects.get(art.target or "") if graph is not None else None
        found = art.stop_reason == "stopped" and node is not None
        body = {"goal": self.goal_text, "found": bool(found), "t": round(t, 3),
                "stop_reason": str(art.stop_reason) if art.stop_reason else None,
                "reasoner_calls": art.reasoner_calls,
                "reasoner_calls_by_kind": art.reasoner_calls_by_kind}
        if found:
            body.update(object=node.id, category=node.category,
                        position=[round(float(v), 3) for v in node.center])
        self.pub_answer.publish(String(data=json.dumps(body)))
        self.get_logger().info(f"answer: {json.dumps(body)}")

    def waiting_for(self) -> list[str]:
        out = []
        if self.goal is None:
            out.append(f"a goal on {self.topics.instruction}")
        if not self._odom:
            out.append(f"odometry on {self.topics.odometry}")
        if self._last_scan == -math.inf:
            out.append(f"a scan on {self.topics.scan}")
        if self._image is None:
            out.append(f"a panorama on {self.topics.image} or {self.topics.compressed}")
        elif self.config.needs_instance and self._instance is None:
            out.append(f"instance ids on {self.topics.instance} (the simulated detector)")
        return out

    def status(self) -> dict[str, Any]:
        art = self.agent.artifacts() if self.goal is not None else None
        return {
            "goal": self.goal_text, "mode": str(art.mode) if art else "waiting",
            "room": art.current_room if art else None,
            "target": art.target if art else None,
            "stop_reason": str(art.stop_reason) if art and art.stop_reason else None,
            "reasoner_calls": art.reasoner_calls if art else 0,
            "reasoner_calls_by_kind": art.reasoner_calls_by_kind if art else {},
            "graph": ({"rooms": len(art.scene_graph.rooms),
                       "viewpoints": len(art.scene_graph.viewpoints),
                       "objects": len(art.scene_graph.objects)}
                      if art and art.scene_graph is not None else None),
            "steps": self._steps, "output": str(self.config.output),
            "waiting_for": self.waiting_for(), "problems": self.recent_problems(),
            "latency": self.latency.summary(),
        }

    def publish_status(self) -> None:
        self.pub_status.publish(String(data=json.dumps(self.status())))


def spin(navigator: Navigator) -> None:
    """Run until interrupted (Ctrl-C or SIGTERM); the last status is logged on the way out."""
    try:
        rclpy.spin(navigator)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        # The context may be shut down by now (Ctrl-C): straight to stderr, not /rosout.
        print(f"latency: {json.dumps(navigator.latency.summary())}", file=sys.stderr)
