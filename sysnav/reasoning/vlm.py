"""``VLMReasoner``: the paper's VLM decisions through any OpenAI-compatible chat endpoint.

Gemini's OpenAI-compatible endpoint, vLLM, Ollama and llama.cpp's server all accept
``POST {base_url}/chat/completions``. Images travel as base64 JPEG data URLs, the structured
context (room attributes, object lists, distances) as JSON in the prompt, and answers must be a
JSON object that passes the decision's schema. Timeouts, retries with backoff (429 and 5xx,
honouring ``Retry-After``), a per-episode call budget and a response cache keep it robust and
cheap; on any failure or invalid answer the decision is PriorReasoner's, and the record says so.
The API key comes from ``SYSNAV_VLM_API_KEY`` only and never enters a log or a result.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import socket
import time
import urllib.error
import urllib.request
from collections import OrderedDict
from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np

from sysnav.jpeg import encode_jpeg
from sysnav.reasoning.prior import PriorReasoner
from sysnav.reasoning.protocol import (UNEXPLORED, UNEXPLORED_NOTE, AttributeValue,
                                       DecisionLog, DecisionRecord, EarlyStop, ObjectInfo,
                                       RelationVerdict, RoomChoice, RoomInfo, RoomType,
                                       attribute_question, early_stop_question,
                                       relation_question, room_category_question,
                                       room_query_question)
from sysnav.vocabulary import COLOURS
from sysnav.types import Goal

SYSTEM_PROMPT = ("You are the semantic reasoner of a mobile robot searching a building for an "
                 "object. You answer one question at a time with a single JSON object that "
                 "follows the schema given, and nothing else. A room's \"glimpsed\" entry "
                 "lists goal-category detections seen once so far, with the detector's "
                 "confidence: perhaps the goal, perhaps a false detection. A room of type "
                 "\"unknown\" with no objects is one the robot has not seen into yet: it may "
                 "be any kind of room.")


@dataclass(frozen=True)
class VLMConfig:
    base_url: str
    model: str
    api_key_env: str = "SYSNAV_VLM_API_KEY"
    timeout_s: float = 20.0
    retries: int = 2
    backoff_s: float = 0.5
    max_backoff_s: float = 8.0
    budget_per_episode: int = 40
    cache_size: int = 512
    image_max_side: int = 512
    max_tokens_per_episode: int | None = None
    price_in_per_mtok: float = 0.0
    price_out_per_mtok: float = 0.0
    max_cost_per_episode: float | None = None

    def price(self, usage: dict[str, int] | None) -> float:
        """What a reply's tokens cost, at the prices given per million tokens."""
        if not usage:
            return 0.0
        return (int(usage.get("prompt_tokens", 0)) * self.price_in_per_mtok +
                int(usage.get("completion_tokens", 0)) * self.price_out_per_mtok) / 1e6

    @staticmethod
    def from_env(base_url: str | None = None, model: str | None = None,
                 **budgets: Any) -> "VLMConfig":
        url = base_url or os.environ.get("SYSNAV_VLM_BASE_URL")
        name = model or os.environ.get("SYSNAV_VLM_MODEL")
        if not url or not name:
            raise ValueError("the VLM reasoner needs a base URL and a model (--vlm-base-url and "
                             "--vlm-model, or SYSNAV_VLM_BASE_URL and SYSNAV_VLM_MODEL)")
        return VLMConfig(url.rstrip("/"), name, **budgets)


class VLMError(RuntimeError):
    pass


class BudgetSpent(VLMError):
    """A call, token or cost budget of the episode is used up."""


@dataclass
class Exchange:
    """One question's round trip: the parsed answer, the reply's text and token counts
    (``None`` when the answer came from the cache, which costs nothing)."""

    answer: dict[str, Any]
    raw: str | None = None
    usage: dict[str, int] | None = None


