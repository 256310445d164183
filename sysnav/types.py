"""Data that crosses the boundaries between levels (DESIGN.md section 3).

Plain dataclasses with numpy arrays, so that every level, the simulator and a real robot's
driver can produce and consume them without importing each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Pose:
    """A pose in the map frame: metres and a yaw counter-clockwise from +x (REP-103)."""

    x: float
    y: float
    z: float = 0.0
    yaw: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y], dtype=float)


class FullImage(Protocol):
    """The camera's own image behind a panorama's working one: the same equirectangular
    angles at the camera's resolution, read a block at a time. The map and the fusion take
    the working image (a robot downsamples its camera's to keep them fast); a detector looks
    for small objects here, where a cup has the pixels the camera gave it."""

    @property
    def width(self) -> int: ...

    @property
    def height(self) -> int: ...

    def crop(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB at the pixels ``rows`` x ``cols`` (index arrays) and, from the simulator
        only, the instance channel there (``None`` on a robot)."""
        ...


@dataclass
class HeldImage:
    """A full image held whole, as a robot's driver receives it."""

    rgb: np.ndarray

    @property
    def width(self) -> int:
        return int(self.rgb.shape[1])

    @property
    def height(self) -> int:
        return int(self.rgb.shape[0])

    def crop(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        return self.rgb[np.ix_(rows, cols)], None


@dataclass
class Panorama:
    """An equirectangular 360 degree image (W = 2H), see DESIGN.md section 2 for the pixel angles.

    ``instance`` is the rendered instance-id channel; only the simulated detector may read it, so
    it travels here for that consumer alone and is ``None`` on a real robot. ``fov`` is the
    horizontal span, centred on the heading, that holds pixels: less than a full turn for a
    pinhole frame resampled onto the panorama grid (``sysnav.perception.pinhole``), where the
    rest is empty. ``full`` is the camera's own image where it is larger than this working
    one (``FullImage``).
    """

    rgb: np.ndarray
    depth: np.ndarray
    pose: Pose
    instance: np.ndarray | None = None
    image_id: str = ""
    fov: float = 2 * math.pi
    full: FullImage | None = None

    @property
    def partial(self) -> bool:
        """Less than a full turn holds pixels (a pinhole frame on the panorama grid)."""
        return self.fov < 2 * math.pi - 1e-9


@dataclass
class RGBDImage:
    """A pinhole RGB-D image (the Habitat profile)."""

    rgb: np.ndarray
    depth: np.ndarray
    pose: Pose
    hfov: float
    instance: np.ndarray | None = None
    image_id: str = ""


@dataclass
class Observation:
    """What the robot senses at one step: the only input an agent gets besides the goal text."""

    t: float
    pose: Pose
    lidar: np.ndarray
    panorama: Panorama | None = None
    rgbd: RGBDImage | None = None
    bumped: bool = False


class DiscreteAction(str, Enum):
    FORWARD = "forward"
    LEFT = "left"
    RIGHT = "right"
    STOP = "stop"


@dataclass(frozen=True)
class Command:
    """A velocity command in the base frame, a discrete action, or the request to end the episode."""

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0
    action: DiscreteAction | None = None
    stop: bool = False

    @staticmethod
    def halt() -> "Command":
        return Command(stop=True)


@dataclass
class Detection:
    """One detected object in one image."""

    category: str
    confidence: float
    mask: np.ndarray
    image_id: str = ""


@dataclass
class Constraint:
    """One goal constraint: ``kind`` is ``attribute``, ``relation`` or ``room``."""

    kind: str
    value: str
    relation: str | None = None


@dataclass
class Goal:
    """A target category with constraints, and the text it was parsed from.

    ``word`` is the user's own name for the category (``stove`` for ``oven``), kept so that a
    real detector is prompted with the user's word as well as the vocabulary's; empty where
    the two are the same.
    """

    category: str
    constraints: list[Constraint] = field(default_factory=list)
    text: str = ""
    word: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        """The category, then the user's word for it where that differs."""
        return (self.category,) + ((self.word,) if self.word and self.word != self.category
                                   else ())
