"""Every embodiment's numbers, in one place (DESIGN.md section 6).

The Mid-360 covers -7 to 52 degrees of elevation. Mounted upright at 0.75 m it cannot see the
floor within 6 m, nor a coffee table within 2.7 m, so the robots here carry it upside down
(``lidar_inverted``: -52 to 7 degrees), as legged robots commonly do: the floor is seen from
under a metre out. Only the humanoid's LiDAR, at 1.2 m, leaves a blind ring round the body
(a 0.45 m coffee table is under every beam nearer than 0.59 m), which the base autonomy fills
from its memory of earlier scans (``Embodiment.lidar_blind_radius``, ``BlindMemory``).

The simulator's kinematics and the base autonomy's motion modules both read these, so a robot
is described once. Speeds in m/s and rad/s, accelerations per second, lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


MID360_SHALLOW = math.radians(7.0)
MID360_STEEP = math.radians(52.0)


@dataclass(frozen=True)
class Embodiment:
    name: str
    radius: float
    height: float
    max_vx: float
    max_vx_back: float
    max_vy: float
    max_wz: float
    acc_lin: float
    acc_ang: float
    step_height: float
    lidar_height: float
    camera_height: float
    lidar_inverted: bool = True
    discrete: bool = False
    forward_step: float = 0.25
    turn_step: float = math.radians(30)
    # Nearer than this the camera's depth reads nothing (the Habitat profile's 0.5 m): the
    # robot stops no nearer to an object than this, or it cannot see it to confirm it.
    camera_min_range: float = 0.0

    @property
    def holonomic(self) -> bool:
        return self.max_vy > 0.3 * self.max_vx

    @property
    def lidar_down(self) -> float:
        """The steepest downward angle of the LiDAR's beams: 52 degrees inverted, 7 upright."""
        return MID360_STEEP if self.lidar_inverted else MID360_SHALLOW

    def lidar_blind_radius(self, height: float) -> float:
        """How far out the LiDAR's lowest beam first comes down to ``height`` above the
        ground: nearer than this, an obstacle no taller than ``height`` is under every beam."""
        return max(self.lidar_height - height, 0.0) / math.tan(self.lidar_down)


EMBODIMENTS: dict[str, Embodiment] = {
    # Mecanum wheels: holonomic and fast, but only crosses door sills (up to 8 cm).
    "wheeled": Embodiment("wheeled", radius=0.3, height=1.0, max_vx=1.5, max_vx_back=1.0,
                          max_vy=1.0, max_wz=1.5, acc_lin=1.5, acc_ang=3.0, step_height=0.08,
                          lidar_height=0.75, camera_height=1.05),
    # Go2-like quadruped: holonomic at lower speed, climbs low steps.
    "quadruped": Embodiment("quadruped", radius=0.3, height=0.6, max_vx=1.0, max_vx_back=0.5,
                            max_vy=0.5, max_wz=1.2, acc_lin=1.0, acc_ang=2.0, step_height=0.16,
                            lidar_height=0.45, camera_height=0.7),
    # G1-like humanoid: slow, turns in place, almost no lateral motion.
    "humanoid": Embodiment("humanoid", radius=0.3, height=1.35, max_vx=0.6, max_vx_back=0.2,
                           max_vy=0.1, max_wz=0.8, acc_lin=0.6, acc_ang=1.5, step_height=0.1,
                           lidar_height=1.2, camera_height=1.3),
    # Habitat's ObjectNav agent: discrete actions, a pinhole RGB-D camera at 0.88 m.
    "habitat": Embodiment("habitat", radius=0.18, height=0.88, max_vx=0.25, max_vx_back=0.0,
                          max_vy=0.0, max_wz=math.radians(30), acc_lin=100.0, acc_ang=100.0,
                          step_height=0.02, lidar_height=0.88, camera_height=0.88,
                          discrete=True, camera_min_range=0.5),
}


def get_embodiment(name: str) -> Embodiment:
    try:
        return EMBODIMENTS[name]
    except KeyError:
        raise ValueError(f"unknown embodiment {name!r}; choose one of "
                         f"{', '.join(EMBODIMENTS)}") from None