def _schema_check(answer: Any, schema: dict[str, Any]) -> dict[str, Any]:
    """Validate a flat JSON object against {field: (type, allowed or None)}."""
    if not isinstance(answer, dict):
        raise VLMError("answer is not a JSON object")
    out = {}
    for key, (typ, allowed) in schema.items():
        if key not in answer:
            raise VLMError(f"answer lacks {key!r}")
        value = answer[key]
        if typ is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, typ) or (typ is not bool and isinstance(value, bool)):
            raise VLMError(f"answer field {key!r} is not {typ.__name__}")
        if allowed is not None and value not in allowed:
            raise VLMError(f"answer field {key!r} = {value!r} is not one of the choices")
        if typ is float and not 0.0 <= value <= 1.0:
            raise VLMError(f"answer field {key!r} is outside [0, 1]")
        out[key] = value
    return out


def encode_image(image: np.ndarray, max_side: int) -> str:
    """A JPEG data URL, downscaled so its longer side is at most ``max_side``."""
    h, w = image.shape[:2]
    scale = max_side / max(w, h)
    size = (max(1, int(w * scale)), max(1, int(h * scale))) if scale < 1 else None
    data = encode_jpeg(image, size, quality=85)
    return "data:image/jpeg;base64," + base64.b64encode(data).decode("ascii")


def _strip_fences(text: str) -> str:
    m = re.search(r"```(?:json)?\s*(.*?)```", text, re.S)
    return m.group(1) if m else text


