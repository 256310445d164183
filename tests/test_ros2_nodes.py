"""``sysnav ros2 navigate`` and ``sysnav ros2 sim`` as real processes talking over Fast DDS,
each test in its own ROS domain so that parallel tests do not hear each other."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import Header, String

from sysnav.eval.assemble import EvalSettings, assemble
from sysnav.eval.episodes import demo_episode
from sysnav.eval.runner import run_episode
from sysnav.ros2.convert import (cloud_from_points, image_from_rgb, odometry_from_pose,
                                 seconds, stamp)
from sysnav.ros2.transport import configure_transport
from sysnav.sim.simulator import WorldScene
from sysnav.sim.world_io import save_world
from tests.cli import run_cli
from sysnav.types import Pose

pytestmark = pytest.mark.slow
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)
_DOMAINS = iter(range(8))


def _domain() -> int:
    """A ROS domain of this test's own: one block of eight per xdist worker."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    return 20 + 8 * int(worker[2:] or 0) + next(_DOMAINS)


@pytest.fixture(scope="module")
def demo(tmp_path_factory) -> tuple[Path, str, str, dict]:
    """The demo episode as a world file, its start and goal, and ``sysnav run``'s result
    with the 1024x512 camera: the simulator node publishes the working image alone."""
    world, ep = demo_episode("wheeled")
    path = tmp_path_factory.mktemp("ros2") / "demo.json"
    save_world(world, path)
    parts = assemble(WorldScene(world), ep, EvalSettings(room_vocabulary="any",
                                                         camera="sim-1k"), 0)
    ref = run_episode(parts, ep).result.to_dict()
    start = ",".join(f"{v}" for v in ep.start)
    return path, start, ep.goal, ref


# Fast DDS over UDP alone, as where shared memory is unavailable: a megabyte panorama then
# lands well after the small messages published after it.
UDP_ONLY = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="udp_only" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>udp</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""


def _env(domain: int, **extra: str) -> dict[str, str]:
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), HF_HUB_OFFLINE="1",
                PYTHONUNBUFFERED="1", **extra)


def _sysnav(args: list[str], domain: int, log: Path, **env: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sysnav.cli.main", *args],
                            env=_env(domain, **env), stdout=open(log, "w"),
                            stderr=subprocess.STDOUT, cwd=Path(__file__).resolve().parents[1])


def _stop(proc: subprocess.Popen) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def _navigate(world: Path, out: Path, domain: int, *extra: str, **env: str
              ) -> subprocess.Popen:
    return _sysnav(["ros2", "navigate", "--world", str(world), "--stats",
                    str(out / "nav.json"), *extra], domain, out / "nav.log", **env)


def _pair(demo, tmp_path: Path, follow: str, output: str, *sim_args: str,
          **env: str) -> dict:
    world, start, goal, _ = demo
    domain = _domain()
    nav = _navigate(world, tmp_path, domain, "--output", output, **env)
    sim = _sysnav(["ros2", "sim", "--world", str(world), "--start", start, "--goal", goal,
                   "--follow", follow, "--out", str(tmp_path), "--time-limit", "120",
                   *sim_args], domain, tmp_path / "sim.log", **env)
    try:
        assert sim.wait(300) == 0, (tmp_path / "sim.log").read_text()[-2000:]
    finally:
        _stop(sim)
        _stop(nav)
    return json.loads((tmp_path / "episode.json").read_text())


def _close(res: dict, ref: dict) -> None:
    assert ref["success"] and res["success"], res
    assert res["stop_reason"] == "success"
    assert abs(res["spl"] - ref["spl"]) <= 0.1 * ref["spl"], (res["spl"], ref["spl"])
    assert res["collisions"] == 0


