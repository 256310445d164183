"""One object that turns the observation stream into maps and object instances.

Every agent (SysNav and the baselines) runs the same pipeline, as the paper's comparison does:
the map takes each scan; at panorama rate the detector runs on the panorama and the masks are
fused with the last second of registered scans. In the Habitat profile the pinhole RGB-D frame
is both, a partial panorama and a pseudo-scan (``sysnav.perception.pinhole``), every step.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from sysnav.embodiments import Embodiment
from sysnav.perception.detector import Detector, prompt_list
from sysnav.perception.instances import FusionConfig, InstanceFusion
from sysnav.perception.map_depth import bearing_point, map_depth_points
from sysnav.perception.mapping import MapConfig, OccupancyMap
from sysnav.perception.pinhole import pinhole_panorama, pinhole_points
from sysnav.perception.projection import panorama_points, pixel_rays
from sysnav.types import Detection, Observation, Panorama, Pose


@dataclass
class PerceptionTimings:
    map_ms: list[float] = field(default_factory=list)
    detect_ms: list[float] = field(default_factory=list)
    fusion_ms: list[float] = field(default_factory=list)


@dataclass
class Bearing:
    """A detection its pixels alone saw: too few LiDAR or map points lay under its mask to
    place it in 3D (a small object far off, on furniture the map has not mapped yet). Kept
    as the ray it was seen along; ``point`` places it on the map as the map is now
    (``bearing_point``), as evidence for the room it is in, not a place to drive to."""

    id: str
    category: str
    confidence: float
    camera: Pose
    v: float
    u: float
    width: int
    height: int
    ground_z: float

    @property
    def azimuth(self) -> float:
        return float(pixel_rays(np.array([self.v]), np.array([self.u]), self.camera,
                                self.width, self.height)[0][0])

    def point(self, occ: OccupancyMap) -> np.ndarray | None:
        return bearing_point(occ, self.camera, self.v, self.u, self.width, self.height,
                             self.ground_z)


# Bearings of one category seen from within ``BEARING_PLACE`` metres of each other and
# within ``BEARING_ANGLE`` radians of each other are one.
BEARING_PLACE = 1.0
BEARING_ANGLE = 0.1
# Bearings kept, the latest.
MAX_BEARINGS = 64


@dataclass
class PerceptionUpdate:
    panorama: bool = False
    detections: list[Detection] = field(default_factory=list)
    changed: list[str] = field(default_factory=list)


def contact_points(pose: Pose, radius: float, step: float, resolution: float,
                   heading: float | None = None) -> np.ndarray:
    """Points across the robot's front toward ``heading`` (its yaw by default: the way it
    tried to move), half the ``step`` it tried beyond its radius: a step that bumped met
    something within that step. Marks nearer than that, inflated by the robot's radius for
    planning, close in a robot that has bumped a few ways in a tight corner (between a
    coffee table and an armchair), so that it finds no way out."""
    way = pose.yaw if heading is None else heading
    ahead = np.array([math.cos(way), math.sin(way)])
    side = np.array([-ahead[1], ahead[0]])
    s = np.arange(-0.6 * radius, 0.6 * radius + 1e-9, resolution / 2)
    return pose.xy + ahead * (radius + step / 2) + s[:, None] * side


def fold_scan(occ: OccupancyMap, body: Embodiment, scan: np.ndarray, origin: np.ndarray,
              pose: Pose, bumped: bool, tried: tuple[float, float] | None = None) -> None:
    """One registered scan into the map, and a bump as contact marks where the robot tried
    to go (``tried``: a world heading and a distance; its yaw and a forward step if not
    given): what every robot's map takes each step, the agent's and a waypoint follower's."""
    occ.update(scan, origin, pose.z, footprint_radius=body.radius)
    if bumped:
        heading, step = tried if tried is not None else (pose.yaw, body.forward_step)
        occ.mark_contact(contact_points(pose, body.radius, step, occ.config.resolution,
                                        heading))


