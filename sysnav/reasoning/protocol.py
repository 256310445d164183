"""The reasoner's decisions (the paper's VLM queries) and the records every decision leaves.

Contexts are plain data built from the scene graph: what the robot has seen, never the world's
truth. Every reasoner (prior, VLM, oracle) answers the same five questions.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Protocol

import numpy as np

from sysnav.types import Goal


# The id of the room that stands for the part of the building not mapped yet: nothing seen
# in it, at the nearest place the map opens onto unknown space.
UNEXPLORED = "unexplored"

UNEXPLORED_NOTE = (f" A room with id {UNEXPLORED!r} stands for the part of the building not "
                   f"mapped yet, beginning at the given distance: nothing is known of it.")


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
    # The share of the room's mapped floor seen from close enough (None: not tracked).
    coverage: float | None = None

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
        if self.coverage is not None:
            out["covered_fraction"] = round(self.coverage, 2)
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


DECISIONS: dict[str, type] = {"room_category": RoomType, "early_stop": EarlyStop,
                              "room_query": RoomChoice, "object_attribute": AttributeValue,
                              "relation": RelationVerdict}
KINDS = tuple(DECISIONS)


def decision_from_dict(kind: str, data: dict[str, Any]) -> Any:
    """The typed decision a transcript line holds (``DecisionRecord.decision``)."""
    if kind not in DECISIONS:
        raise ValueError(f"unknown decision kind {kind!r}; expected one of {', '.join(KINDS)}")
    return DECISIONS[kind](**data)


def room_category_question(room: RoomInfo) -> dict[str, Any]:
    """What identifies a question, whichever reasoner answers it: the replay matches on
    this (the prompt and context differ from one back-end to another)."""
    return {"room": room.summary()}


def early_stop_question(current: RoomInfo, new: RoomInfo, goal: Goal) -> dict[str, Any]:
    return {"current": current.summary(), "new": new.summary(), "goal": goal.text}


def room_query_question(candidates: list[RoomInfo], goal: Goal) -> dict[str, Any]:
    return {"candidates": [r.summary() for r in candidates], "goal": goal.text}


def attribute_question(obj: ObjectInfo, attribute: str) -> dict[str, Any]:
    return {"object": obj.id, "category": obj.category, "attribute": attribute}


def relation_question(a: ObjectInfo, b: ObjectInfo, relation: str) -> dict[str, Any]:
    return {"a": a.id, "b": b.id, "relation": relation}


@dataclass
class DecisionRecord:
    """One decision as it was made. ``question`` identifies it across back-ends; ``context``
    and ``prompt`` are what this back-end was given, ``answer`` what it returned (parsed),
    ``raw`` the reply's text; ``decision`` is the typed result the agent got. ``usage`` holds
    the endpoint's token counts, ``cost`` their price; ``t`` is the simulated time;
    ``budget`` marks a fallback made because a budget was spent."""

    kind: str
    context: dict[str, Any]
    answer: dict[str, Any]
    latency_ms: float
    backend: str
    fallback: bool = False
    error: str | None = None
    question: dict[str, Any] = field(default_factory=dict)
    decision: dict[str, Any] = field(default_factory=dict)
    prompt: str | None = None
    raw: str | None = None
    usage: dict[str, int] | None = None
    cost: float = 0.0
    t: float | None = None
    replayed: bool = False
    budget: bool = False
    images: list[np.ndarray] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "images"}


class DecisionLog:
    """Every decision of an episode, in order; summarised into the result line. A ``sink``
    (a transcript writer) receives each record the moment it is added, stamped with ``t``,
    the simulated time the episode's runner sets before each step."""

    def __init__(self) -> None:
        self.records: list[DecisionRecord] = []
        self.sink: Callable[[DecisionRecord], None] | None = None
        self.t: float | None = None

    def add(self, record: DecisionRecord) -> None:
        if record.t is None:
            record.t = self.t
        self.records.append(record)
        if self.sink is not None:
            self.sink(record)

    def record(self, kind: str, backend: str, question: dict[str, Any],
               context: dict[str, Any], answer: dict[str, Any], decision: Any,
               t0: float) -> None:
        """A decision made offline (prior, oracle): no prompt, no tokens."""
        self.add(DecisionRecord(kind, context, answer, (time.perf_counter() - t0) * 1000,
                                backend, question=question, decision=asdict(decision)))

    @property
    def calls(self) -> int:
        return len(self.records)

    @property
    def fallbacks(self) -> int:
        return sum(r.fallback for r in self.records)

    def by_kind(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for r in self.records:
            out[r.kind] = out.get(r.kind, 0) + 1
        return out

    def tokens(self) -> tuple[int, int]:
        """Prompt and completion tokens over the episode, as the endpoint reported them."""
        used = [r.usage or {} for r in self.records]
        return (sum(int(u.get("prompt_tokens", 0)) for u in used),
                sum(int(u.get("completion_tokens", 0)) for u in used))

    @property
    def cost(self) -> float:
        return sum(r.cost for r in self.records)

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
