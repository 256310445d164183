"""Transcripts of the reasoner's decisions (``reasoner.jsonl``), and replaying them.

A transcript is a JSON-lines file: a header (``format``, the episode, the goal, the
reasoner), then one line per decision, written the moment it is made, with the question,
the prompt and context the back-end was given, the images sent (JPEG files in ``images/``
beside it, each saved once and named by its content), the reply's text, the parsed answer,
the typed decision, latency, tokens, cost, and a fallback with its reason. The API key is
never among them (the VLM client scrubs it from every error it records). At the episode's end
the agent's own events follow (``{"t", "event"}``: a switch of room, a target accepted or
rejected), so that a time line shows what the robot did after each decision.

``ReplayReasoner`` answers from a transcript: a VLM run repeated without the endpoint. It
matches each question by kind and content, in the order they were asked; a question the
transcript does not hold is an error that names it, or, with ``on_missing="prior"``, is
answered by the prior and recorded as a fallback.
"""

from __future__ import annotations

import hashlib
import json
from collections import deque
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from sysnav.jpeg import encode_jpeg
from sysnav.reasoning.protocol import (KINDS, AttributeValue, DecisionLog, DecisionRecord,
                                       EarlyStop, ObjectInfo, Reasoner, RelationVerdict,
                                       RoomChoice, RoomInfo, RoomType, attribute_question,
                                       decision_from_dict, early_stop_question,
                                       relation_question, room_category_question,
                                       room_query_question)
from sysnav.types import Goal

TRANSCRIPT_FORMAT = "sysnav-transcript/1"


class TranscriptWriter:
    """A ``DecisionLog`` sink: one line per decision, flushed as it is written."""

    def __init__(self, path: Path, header: dict[str, Any]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.images = self.path.parent / "images"
        self._file = self.path.open("w", encoding="utf-8")
        self._write({"format": TRANSCRIPT_FORMAT, **header})

    def _write(self, entry: dict[str, Any]) -> None:
        self._file.write(json.dumps(entry, sort_keys=True, default=_plain) + "\n")
        self._file.flush()

    def _image(self, image: np.ndarray) -> str:
        rgb = np.ascontiguousarray(np.asarray(image)[..., :3], dtype=np.uint8)
        name = hashlib.sha1(rgb.tobytes() + str(rgb.shape).encode()).hexdigest()[:16] + ".jpg"
        path = self.images / name
        if not path.exists():
            self.images.mkdir(parents=True, exist_ok=True)
            path.write_bytes(encode_jpeg(rgb, None, quality=85))
        return f"images/{name}"

    def __call__(self, record: DecisionRecord) -> None:
        entry = record.to_dict()
        entry["images"] = [self._image(im) for im in record.images]
        entry["latency_ms"] = round(record.latency_ms, 2)
        self._write(entry)

    def event(self, t: float, text: str) -> None:
        """What the robot did, at its time (the agent's own event line): the time line puts
        each decision beside what followed it."""
        self._write({"t": t, "event": text})

    def close(self) -> None:
        self._file.close()


def _plain(value: Any) -> Any:
    """numpy scalars and arrays in a record, as JSON has them."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} in a transcript record")


def read_transcript(path: Path, events: bool = False
                    ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The header and the decision lines of a transcript (with the agent's event lines too,
    in file order, when ``events``); a file that is not one raises ``ValueError`` naming the
    problem."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise ValueError(f"transcript {path}: {exc.strerror}") from None
    rows = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            raise ValueError(f"transcript {path}, line {n}: not JSON") from None
    if not rows or not isinstance(rows[0], dict) or rows[0].get("format") != TRANSCRIPT_FORMAT:
        raise ValueError(f"transcript {path}: not a {TRANSCRIPT_FORMAT} file")
    for n, row in enumerate(rows[1:], 2):
        if isinstance(row, dict) and isinstance(row.get("event"), str):
            continue
        if not isinstance(row, dict) or row.get("kind") not in KINDS or \
                not isinstance(row.get("decision"), dict):
            raise ValueError(f"transcript {path}, line {n}: neither a decision nor an event")
    return rows[0], [r for r in rows[1:] if events or "event" not in r]


def question_key(kind: str, question: dict[str, Any]) -> str:
    return kind + ":" + json.dumps(question, sort_keys=True, default=_plain)


class ReplayMissing(RuntimeError):
    """A question the transcript does not hold: the replayed run has gone its own way."""


class ReplayReasoner:
    """Answers from a transcript; ``fallback`` (the prior) answers ``room_match`` and, with
    ``on_missing="prior"``, the questions the transcript lacks."""

    name = "replay"

    def __init__(self, path: Path, fallback: Reasoner, on_missing: str = "error") -> None:
        if on_missing not in ("error", "prior"):
            raise ValueError(f"on_missing is 'error' or 'prior', not {on_missing!r}")
        self.path = Path(path)
        self.header, rows = read_transcript(self.path)
        self.fallback = fallback
        self.on_missing = on_missing
        self.log = DecisionLog()
        self._rows = rows
        self._left: dict[str, deque[dict[str, Any]]] = {}

    def reset(self, goal: Goal) -> None:
        self.log.clear()
        self.fallback.reset(goal)
        self._left = {}
        for row in self._rows:
            self._left.setdefault(question_key(row["kind"], row.get("question", {})),
                                  deque()).append(row)

    def _answer(self, kind: str, question: dict[str, Any], ask_prior) -> Any:
        queue = self._left.get(question_key(kind, question))
        if queue:
            row = queue.popleft()
            decision = decision_from_dict(kind, row["decision"])
            self.log.add(DecisionRecord(kind, row.get("context", {}), row.get("answer", {}),
                                        0.0, self.name, bool(row.get("fallback")),
                                        row.get("error"), question, row["decision"],
                                        row.get("prompt"), row.get("raw"), row.get("usage"),
                                        float(row.get("cost", 0.0)), replayed=True,
                                        budget=bool(row.get("budget"))))
            return decision
        text = f"{kind} question {json.dumps(question, sort_keys=True)}"
        if self.on_missing == "error":
            raise ReplayMissing(f"the transcript {self.path} holds no {text}")
        decision = ask_prior()
        self.log.add(DecisionRecord(kind, question, {}, 0.0, self.name, True,
                                    f"not in the transcript, answered by the prior: {text}",
                                    question, asdict(decision)))
        return decision

    def room_match(self, room_type: str, wanted: str) -> float:
        return self.fallback.room_match(room_type, wanted)

    def room_category(self, room: RoomInfo) -> RoomType:
        return self._answer("room_category", room_category_question(room),
                            lambda: self.fallback.room_category(room))

    def early_stop(self, current: RoomInfo, new: RoomInfo, goal: Goal) -> EarlyStop:
        return self._answer("early_stop", early_stop_question(current, new, goal),
                            lambda: self.fallback.early_stop(current, new, goal))

    def room_query(self, candidates: list[RoomInfo], goal: Goal,
                   trajectory: np.ndarray | None = None) -> RoomChoice:
        return self._answer("room_query", room_query_question(candidates, goal),
                            lambda: self.fallback.room_query(candidates, goal, trajectory))

    def object_attribute(self, obj: ObjectInfo, attribute: str) -> AttributeValue:
        return self._answer("object_attribute", attribute_question(obj, attribute),
                            lambda: self.fallback.object_attribute(obj, attribute))

    def relation(self, a: ObjectInfo, b: ObjectInfo, relation: str,
                 images: list[np.ndarray] | None = None) -> RelationVerdict:
        return self._answer("relation", relation_question(a, b, relation),
                            lambda: self.fallback.relation(a, b, relation, images))
