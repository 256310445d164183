"""The reasoner's decisions (the paper's VLM queries) and the records every decision leaves.

Contexts are plain data built from the scene graph: what the robot has seen, never the world's
truth. Every reasoner (prior, VLM, oracle) answers the same five questions.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np

from sysnav.types import Goal


@dataclass
class ObjectInfo:
    id: str
    category: str
    confidence: float
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    attributes: dict[str, Any] = field(default_factory=dict)
    image: np.ndarray | None = None

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.center) - np.asarray(self.size) / 2

    @property
    def hi(self) -> np.ndarray:
        return np.asarray(self.center) + np.asarray(self.size) / 2


@dataclass
class RoomInfo:
    """What a decision knows of a room. ``objects`` are its confirmed object nodes;
    ``glimpses`` are goal-category detections seen once and not confirmed yet (a glimpse
    through a doorway from across the building): weak evidence, but the only evidence a
    room far away may offer."""

    id: str
    type: str = "unknown"
    type_confidence: float = 0.0
    objects: list[ObjectInfo] = field(default_factory=list)
    distance: float = 0.0
    area: float = 0.0
    state: str = "unvisited"
    centroid: tuple[float, float] = (0.0, 0.0)
    polygon: np.ndarray | None = None
    image: np.ndarray | None = None
    glimpses: list[ObjectInfo] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        cats: dict[str, int] = {}
        for o in self.objects:
            cats[o.category] = cats.get(o.category, 0) + 1
        out = {"id": self.id, "type": self.type, "type_confidence": round(self.type_confidence, 2),
               "objects": cats, "distance_m": round(self.distance, 1),
               "area_m2": round(self.area, 1), "state": self.state}
        if self.glimpses:
            best: dict[str, float] = {}
            for o in self.glimpses:
                best[o.category] = max(best.get(o.category, 0.0), round(o.confidence, 2))
            out["glimpsed"] = best
        return out


@dataclass
class RoomType:
    type: str
    confidence: float


@dataclass
class EarlyStop:
    switch: bool
    reason: str = ""


@dataclass
class RoomChoice:
    room_id: str
    reason: str = ""
    scores: dict[str, float] = field(default_factory=dict)


@dataclass
class AttributeValue:
    value: str
    confidence: float


@dataclass
class RelationVerdict:
    holds: bool
    confidence: float


@dataclass
class DecisionRecord:
    kind: str
    context: dict[str, Any]
    answer: dict[str, Any]
    latency_ms: float
    backend: str
    fallback: bool = False
    error: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class DecisionLog:
    """Every decision of an episode, in order; summarised into the result line."""

    def __init__(self) -> None:
        self.records: list[DecisionRecord] = []

    def add(self, record: DecisionRecord) -> None:
        self.records.append(record)

    @property
    def calls(self) -> int:
        return len(self.records)

    @property
    def fallbacks(self) -> int:
        return sum(r.fallback for r in self.records)

    def clear(self) -> None:
        self.records.clear()


class Reasoner(Protocol):
    """Room-level decisions, attributes and relations (paper Sec. IV-A, IV-B)."""

    name: str
    log: DecisionLog

    def reset(self, goal: Goal) -> None: ...

    def room_match(self, room_type: str, wanted: str) -> float:
        """How well an inferred room type meets a goal's room constraint, in [0, 1]."""
        ...

    def room_category(self, room: RoomInfo) -> RoomType: ...

    def early_stop(self, current: RoomInfo, new: RoomInfo, goal: Goal) -> EarlyStop: ...

    def room_query(self, candidates: list[RoomInfo], goal: Goal,
                   trajectory: np.ndarray | None = None) -> RoomChoice: ...

    def object_attribute(self, obj: ObjectInfo, attribute: str) -> AttributeValue: ...

    def relation(self, a: ObjectInfo, b: ObjectInfo, relation: str,
                 images: list[np.ndarray] | None = None) -> RelationVerdict: ...
