"""ROS 2 messages to and from SysNav's arrays, on the CMU autonomy stack's interface.

Pure functions, one message each, so that the nodes stay small and every rule about a
message (which fields, which encodings, which frames) is in one place and tested. A message
that cannot be used raises ``BadMessage`` with one line naming the problem; the nodes log it
once and go on. Frames follow REP-103 and REP-105: x forward, y left, z up, metres; points
and poses in ``map``.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Point32, PointStamped, PolygonStamped, TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CompressedImage, Image, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from sysnav.scene.graph import SceneGraph
from sysnav.types import Command, Pose

MAP_FRAME = "map"
BASE_FRAME = "vehicle"
_ARRAYS = {"32FC1": np.float32, "32SC1": np.int32}
_FIELD_TYPES = {PointField.FLOAT32: np.float32, PointField.FLOAT64: np.float64}
_CHANNELS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}


class BadMessage(ValueError):
    """A message the navigator cannot use; the text names what is wrong with it."""


def stamp(t: float) -> Time:
    sec = int(math.floor(t))
    return Time(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def seconds(time: Time) -> float:
    return time.sec + time.nanosec * 1e-9


def points_from_cloud(msg: PointCloud2) -> np.ndarray:
    """The cloud's x, y, z as an N x 3 float32 array (NaN points dropped)."""
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in "xyz" if n not in fields]
    if missing:
        raise BadMessage(f"PointCloud2 without {', '.join(missing)} field"
                         f"{'s' if len(missing) > 1 else ''} (has: "
                         f"{', '.join(sorted(fields)) or 'none'})")
    n = msg.width * msg.height
    if msg.point_step <= 0 or len(msg.data) < n * msg.point_step:
        raise BadMessage(f"PointCloud2 of {n} points with {len(msg.data)} bytes of data at "
                         f"{msg.point_step} bytes a point")
    if n == 0:
        return np.zeros((0, 3), dtype=np.float32)
    raw = np.frombuffer(bytes(msg.data[:n * msg.point_step]), dtype=np.uint8)
    raw = raw.reshape(n, msg.point_step)
    out = np.empty((n, 3), dtype=np.float32)
    order = ">" if msg.is_bigendian else "<"
    for k, name in enumerate("xyz"):
        f = fields[name]
        if f.datatype not in _FIELD_TYPES:
            raise BadMessage(f"PointCloud2 field {name} has datatype {f.datatype}; expected "
                             f"FLOAT32 (7) or FLOAT64 (8)")
        dt = np.dtype(_FIELD_TYPES[f.datatype]).newbyteorder(order)
        if f.offset + dt.itemsize > msg.point_step:
            raise BadMessage(f"PointCloud2 field {name} at offset {f.offset} does not fit a "
                             f"{msg.point_step}-byte point")
        out[:, k] = raw[:, f.offset:f.offset + dt.itemsize].copy().view(dt).ravel()
    return out[np.isfinite(out).all(axis=1)]


def cloud_from_points(points: np.ndarray, t: float, frame: str = MAP_FRAME) -> PointCloud2:
    pts = np.ascontiguousarray(points, dtype=np.float32).reshape(-1, 3)
    fields = [PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32, count=1)
              for k, n in enumerate("xyz")]
    return PointCloud2(header=Header(stamp=stamp(t), frame_id=frame), height=1,
                       width=len(pts), fields=fields, is_bigendian=False, point_step=12,
                       row_step=12 * len(pts), data=pts.tobytes(), is_dense=True)


