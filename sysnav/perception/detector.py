"""The detector interface: an image and a prompt list in, detections (category, confidence,
mask) out. Open vocabulary: the prompts are the goal's categories plus a default vocabulary.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from sysnav.types import Detection, FullImage
from sysnav.vocabulary import OBJECTS


def prompt_list(goal_categories: list[str], vocabulary: tuple[str, ...] = OBJECTS) -> list[str]:
    """The goal's categories first, then the default vocabulary, without repeats."""
    return list(dict.fromkeys(list(goal_categories) + list(vocabulary)))


class Detector(Protocol):
    """``detect`` takes an H x W x 3 image and returns masks in it; ``full`` is the camera's
    own larger image behind it, where a detector may look (in tiles or crops) for what is
    too small in the working one; ``instance`` is only for the simulated detector."""

    def detect(self, rgb: np.ndarray, prompts: list[str], image_id: str = "",
               instance: np.ndarray | None = None, depth: np.ndarray | None = None,
               full: FullImage | None = None) -> list[Detection]: ...
