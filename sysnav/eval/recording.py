"""A time-line recording of an episode for the rerun viewer (``--record``; extra ``rerun``).

What the robot believed as it went, on the simulated clock (``sim_time``): its pose and path,
the LiDAR points (every fifth scan, every fourth point), each panorama with its detections,
the occupancy map and the scene graph's rooms, viewpoints, objects and edges as they grow
(at panorama rate), the target, and each reasoner question and answer as a text log at the
time it was asked. Nothing here runs unless a recording is asked for.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sysnav.agents.protocol import AgentArtifacts
from sysnav.errors import SysNavInputError
from sysnav.eval.report import decision_text
from sysnav.jpeg import encode_jpeg
from sysnav.reasoning.protocol import DecisionRecord
from sysnav.types import Observation

ENTITIES = ("world/robot", "world/path", "world/lidar", "world/map", "world/rooms",
            "world/viewpoints", "world/objects", "world/edges", "world/target",
            "camera/panorama", "camera/panorama/detections", "reasoner")


def require_rerun() -> Any:
    try:
        import rerun
    except ImportError:
        raise SysNavInputError("--record needs the rerun extra: pip install 'sysnav[rerun]'") \
            from None
    return rerun


class EpisodeRecorder:
    """Writes one ``.rrd`` file; ``step`` is called once per agent step, after ``act``."""

    LIDAR_EVERY = 5

    def __init__(self, path: Path, name: str) -> None:
        self.rr = require_rerun()
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self.rec = self.rr.RecordingStream("sysnav", recording_id=name)
        self.rec.save(str(path))
        self.rec.log("world", self.rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._steps = 0
        self._decisions = 0

    def step(self, obs: Observation, art: AgentArtifacts,
             decisions: list[DecisionRecord]) -> None:
        rr, rec = self.rr, self.rec
        rec.set_time("sim_time", duration=float(obs.t))
        p = obs.pose
        rec.log("world/robot", rr.Transform3D(
            translation=[p.x, p.y, p.z], rotation=rr.RotationAxisAngle(axis=[0, 0, 1],
                                                                       radians=p.yaw)),
                rr.Points3D([[0.0, 0.0, 0.3]], radii=0.25, labels=[art.mode.value]))
        if self._steps % self.LIDAR_EVERY == 0 and len(obs.lidar):
            rec.log("world/lidar", rr.Points3D(np.asarray(obs.lidar)[::4], radii=0.02))
        if obs.panorama is not None:
            self._panorama(obs, art)
        for record in decisions[self._decisions:]:
            rec.set_time("sim_time", duration=float(record.t if record.t is not None
                                                    else obs.t))
            level = "WARN" if record.fallback else "INFO"
            rec.log("reasoner", rr.TextLog(f"[{record.backend}] "
                                           f"{decision_text(record.to_dict())}", level=level))
        self._decisions = len(decisions)
        self._steps += 1

    def _panorama(self, obs: Observation, art: AgentArtifacts) -> None:
        rr, rec = self.rr, self.rec
        pano = obs.panorama
        rec.log("camera/panorama", rr.EncodedImage(contents=encode_jpeg(pano.rgb, None, 80),
                                                   media_type="image/jpeg"))
        boxes, labels = [], []
        for d in art.detections:
            rows, cols = np.nonzero(d.mask)
            if len(rows):
                boxes.append([cols.min(), rows.min(), cols.max() + 1, rows.max() + 1])
                labels.append(f"{d.category} {d.confidence:.2f}")
        rec.log("camera/panorama/detections", rr.Boxes2D(
            array=np.asarray(boxes, dtype=float).reshape(-1, 4),
            array_format=rr.Box2DFormat.XYXY, labels=labels))
        if len(art.trajectory):
            path = np.column_stack([art.trajectory, np.full(len(art.trajectory), 0.05)])
            rec.log("world/path", rr.LineStrips3D([path], radii=0.03))
        if art.map is not None and art.map.grid is not None:
            self._map(art)
        if art.scene_graph is not None:
            self._graph(art)

    def _map(self, art: AgentArtifacts) -> None:
        rr, occ = self.rr, art.map
        g = occ.grid
        image = np.full(g.shape, 128, dtype=np.uint8)
        image[occ.free()] = 255
        image[occ.occupied()] = 0
        # Row 0 is the lowest y; the image is drawn on the floor plane, one cell a pixel.
        self.rec.log("world/map", rr.Transform3D(
            translation=[g.origin_x, g.origin_y, 0.0], scale=g.resolution),
            rr.Image(image))

    def _graph(self, art: AgentArtifacts) -> None:
        rr, rec, graph = self.rr, self.rec, art.scene_graph
        rooms = [r for r in graph.rooms.values() if len(r.polygon) >= 3]
        rec.log("world/rooms", rr.LineStrips3D(
            [np.column_stack([np.vstack([r.polygon, r.polygon[:1]]),
                              np.zeros(len(r.polygon) + 1)]) for r in rooms],
            labels=[f"{r.id} {r.type} ({r.state})" for r in rooms]))
        vps = list(graph.viewpoints.values())
        rec.log("world/viewpoints", rr.Points3D(
            np.array([v.position for v in vps], dtype=float).reshape(-1, 3), radii=0.12,
            labels=[v.id for v in vps]))
        objs = list(graph.objects.values())
        rec.log("world/objects", rr.Boxes3D(
            centers=np.array([o.center for o in objs], dtype=float).reshape(-1, 3),
            half_sizes=np.array([o.size for o in objs], dtype=float).reshape(-1, 3) / 2,
            labels=[f"{o.category}{' (rejected)' if o.rejected else ''}" for o in objs]))
        where: dict[str, np.ndarray] = {r.id: np.array([*r.centroid, 0.0]) for r in rooms}
        where.update({v.id: np.asarray(v.position, dtype=float) for v in vps})
        where.update({o.id: np.asarray(o.center, dtype=float) for o in objs})
        strips = [np.vstack([where[e.source], where[e.target]]) for e in graph.edges()
                  if e.source in where and e.target in where]
        rec.log("world/edges", rr.LineStrips3D(strips, radii=0.01))
        target = graph.objects.get(art.target) if art.target else None
        rec.log("world/target", rr.Points3D(
            np.asarray([target.center] if target is not None else [], dtype=float).reshape(-1, 3),
            radii=0.3, labels=[target.category] if target is not None else []))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()

