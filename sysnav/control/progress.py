"""``ProgressChecker``: whether the base autonomy is getting anywhere (as Nav2 separates its
progress checker from the controller).

Two measures. Progress: over ``progress_window`` seconds the distance still to go along the
global path must shrink by ``progress_min``. Stillness: a robot that stays within
``still_radius`` of one spot for ``still_window`` seconds while trying to move is stuck
whatever its waypoints, since a mid level that hands a slightly different viewpoint every
replan resets the progress measure each time while the robot rocks in place.
"""

from __future__ import annotations

import numpy as np


class ProgressChecker:
    def __init__(self, window: float, minimum: float, still_window: float,
                 still_radius: float) -> None:
        self.window = window
        self.minimum = minimum
        self.still_window = still_window
        self.still_radius = still_radius
        self.samples: list[tuple[float, float]] = []
        self._anchor: tuple[float, np.ndarray] | None = None

    def reset(self) -> None:
        """Measure afresh (a new waypoint, a recovery, or a route that grew with the map)."""
        self.samples = []

    def release(self) -> None:
        """Forget where the robot stood (it is not trying to move)."""
        self._anchor = None

    def no_progress(self, t: float, remaining: float | None) -> bool:
        """Take the distance still to go at ``t`` (None: no path to measure along, and a
        straight-line distance is not comparable); True when the window shows too little
        progress."""
        if remaining is None:
            return False
        self.samples.append((t, remaining))
        while self.samples and self.samples[0][0] < t - self.window:
            self.samples.pop(0)
        span = self.samples[-1][0] - self.samples[0][0]
        best = min(p[1] for p in self.samples)
        return span >= self.window * 0.95 and self.samples[0][1] - best < self.minimum

    def still(self, here: np.ndarray, t: float) -> bool:
        if self._anchor is None or np.linalg.norm(here - self._anchor[1]) >= self.still_radius:
            self._anchor = (t, here.copy())
            return False
        if t - self._anchor[0] < self.still_window:
            return False
        self._anchor = None
        return True