def pose_from_odometry(msg: Odometry) -> Pose:
    """The robot's pose in ``map`` (yaw from the quaternion, REP-103)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
    if not all(math.isfinite(v) for v in values):
        raise BadMessage("Odometry with a non-finite position or orientation")
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if not 0.5 < norm < 1.5:
        raise BadMessage(f"Odometry orientation is not a unit quaternion (norm {norm:.3f})")
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return Pose(p.x, p.y, p.z, yaw)


def odometry_from_pose(pose: Pose, t: float, frame: str = MAP_FRAME,
                       child: str = "sensor") -> Odometry:
    msg = Odometry(header=Header(stamp=stamp(t), frame_id=frame), child_frame_id=child)
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose.x), float(pose.y)
    msg.pose.pose.position.z = float(pose.z)
    msg.pose.pose.orientation.z = math.sin(pose.yaw / 2)
    msg.pose.pose.orientation.w = math.cos(pose.yaw / 2)
    return msg


def rgb_from_image(msg: Image) -> np.ndarray:
    """An equirectangular panorama as H x W x 3 uint8 RGB (width twice the height)."""
    if msg.encoding not in _CHANNELS:
        raise BadMessage(f"Image encoding {msg.encoding!r}; expected one of "
                         f"{', '.join(_CHANNELS)}")
    ch = _CHANNELS[msg.encoding]
    h, w = msg.height, msg.width
    if h <= 0 or w != 2 * h:
        raise BadMessage(f"Image of {w}x{h}: an equirectangular panorama is twice as wide as "
                         f"it is high")
    if msg.step < w * ch or len(msg.data) < msg.step * h:
        raise BadMessage(f"Image of {w}x{h} {msg.encoding} with step {msg.step} and "
                         f"{len(msg.data)} bytes of data")
    rows = np.frombuffer(bytes(msg.data[:msg.step * h]), dtype=np.uint8).reshape(h, msg.step)
    px = rows[:, :w * ch].reshape(h, w, ch)
    if ch == 1:
        return np.repeat(px, 3, axis=2)
    if msg.encoding.startswith("bgr"):
        px = px[..., [2, 1, 0]]
    return np.ascontiguousarray(px[..., :3])


def image_from_rgb(rgb: np.ndarray, t: float, frame: str = "camera") -> Image:
    img = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w = img.shape[:2]
    return Image(header=Header(stamp=stamp(t), frame_id=frame), height=h, width=w,
                 encoding="rgb8", is_bigendian=0, step=3 * w, data=img.tobytes())


def rgb_from_compressed(msg: CompressedImage) -> np.ndarray:
    """A JPEG or PNG panorama (``sensor_msgs/CompressedImage``) as H x W x 3 uint8 RGB."""
    import io

    from PIL import Image as PILImage

    try:
        with PILImage.open(io.BytesIO(bytes(msg.data))) as img:
            rgb = np.asarray(img.convert("RGB"))
    except Exception as exc:  # PIL raises several kinds for data it cannot read
        raise BadMessage(f"CompressedImage ({msg.format or 'no format'}) does not decode: "
                         f"{type(exc).__name__}") from None
    h, w = rgb.shape[:2]
    if w != 2 * h:
        raise BadMessage(f"CompressedImage of {w}x{h}: an equirectangular panorama is twice "
                         f"as wide as it is high")
    return rgb


def array_from_image(msg: Image, encoding: str) -> np.ndarray:
    """A one-channel image (``32FC1`` depth in metres, ``32SC1`` instance ids) as H x W."""
    if msg.encoding != encoding:
        raise BadMessage(f"Image encoding {msg.encoding!r}; expected {encoding}")
    dt = np.dtype(_ARRAYS[encoding]).newbyteorder(">" if msg.is_bigendian else "<")
    h, w = msg.height, msg.width
    if msg.step < 4 * w or len(msg.data) < msg.step * h:
        raise BadMessage(f"Image of {w}x{h} {encoding} with step {msg.step} and "
                         f"{len(msg.data)} bytes of data")
    rows = np.frombuffer(bytes(msg.data[:msg.step * h]), dtype=np.uint8).reshape(h, msg.step)
    return np.ascontiguousarray(rows[:, :4 * w]).view(dt).reshape(h, w).astype(
        _ARRAYS[encoding])


def image_from_array(values: np.ndarray, encoding: str, t: float,
                     frame: str = "camera") -> Image:
    arr = np.ascontiguousarray(values, dtype=_ARRAYS[encoding])
    h, w = arr.shape
    return Image(header=Header(stamp=stamp(t), frame_id=frame), height=h, width=w,
                 encoding=encoding, is_bigendian=0, step=4 * w, data=arr.tobytes())


def twist_from_command(cmd: Command, t: float, frame: str = BASE_FRAME) -> TwistStamped:
    msg = TwistStamped(header=Header(stamp=stamp(t), frame_id=frame))
    msg.twist.linear.x, msg.twist.linear.y = float(cmd.vx), float(cmd.vy)
    msg.twist.angular.z = float(cmd.wz)
    return msg


def command_from_twist(msg: TwistStamped) -> Command:
    v = [msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z]
    if not all(math.isfinite(x) for x in v):
        raise BadMessage("TwistStamped with a non-finite velocity")
    return Command(vx=v[0], vy=v[1], wz=v[2])


def point_stamped(xy: np.ndarray, z: float, t: float, frame: str = MAP_FRAME
                  ) -> PointStamped:
    return PointStamped(header=Header(stamp=stamp(t), frame_id=frame),
                        point=Point(x=float(xy[0]), y=float(xy[1]), z=float(z)))


def xy_from_point(msg: PointStamped) -> np.ndarray:
    xy = np.array([msg.point.x, msg.point.y], dtype=float)
    if not np.isfinite(xy).all():
        raise BadMessage("PointStamped with a non-finite position")
    return xy


def polygon_stamped(polygon: np.ndarray, z: float, t: float, frame: str = MAP_FRAME
                    ) -> PolygonStamped:
    msg = PolygonStamped(header=Header(stamp=stamp(t), frame_id=frame))
    msg.polygon.points = [Point32(x=float(x), y=float(y), z=float(z)) for x, y in polygon]
    return msg


def _marker(kind: int, ns: str, ident: int, t: float, rgba: tuple[float, float, float, float],
            scale: float, frame: str) -> Marker:
    m = Marker(header=Header(stamp=stamp(t), frame_id=frame), ns=ns, id=ident, type=kind,
               action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = scale
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    return m


def markers_from_graph(graph: SceneGraph, t: float, target: str | None = None,
                       frame: str = MAP_FRAME) -> MarkerArray:
    """The scene graph for RViz and Foxglove: room outlines and names, viewpoints, object
    boxes and names, every edge, and the target. The first marker clears the last array,
    so rooms that merged or vanished leave nothing behind."""
    out = MarkerArray()
    clear = Marker(header=Header(stamp=stamp(t), frame_id=frame), action=Marker.DELETEALL)
    out.markers.append(clear)
    where: dict[str, tuple[float, float, float]] = {}
    for k, room in enumerate(sorted(graph.rooms.values(), key=lambda r: r.id)):
        if len(room.polygon) >= 3:
            line = _marker(Marker.LINE_STRIP, "rooms", k, t, (0.2, 0.5, 1.0, 1.0), 0.05, frame)
            ring = np.vstack([room.polygon, room.polygon[:1]])
            line.points = [Point(x=float(x), y=float(y), z=0.02) for x, y in ring]
            out.markers.append(line)
        label = _marker(Marker.TEXT_VIEW_FACING, "room_names", k, t, (1.0, 1.0, 1.0, 1.0),
                        0.4, frame)
        label.pose.position.x, label.pose.position.y = map(float, room.centroid)
        label.pose.position.z = 1.0
        label.text = f"{room.id} {room.type} ({room.state})"
        out.markers.append(label)
        where[room.id] = (float(room.centroid[0]), float(room.centroid[1]), 0.0)
    vps = _marker(Marker.SPHERE_LIST, "viewpoints", 0, t, (0.2, 0.9, 0.3, 1.0), 0.2, frame)
    for v in graph.viewpoints.values():
        vps.points.append(Point(x=float(v.position[0]), y=float(v.position[1]),
                                z=float(v.position[2])))
        where[v.id] = tuple(float(c) for c in v.position)
    out.markers.append(vps)
    for k, obj in enumerate(sorted(graph.objects.values(), key=lambda o: o.id)):
        colour = (0.5, 0.5, 0.5, 0.5) if obj.rejected else (1.0, 0.6, 0.1, 0.7)
        box = _marker(Marker.CUBE, "objects", k, t, colour, 1.0, frame)
        box.pose.position.x, box.pose.position.y, box.pose.position.z = map(float, obj.center)
        box.scale.x, box.scale.y, box.scale.z = (max(float(s), 0.02) for s in obj.size)
        out.markers.append(box)
        name = _marker(Marker.TEXT_VIEW_FACING, "object_names", k, t, (1.0, 1.0, 1.0, 1.0),
                       0.25, frame)
        name.pose.position.x, name.pose.position.y = float(obj.center[0]), float(obj.center[1])
        name.pose.position.z = float(obj.center[2] + obj.size[2] / 2 + 0.2)
        name.text = obj.category + (" (rejected)" if obj.rejected else "")
        out.markers.append(name)
        where[obj.id] = tuple(float(c) for c in obj.center)
    edges = _marker(Marker.LINE_LIST, "edges", 0, t, (0.7, 0.4, 0.9, 0.6), 0.02, frame)
    for e in graph.edges():
        if e.source in where and e.target in where:
            edges.points += [Point(x=where[e.source][0], y=where[e.source][1],
                                   z=where[e.source][2]),
                             Point(x=where[e.target][0], y=where[e.target][1],
                                   z=where[e.target][2])]
    out.markers.append(edges)
    if target is not None and target in graph.objects:
        c = graph.objects[target].center
        goal = _marker(Marker.SPHERE, "target", 0, t, (1.0, 0.9, 0.0, 1.0), 0.5, frame)
        goal.pose.position.x, goal.pose.position.y, goal.pose.position.z = map(float, c)
        out.markers.append(goal)
    return out