class VLMReasoner:
    name = "vlm"

    def __init__(self, config: VLMConfig, fallback: PriorReasoner | None = None,
                 opener: Callable[..., Any] = urllib.request.urlopen,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.config = config
        self.fallback = fallback or PriorReasoner()
        self.log = DecisionLog()
        self._key = os.environ.get(config.api_key_env, "")
        self._opener = opener
        self._sleep = sleep
        self._cache: OrderedDict[str, dict[str, Any]] = OrderedDict()
        self.calls_made = 0
        self.tokens_used = 0
        self.cost_spent = 0.0

    def reset(self, goal: Goal) -> None:
        self.log.clear()
        self.fallback.reset(goal)
        self.calls_made = 0
        self.tokens_used = 0
        self.cost_spent = 0.0

    def _budget_left(self) -> str | None:
        """Why no further call may be made this episode, or ``None``."""
        cfg = self.config
        if self.calls_made >= cfg.budget_per_episode:
            return f"call budget of {cfg.budget_per_episode} per episode spent"
        if cfg.max_tokens_per_episode is not None and \
                self.tokens_used >= cfg.max_tokens_per_episode:
            return (f"token budget of {cfg.max_tokens_per_episode} per episode spent "
                    f"({self.tokens_used} used)")
        if cfg.max_cost_per_episode is not None and self.cost_spent >= cfg.max_cost_per_episode:
            return (f"cost budget of {cfg.max_cost_per_episode:g} per episode spent "
                    f"({self.cost_spent:.4f} used)")
        return None

    def _scrub(self, text: str) -> str:
        return text.replace(self._key, "***") if self._key else text

    def _post(self, body: bytes) -> dict[str, Any]:
        headers = {"Content-Type": "application/json"}
        if self._key:
            headers["Authorization"] = f"Bearer {self._key}"
        req = urllib.request.Request(f"{self.config.base_url}/chat/completions", data=body,
                                     headers=headers, method="POST")
        with self._opener(req, timeout=self.config.timeout_s) as resp:
            return json.loads(resp.read().decode("utf-8"))

    def _prompt(self, question: str, context: dict[str, Any], schema: dict[str, Any]) -> str:
        fields = {k: (t.__name__ if allowed is None else f"one of {list(allowed)}")
                  for k, (t, allowed) in schema.items()}
        return (f"{question}\nContext (JSON): {json.dumps(context, sort_keys=True)}\n"
                f"Reply with a JSON object with exactly these fields: {json.dumps(fields)}")

    def _ask(self, prompt: str, schema: dict[str, Any], images: list[np.ndarray]) -> Exchange:
        """One validated answer, from the cache or the endpoint (with retries)."""
        content: list[dict[str, Any]] = [{"type": "text", "text": prompt}]
        urls = [encode_image(im, self.config.image_max_side) for im in images]
        content += [{"type": "image_url", "image_url": {"url": u}} for u in urls]
        key = hashlib.sha256((self.config.model + prompt + "".join(urls)).encode()).hexdigest()
        if key in self._cache:
            self._cache.move_to_end(key)
            return Exchange(self._cache[key])
        spent = self._budget_left()
        if spent:
            raise BudgetSpent(spent)
        body = json.dumps({"model": self.config.model, "temperature": 0,
                           "response_format": {"type": "json_object"},
                           "messages": [{"role": "system", "content": SYSTEM_PROMPT},
                                        {"role": "user", "content": content}]}).encode()
        last = "no attempt"
        for attempt in range(self.config.retries + 1):
            spent = self._budget_left()
            if spent:
                raise BudgetSpent(f"{spent} ({last})")
            self.calls_made += 1
            delay = min(self.config.backoff_s * (2 ** attempt), self.config.max_backoff_s)
            try:
                reply = self._post(body)
                usage = reply.get("usage") if isinstance(reply, dict) else None
                usage = {k: int(v) for k, v in usage.items()
                         if isinstance(v, int) and not isinstance(v, bool)} \
                    if isinstance(usage, dict) else None
                self.tokens_used += sum((usage or {}).get(k, 0)
                                        for k in ("prompt_tokens", "completion_tokens"))
                self.cost_spent += self.config.price(usage)
                text = reply["choices"][0]["message"]["content"]
                answer = _schema_check(json.loads(_strip_fences(text)), schema)
                self._cache[key] = answer
                if len(self._cache) > self.config.cache_size:
                    self._cache.popitem(last=False)
                return Exchange(answer, text, usage)
            except urllib.error.HTTPError as exc:
                last = f"HTTP {exc.code}"
                if exc.code != 429 and exc.code < 500:
                    raise VLMError(last) from None
                retry_after = exc.headers.get("Retry-After") if exc.headers else None
                if retry_after and retry_after.replace(".", "", 1).isdigit():
                    delay = min(float(retry_after), self.config.max_backoff_s)
            except (urllib.error.URLError, socket.timeout, TimeoutError, ConnectionError) as exc:
                last = f"no answer ({type(exc).__name__})"
            except (KeyError, IndexError, TypeError, AttributeError,
                    json.JSONDecodeError) as exc:
                last = f"malformed reply ({type(exc).__name__})"
            except VLMError as exc:
                last = f"invalid answer: {exc}"
            if attempt < self.config.retries:
                self._sleep(delay)
        raise VLMError(last)

    def _decide(self, kind: str, question: dict[str, Any], text: str, context: dict[str, Any],
                schema: dict[str, Any], images: list[np.ndarray],
                convert: Callable[[dict[str, Any]], Any], fallback: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        prompt = self._prompt(text, context, schema)
        try:
            ex = self._ask(prompt, schema, images)
            result = convert(ex.answer)
            self.log.add(DecisionRecord(kind, context, ex.answer,
                                        (time.perf_counter() - t0) * 1000, self.name,
                                        question=question, decision=asdict(result),
                                        prompt=prompt, raw=ex.raw, usage=ex.usage,
                                        cost=self.config.price(ex.usage), images=images))
            return result
        except VLMError as exc:
            result = fallback()
            self.log.add(DecisionRecord(kind, context, {"fallback": type(result).__name__,
                                                        **_as_dict(result)},
                                        (time.perf_counter() - t0) * 1000, self.name,
                                        fallback=True, error=self._scrub(str(exc)),
                                        question=question, decision=asdict(result),
                                        prompt=prompt, images=images,
                                        budget=isinstance(exc, BudgetSpent)))
            return result

    def room_match(self, room_type: str, wanted: str) -> float:
        """How well a room type meets a room constraint: a word-level question, answered
        offline by the prior's language model (no call is worth spending on it)."""
        return self.fallback.room_match(room_type, wanted)

    def room_category(self, room: RoomInfo) -> RoomType:
        types = list(self.fallback.room_types)
        return self._decide(
            "room_category", room_category_question(room),
            "What kind of room is this? Use the objects seen in it and the image.",
            {"room": room.summary(), "room_types": types},
            {"type": (str, types), "confidence": (float, None)},
            [room.image] if room.image is not None else [],
            lambda a: RoomType(a["type"], a["confidence"]),
            lambda: self.fallback.room_category(room))

    def early_stop(self, current: RoomInfo, new: RoomInfo, goal: Goal) -> EarlyStop:
        return self._decide(
            "early_stop", early_stop_question(current, new, goal),
            f"The robot is exploring room {current.id} and has just found room {new.id}. "
            f"Should it stop exploring the current room and switch to the new one to find the "
            f"goal sooner? A room's covered_fraction is the share of it searched so far "
            f"without finding the goal." + (UNEXPLORED_NOTE if UNEXPLORED in (current.id, new.id)
                                            else ""),
            {"goal": goal.text, "current_room": current.summary(), "new_room": new.summary()},
            {"switch": (bool, None), "reason": (str, None)},
            [im for im in (current.image, new.image) if im is not None],
            lambda a: EarlyStop(a["switch"], a["reason"]),
            lambda: self.fallback.early_stop(current, new, goal))

    def room_query(self, candidates: list[RoomInfo], goal: Goal,
                   trajectory: np.ndarray | None = None) -> RoomChoice:
        ids = [r.id for r in candidates]
        traj = [] if trajectory is None else np.round(np.asarray(trajectory)[-20:], 1).tolist()
        return self._decide(
            "room_query", room_query_question(candidates, goal),
            "The current room is covered and the goal was not found. Which uncovered room is "
            "most likely to hold the goal? Weigh distance too." +
            (UNEXPLORED_NOTE if UNEXPLORED in ids else ""),
            {"goal": goal.text, "candidates": [r.summary() for r in candidates],
             "recent_trajectory_xy": traj},
            {"room_id": (str, ids), "reason": (str, None)},
            [r.image for r in candidates if r.image is not None][:4],
            lambda a: RoomChoice(a["room_id"], a["reason"]),
            lambda: self.fallback.room_query(candidates, goal, trajectory))

    def object_attribute(self, obj: ObjectInfo, attribute: str) -> AttributeValue:
        allowed = list(COLOURS) if attribute in ("color", "colour") else None
        return self._decide(
            "object_attribute", attribute_question(obj, attribute),
            f"What is the {attribute} of the {obj.category} in the image?",
            {"object": obj.id, "category": obj.category, "attribute": attribute},
            {"value": (str, allowed), "confidence": (float, None)},
            [obj.image] if obj.image is not None else [],
            lambda a: AttributeValue(a["value"], a["confidence"]),
            lambda: self.fallback.object_attribute(obj, attribute))

    def relation(self, a: ObjectInfo, b: ObjectInfo, relation: str,
                 images: list[np.ndarray] | None = None) -> RelationVerdict:
        return self._decide(
            "relation", relation_question(a, b, relation),
            f"Is the {a.category} ({a.id}) {relation.replace('_', ' ')} the {b.category} "
            f"({b.id})?",
            {"a": {"id": a.id, "category": a.category, "center": list(a.center),
                   "size": list(a.size)},
             "b": {"id": b.id, "category": b.category, "center": list(b.center),
                   "size": list(b.size)}, "relation": relation},
            {"holds": (bool, None), "confidence": (float, None)},
            list(images or [])[:3],
            lambda ans: RelationVerdict(ans["holds"], ans["confidence"]),
            lambda: self.fallback.relation(a, b, relation, images))


def _as_dict(result: Any) -> dict[str, Any]:
    return {k: v for k, v in vars(result).items() if isinstance(v, (str, int, float, bool))}
