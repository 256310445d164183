"""The detector interface: an image and a prompt list in, detections (category, confidence,
mask) out. Open vocabulary: the prompts are the goal's categories plus a default vocabulary.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from sysnav.reasoning.vocabulary import OBJECTS
from sysnav.types import Detection

# Pairs a real open-vocabulary detector mixes up; fusion merges instances across them.
CONFUSABLE: dict[str, tuple[str, ...]] = {
    "sofa": ("armchair",), "armchair": ("sofa", "chair"), "chair": ("armchair", "stool"),
    "stool": ("chair",), "table": ("desk", "coffee_table", "counter"),
    "desk": ("table", "workbench"), "coffee_table": ("table",), "counter": ("table", "cabinet"),
    "workbench": ("desk", "table"), "tv_monitor": ("picture",), "picture": ("tv_monitor",
                                                                              "mirror"),
    "mirror": ("picture",), "cabinet": ("chest_of_drawers", "nightstand"),
    "chest_of_drawers": ("cabinet", "nightstand"), "nightstand": ("chest_of_drawers", "cabinet"),
    "bookshelf": ("shelf",), "shelf": ("bookshelf",), "washing_machine": ("dryer",),
    "dryer": ("washing_machine",), "oven": ("dishwasher",), "dishwasher": ("oven",),
    "cup": ("bottle", "vase"), "bottle": ("cup", "vase"), "vase": ("cup", "bottle"),
}


def confusable(a: str, b: str) -> bool:
    return a == b or b in CONFUSABLE.get(a, ()) or a in CONFUSABLE.get(b, ())


def prompt_list(goal_categories: list[str], vocabulary: tuple[str, ...] = OBJECTS) -> list[str]:
    """The goal's categories first, then the default vocabulary, without repeats."""
    return list(dict.fromkeys(list(goal_categories) + list(vocabulary)))


class Detector(Protocol):
    """``detect`` takes an H x W x 3 image; ``instance`` is only for the simulated detector."""

    def detect(self, rgb: np.ndarray, prompts: list[str], image_id: str = "",
               instance: np.ndarray | None = None, depth: np.ndarray | None = None
               ) -> list[Detection]: ...
