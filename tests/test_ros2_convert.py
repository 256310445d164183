"""ROS 2 messages to and from SysNav's arrays, with real message classes and real
serialisation (the ``ros2`` extra, part of ``test``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Image, PointCloud2, PointField
from visualization_msgs.msg import Marker, MarkerArray

from sysnav.eval.assemble import EvalSettings, assemble
from sysnav.eval.episodes import demo_episode
from sysnav.eval.runner import run_episode
from sysnav.ros2.convert import (BadMessage, cloud_from_points, image_from_rgb,
                                 markers_from_graph, odometry_from_pose, points_from_cloud,
                                 pose_from_odometry, rgb_from_image)
from sysnav.sim.simulator import WorldScene
from sysnav.types import Pose


def test_clouds_round_trip_and_other_layouts_read():
    pts = np.random.default_rng(0).uniform(-5, 5, (500, 3)).astype(np.float32)
    msg = deserialize_message(serialize_message(cloud_from_points(pts, 12.5)), PointCloud2)
    assert msg.header.frame_id == "map" and msg.header.stamp.sec == 12
    assert np.array_equal(points_from_cloud(msg), pts)
    # Big-endian float64 coordinates after an intensity channel, one NaN point.
    layout = np.dtype([("intensity", ">f4"), ("x", ">f8"), ("y", ">f8"), ("z", ">f8")])
    rec = np.zeros(3, dtype=layout)
    rec["x"], rec["y"], rec["z"] = [1.0, 2.0, np.nan], [3.0, 4.0, 0.0], [0.5, 0.25, 0.0]
    fields = [PointField(name="intensity", offset=0, datatype=PointField.FLOAT32, count=1)] + \
        [PointField(name=n, offset=4 + 8 * k, datatype=PointField.FLOAT64, count=1)
         for k, n in enumerate("xyz")]
    other = PointCloud2(height=1, width=3, fields=fields, is_bigendian=True, point_step=28,
                        row_step=84, data=rec.tobytes())
    assert np.allclose(points_from_cloud(other), [[1, 3, 0.5], [2, 4, 0.25]])


@pytest.mark.parametrize("change,words", [
    (lambda m: setattr(m, "fields", m.fields[:2]), "without z field"),
    (lambda m: setattr(m, "data", m.data[:10]), "bytes of data"),
    (lambda m: m.fields[1].__setattr__("datatype", PointField.INT16), "datatype"),
])
def test_a_cloud_that_cannot_be_read_says_why_in_one_line(change, words):
    msg = cloud_from_points(np.ones((4, 3)), 0.0)
    change(msg)
    with pytest.raises(BadMessage, match=words) as err:
        points_from_cloud(msg)
    assert "\n" not in str(err.value)


def test_odometry_carries_the_pose_and_rejects_broken_ones():
    pose = Pose(1.5, -2.0, 0.3, 2.5)
    msg = deserialize_message(serialize_message(odometry_from_pose(pose, 3.0)), Odometry)
    back = pose_from_odometry(msg)
    assert math.isclose(back.x, 1.5) and math.isclose(back.y, -2.0)
    assert math.isclose(back.yaw, 2.5, abs_tol=1e-9)
    msg.pose.pose.position.x = float("nan")
    with pytest.raises(BadMessage, match="non-finite"):
        pose_from_odometry(msg)
    msg = odometry_from_pose(pose, 0.0)
    msg.pose.pose.orientation.w = 3.0
    with pytest.raises(BadMessage, match="unit quaternion"):
        pose_from_odometry(msg)


def test_panoramas_in_every_encoding_and_bad_ones_named():
    rgb = np.random.default_rng(1).integers(0, 255, (32, 64, 3), dtype=np.uint8)
    msg = deserialize_message(serialize_message(image_from_rgb(rgb, 1.0)), Image)
    assert np.array_equal(rgb_from_image(msg), rgb)
    bgr = Image(height=32, width=64, encoding="bgr8", step=192,
                data=rgb[..., ::-1].tobytes())
    assert np.array_equal(rgb_from_image(bgr), rgb)
    mono = Image(height=32, width=64, encoding="mono8", step=64, data=rgb[..., 0].tobytes())
    assert np.array_equal(rgb_from_image(mono)[..., 1], rgb[..., 0])
    for bad, words in [(Image(height=32, width=32, encoding="rgb8", step=96,
                              data=bytes(96 * 32)), "twice as wide"),
                       (Image(height=32, width=64, encoding="yuv422", step=128,
                              data=bytes(128 * 32)), "encoding 'yuv422'"),
                       (Image(height=32, width=64, encoding="rgb8", step=192,
                              data=bytes(100)), "bytes of data")]:
        with pytest.raises(BadMessage, match=words):
            rgb_from_image(bad)


@pytest.mark.slow
def test_the_marker_array_holds_the_rooms_and_objects_of_the_scene_graph():
    world, ep = demo_episode("wheeled")
    parts = assemble(WorldScene(world), ep, EvalSettings(room_vocabulary="home"), 0)
    ep.time_limit_s = 15.0
    run = run_episode(parts, ep)
    graph = run.agent.artifacts().scene_graph
    assert graph.rooms and graph.objects
    target = sorted(graph.objects)[0]
    msg = deserialize_message(serialize_message(markers_from_graph(graph, 15.0, target)),
                              MarkerArray)
    assert msg.markers[0].action == Marker.DELETEALL
    by_ns: dict[str, list[Marker]] = {}
    for m in msg.markers[1:]:
        by_ns.setdefault(m.ns, []).append(m)
    names = {m.text.split()[0] for m in by_ns["room_names"]}
    assert names == set(graph.rooms)
    outlined = sum(len(r.polygon) >= 3 for r in graph.rooms.values())
    assert len(by_ns["rooms"]) == outlined
    assert len(by_ns["objects"]) == len(graph.objects)
    centres = sorted(tuple(round(c, 3) for c in o.center) for o in graph.objects.values())
    got = sorted((round(m.pose.position.x, 3), round(m.pose.position.y, 3),
                  round(m.pose.position.z, 3)) for m in by_ns["objects"])
    assert got == centres
    assert len(by_ns["edges"][0].points) == 2 * len(graph.edges())
    assert len(by_ns["viewpoints"][0].points) == len(graph.viewpoints)
    assert by_ns["target"][0].pose.position.x == pytest.approx(graph.objects[target].center[0])


def test_topics_remap_by_name_or_by_default_topic():
    from sysnav.errors import SysNavInputError
    from sysnav.ros2.topics import Topics

    t = Topics().remapped(["scan:=/velodyne_points", "/state_estimation:=odom"])
    assert t.scan == "/velodyne_points" and t.odometry == "/odom"
    assert t.image == Topics().image
    with pytest.raises(SysNavInputError, match="no topic 'lidar'"):
        Topics().remapped(["lidar:=/x"])


def test_compressed_panoramas_decode_and_broken_ones_are_named():
    import io

    from PIL import Image as PILImage
    from sensor_msgs.msg import CompressedImage

    from sysnav.ros2.convert import rgb_from_compressed

    rgb = np.zeros((32, 64, 3), np.uint8)
    rgb[:, :32] = (200, 30, 30)
    buf = io.BytesIO()
    PILImage.fromarray(rgb).save(buf, format="PNG")
    msg = CompressedImage(format="png", data=buf.getvalue())
    assert np.array_equal(rgb_from_compressed(msg), rgb)
    with pytest.raises(BadMessage, match="does not decode"):
        rgb_from_compressed(CompressedImage(format="jpeg", data=b"not a jpeg"))
    buf = io.BytesIO()
    PILImage.fromarray(np.zeros((32, 32, 3), np.uint8)).save(buf, format="JPEG")
    with pytest.raises(BadMessage, match="twice as wide"):
        rgb_from_compressed(CompressedImage(format="jpeg", data=buf.getvalue()))