@pytest.mark.parametrize("follow,output", [("cmd_vel", "cmd_vel"), ("way_point", "waypoint")])
def test_sim_and_navigator_in_two_processes_find_the_demo_target(demo, tmp_path, follow,
                                                                 output):
    """In lockstep (each simulated step waits for the navigator's answer); both output
    modes. Driven by velocity the run is ``sysnav run``'s to the step, over UDP too."""
    env = {}
    if output == "cmd_vel":
        (tmp_path / "udp.xml").write_text(UDP_ONLY)
        env = {"FASTDDS_DEFAULT_PROFILES_FILE": str(tmp_path / "udp.xml")}
    res = _pair(demo, tmp_path, follow, output, "--lockstep",
                "--record", str(tmp_path / "run.mcap"), **env)
    _close(res, demo[3])
    if output == "cmd_vel":
        ref = demo[3]
        assert (res["steps"], res["reasoner_calls"]) == (ref["steps"], ref["reasoner_calls"])
        assert res["spl"] == pytest.approx(ref["spl"], abs=1e-9)
    assert res["follow"] == follow and res["latency"]["scan_ms"]["n"] > 100
    # Every topic both ways is in the bag, as many times as the run made it.
    counts: dict[str, int] = {}
    stamps: dict[str, set[float]] = {}
    last: dict[str, object] = {}
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            last[channel.topic] = msg
            head = getattr(msg, "header", None)
            if head is not None:
                stamps.setdefault(channel.topic, set()).add(seconds(head.stamp))
    # One scan and odometry a step, a panorama a second (the first step is offered again
    # until the navigator has started), up to the answered step and a step or two more
    # while the answer was on its way.
    steps = res["steps"]
    scans = sorted(stamps["/registered_scan"])
    assert scans == sorted(stamps["/state_estimation"])
    assert np.allclose(scans, 0.1 * np.arange(len(scans)))
    assert steps + 1 <= len(scans) <= steps + 3
    assert counts["/clock"] == counts["/registered_scan"] == counts["/state_estimation"]
    assert counts["/camera/image"] == counts["/camera/depth"] == counts["/camera/instance"]
    assert len(stamps["/camera/image"]) == int(scans[-1] + 1e-6) + 1
    out_topic = "/cmd_vel" if output == "cmd_vel" else "/way_point"
    assert counts[out_topic] >= 0.8 * steps
    assert counts["/sysnav/status"] >= 2 and counts["/target_object_answer"] == 1
    if output == "waypoint":
        assert counts["/navigation_boundary"] > 0
    answer = json.loads(last["/target_object_answer"].data)
    assert answer["found"] and answer["category"] == "bookshelf"
    # The scene graph as markers: room outlines and names, objects with their names.
    markers = last["/sysnav/scene_graph"].markers
    by_ns: dict[str, list] = {}
    for mk in markers:
        by_ns.setdefault(mk.ns, []).append(mk)
    assert len(by_ns["rooms"]) >= 2 and len(by_ns["room_names"]) >= 2
    assert len(by_ns["objects"]) == len(by_ns["object_names"]) >= 10
    assert "bookshelf" in {mk.text for mk in by_ns["object_names"]}
    assert all(len(mk.points) >= 4 for mk in by_ns["rooms"])


def test_real_time_run_finds_the_demo_target(demo, tmp_path):
    """The world does not wait for the navigator: a slow step costs scans, not a queue."""
    res = _pair(demo, tmp_path, "way_point", "waypoint")
    assert res["success"] and res["collisions"] == 0
    assert res["spl"] >= 0.8 * demo[3]["spl"]


class _Probe(Node):
    """A test's own node: publishes what it is given, keeps the last status and answers."""

    def __init__(self) -> None:
        super().__init__("probe")
        self.status: list[dict] = []
        self.answers: list[dict] = []
        self.create_subscription(String, "/sysnav/status",
                                 lambda m: self.status.append(json.loads(m.data)), RELIABLE)
        self.create_subscription(String, "/target_object_answer",
                                 lambda m: self.answers.append(json.loads(m.data)), RELIABLE)
        self.pubs = {}

    def send(self, cls, topic: str, msg) -> None:
        if topic not in self.pubs:
            self.pubs[topic] = self.create_publisher(cls, topic, RELIABLE)
        self.pubs[topic].publish(msg)

    def spin_until(self, check, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            rclpy.spin_once(self, timeout_sec=0.05)
            if check():
                return True
        return False


@pytest.fixture
def probe(request):
    domain = _domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    configure_transport()
    rclpy.init()
    node = _Probe()
    node.domain = domain
    yield node
    node.destroy_node()
    rclpy.shutdown()


def test_a_second_goal_searches_again_on_the_same_scene_graph(demo, tmp_path, probe):
    world, start, goal, _ = demo
    nav = _navigate(world, tmp_path, probe.domain, "--output", "cmd_vel")
    sim = _sysnav(["ros2", "sim", "--world", str(world), "--start", start, "--goal", goal,
                   "--follow", "cmd_vel", "--lockstep", "--stay", "--out", str(tmp_path)],
                  probe.domain, tmp_path / "sim.log")
    try:
        assert probe.spin_until(lambda: probe.answers, 240), (tmp_path / "nav.log").read_text()
        assert probe.answers[0]["found"]
        probe.spin_until(lambda: probe.status and probe.status[-1]["graph"], 5)
        before = probe.status[-1]["graph"]
        second = "refrigerator"
        probe.send(String, "/target_object_instruction", String(data=second))
        assert probe.spin_until(lambda: any(s["goal"] == second for s in probe.status), 20)
        first_status = next(s for s in probe.status if s["goal"] == second)
        # The graph is kept: every room and object found for the first goal is still there.
        assert first_status["graph"]["objects"] >= before["objects"] > 0
        assert first_status["graph"]["rooms"] >= before["rooms"] > 0
        assert probe.spin_until(lambda: len(probe.answers) >= 2, 240)
        assert probe.answers[1]["goal"] == second and probe.answers[1]["found"]
        assert probe.spin_until(lambda: (tmp_path / "episode-2.json").is_file(), 10)
        res = json.loads((tmp_path / "episode-2.json").read_text())
        assert res["success"] and res["goal"] == second
    finally:
        _stop(sim)
        _stop(nav)


def _cloud_without_z(t: float) -> PointCloud2:
    fields = [PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32, count=1)
              for k, n in enumerate("xy")]
    data = np.zeros((10, 2), np.float32).tobytes()
    return PointCloud2(header=Header(stamp=stamp(t), frame_id="map"), height=1, width=10,
                       fields=fields, point_step=8, row_step=80, data=data)