class Perception:
    def __init__(self, body: Embodiment, detector: Detector, goal_categories: list[str],
                 map_config: MapConfig | None = None,
                 fusion_config: FusionConfig = FusionConfig(), scan_memory: int = 10,
                 seed: int = 0, aliases: dict[str, str] | None = None) -> None:
        """``aliases`` are further prompts and the category each stands for (the user's own
        word for the goal's category): a detection under one is taken as that category."""
        self.body = body
        self.detector = detector
        self.aliases = dict(aliases or {})
        self.prompts = prompt_list(list(goal_categories) + list(self.aliases))
        self.map = OccupancyMap((map_config or MapConfig()).resolved(body), seed=seed)
        self.fusion = InstanceFusion(fusion_config)
        self.scans: deque[np.ndarray] = deque(maxlen=scan_memory)
        self.scan = np.zeros((0, 3), dtype=np.float32)
        self.panorama: Panorama | None = None
        self.bearings: list[Bearing] = []
        self._bearings_made = 0
        self.timings = PerceptionTimings()

    def update(self, obs: Observation, tried: tuple[float, float] | None = None
               ) -> PerceptionUpdate:
        """Fold one observation in. Without a LiDAR and a panorama (the Habitat profile) the
        pinhole RGB-D frame stands in for both (``sysnav.perception.pinhole``); ``scan`` is
        the scan this step used, for the base autonomy.

        A bump marks what the robot ran into on the map, where no sensor may see it (glass,
        a railing, a table top under the LiDAR, or nearer than a depth camera's minimum
        range): ``tried`` is the move the last command asked for, as a heading in the world
        and a distance (a discrete body's forward step when not given)."""
        t0 = time.perf_counter()
        self.scan, pano, origin = obs.lidar, obs.panorama, np.array(
            [obs.pose.x, obs.pose.y, obs.pose.z + self.body.lidar_height])
        if obs.rgbd is not None and not len(obs.lidar):
            self.scan = pinhole_points(obs.rgbd)
            origin = np.array([obs.rgbd.pose.x, obs.rgbd.pose.y, obs.rgbd.pose.z])
        if obs.rgbd is not None and pano is None:
            pano = pinhole_panorama(obs.rgbd)
        fold_scan(self.map, self.body, self.scan, origin, obs.pose, obs.bumped, tried)
        self.scans.append(self.scan)
        self.timings.map_ms.append((time.perf_counter() - t0) * 1000)
        out = PerceptionUpdate()
        if pano is None:
            return out
        self.panorama = pano
        self.map.update_heights(panorama_points(pano.depth, pano.pose), obs.pose.z)
        t1 = time.perf_counter()
        dets = self.detector.detect(pano.rgb, self.prompts, pano.image_id, pano.instance,
                                    pano.depth, full=pano.full)
        for d in dets:
            d.category = self.aliases.get(d.category, d.category)
        t2 = time.perf_counter()
        points = np.vstack(list(self.scans))
        h, w = pano.rgb.shape[:2]

        def from_map(v: np.ndarray, u: np.ndarray) -> np.ndarray:
            return map_depth_points(self.map, pano.pose, v, u, w, h, obs.pose.z)

        changed = self.fusion.update(dets, pano, points, obs.t, obs.pose.z, from_map)
        if self.fusion.config.bearings:
            for det in self.fusion.unplaced:
                self._bear(det, pano, obs)
        t3 = time.perf_counter()
        self.timings.detect_ms.append((t2 - t1) * 1000)
        self.timings.fusion_ms.append((t3 - t2) * 1000)
        return PerceptionUpdate(True, dets, changed)

    def _bear(self, det: Detection, pano: Panorama, obs: Observation) -> None:
        """Keep an unplaced detection as a bearing; one of its category seen from about
        the same place in about the same direction is replaced by it (the higher
        confidence kept)."""
        h, w = pano.rgb.shape[:2]
        v, u = np.nonzero(det.mask)
        if not len(v):
            return
        if u.max() - u.min() > w / 2:
            u = np.where(u < w / 2, u + w, u)
        new = Bearing(f"bearing_{self._bearings_made}", det.category, det.confidence,
                      pano.pose, float(v.mean()), float(u.mean()) % w, w, h, obs.pose.z)
        for k, b in enumerate(self.bearings):
            if b.category == det.category and \
                    math.hypot(b.camera.x - new.camera.x, b.camera.y - new.camera.y) <= \
                    BEARING_PLACE and \
                    abs(math.remainder(b.azimuth - new.azimuth, 2 * math.pi)) <= BEARING_ANGLE:
                new.id, new.confidence = b.id, max(new.confidence, b.confidence)
                self.bearings[k] = new
                return
        self._bearings_made += 1
        self.bearings.append(new)
        del self.bearings[:-MAX_BEARINGS]