def test_bad_input_is_named_once_and_the_node_keeps_running(demo, tmp_path, probe):
    world = demo[0]
    nav = _navigate(world, tmp_path, probe.domain, "--output", "cmd_vel")
    try:
        assert probe.spin_until(lambda: probe.status, 60)
        assert "a goal on /target_object_instruction" in probe.status[-1]["waiting_for"]
        pose = Pose(4.35, 9.85, 0.0, 1.29)
        scan = np.random.default_rng(0).uniform(-3, 3, (2000, 3)).astype(np.float32)
        scan[:, :2] += pose.xy
        scan[:, 2] = np.abs(scan[:, 2])
        gray = Image(height=4, width=8, encoding="yuv422", step=16, data=bytes(64))
        square = image_from_rgb(np.zeros((64, 64, 3), np.uint8), 0.0)
        t = 1.0
        for k in range(30):
            t += 0.1
            probe.send(Odometry, "/state_estimation", odometry_from_pose(pose, t))
            probe.send(PointCloud2, "/registered_scan",
                       _cloud_without_z(t) if k % 2 else cloud_from_points(scan, t))
            probe.send(Image, "/camera/image", gray if k % 2 else square)
            if k == 10:
                probe.send(String, "/target_object_instruction", String(data="bookshelf"))
            rclpy.spin_once(probe, timeout_sec=0.05)
        jumped = Pose(pose.x + 5.0, pose.y, 0.0, pose.yaw)
        probe.send(Odometry, "/state_estimation", odometry_from_pose(jumped, t + 0.1))
        probe.send(String, "/target_object_instruction", String(data="   "))
        n = len(probe.status)
        assert probe.spin_until(lambda: len(probe.status) > n + 3, 20)
        status = probe.status[-1]
        assert status["goal"] == "bookshelf"
        problems = status["problems"]
        assert {"goal", "scan", "image", "odometry"} <= set(problems), problems
        assert "without z" in problems["scan"]["problem"]
        assert "jumped" in problems["odometry"]["problem"]
        assert any("panorama" in w for w in status["waiting_for"])
        assert nav.poll() is None
    finally:
        assert _stop(nav) == 0
    log = (tmp_path / "nav.log").read_text()
    assert "Traceback" not in log
    for kind in ("goal", "scan", "image", "odometry"):
        assert sum(line.split("]: ", 1)[-1].startswith(f"{kind}:")
                   for line in log.splitlines()) == 1, (kind, log)


def test_without_ros2_the_command_says_how_to_install_it(tmp_path):
    fake = tmp_path / "rclpy"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('no ROS 2 here')\n")
    res = subprocess.run([sys.executable, "-m", "sysnav.cli.main", "ros2", "sim", "--world",
                          "w.json"], env=dict(_env(0), PYTHONPATH=f"{tmp_path}:"
                                              f"{Path(__file__).resolve().parents[1]}"),
                         capture_output=True, text=True)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        "sysnav: error: sysnav ros2 needs ROS 2's Python packages: pip install "
        "'sysnav[ros2]'"]


def test_bad_options_are_one_line_and_exit_2(demo):
    res = run_cli("ros2", "navigate", "--remap", "nothing")
    assert res.returncode == 2 and "expected NAME:=TOPIC" in res.stderr
    res = run_cli("ros2", "navigate", "--remap", "lidar:=/points", "--world", str(demo[0]))
    assert res.returncode == 2 and "no topic 'lidar'" in res.stderr
    res = run_cli("ros2", "navigate")
    assert res.returncode == 2 and "--weights FILE" in res.stderr
    res = run_cli("ros2", "sim", "--world", str(demo[0]), "--start", "0,0,0")
    assert res.returncode == 2 and "does not fit" in res.stderr
