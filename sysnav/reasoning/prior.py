"""``PriorReasoner``: the offline reasoner, common sense from a sentence-embedding model.

Affinities come from all-MiniLM-L6-v2 with prompts measured on generated apartments and
buildings (``scripts/reasoner_eval.py``): objects and room types each embedded as the mean over
a few prompt templates ("a {object} in a room", "a {room} in a house", ...), and every room
type's mean affinity to the whole object vocabulary subtracted first (calibration: without it,
generic rooms such as "living room" attract every object). A room's relevance to a goal adds
three terms: the goal's affinity to the room's type, its affinity to the objects seen there (a
microwave is found by a refrigerator) and whether the goal category itself was seen there (a
confirmed object, or a glimpse weighted by its confidence); room choice subtracts a distance
cost. Colours come from the best-view crop, relations from the 3D boxes.
"""

from __future__ import annotations

import time

import numpy as np

from sysnav import vocabulary as V
from sysnav.reasoning.colour import dominant_colour
from sysnav.reasoning.embedding import TextEncoder, shared_encoder
from sysnav.reasoning.protocol import (UNEXPLORED, AttributeValue, DecisionLog, EarlyStop,
                                       ObjectInfo, RelationVerdict, RoomChoice, RoomInfo, RoomType,
                                       attribute_question, early_stop_question,
                                       relation_question, room_category_question,
                                       room_query_question)
from sysnav.reasoning.relations import relation_holds
from sysnav.types import Goal

_ROOM_TEMPLATES = {
    "home": ("a {} in a house", "a {}", "inside a {}", "a photo of a {}"),
    "building": ("a {} in an office building", "a {}", "inside a {}", "a photo of a {}"),
    "any": ("a {}", "inside a {}", "a photo of a {}"),
}
_OBJECT_TEMPLATES = ("a {} in a room", "a room with a {}")
# How far another room type counts toward a room constraint, at most (below the 0.75 that
# meets one).
OTHER_ROOM = 0.7
# Room words as the language model reads them best, measured on the rooms of 12 generated
# buildings (``scripts/reasoner_eval.py --kind building --seed 700``): with the dictionary
# words, "pantry" drew storerooms (33 of 45) and labs (16 of 45), since a pantry is a food
# store; with these, room types from objects went from 65% to 77% right. In homes, "living
# room" alone drew 10 of 20 living rooms to "dining room" (a sofa, a TV and an armchair read
# as dining furniture); "living room lounge" types 17 of 20 right there and 20 of 20 in 20
# further apartments (seed 9100: rooms 79% to 90% right).
_ROOM_PROMPTS = {"pantry": "kitchenette", "lab": "laboratory",
                 "restroom": "restroom with toilets", "living_room": "living room lounge"}


def _ensemble(encoder: TextEncoder, templates: tuple[str, ...], words: list[str]) -> np.ndarray:
    """Mean embedding over prompt templates, renormalised: steadier than any one prompt."""
    emb = np.mean([encoder.encode([t.format(w) for w in words]) for t in templates], axis=0)
    return emb / np.linalg.norm(emb, axis=1, keepdims=True)


def uncovered_odds(covered: float) -> float:
    """How much of a room's promise is left once ``covered`` of it has been searched without
    the target: the chance that it holds the target, relative to before, for a room that
    held it at even odds (``(1 - f) / (1 - f / 2)``: 0.67 at half covered, 0.4 at 75%)."""
    f = float(np.clip(covered, 0.0, 1.0))
    return (1.0 - f) / (1.0 - 0.5 * f)


# In a building, how much more the unexplored part scores than one room unseen: it stands
# for the many rooms down the corridor, and a room seen through its doorway with a few
# unpromising things in it was otherwise entered and searched on the way.
BUILDING_UNEXPLORED = 0.1


class PriorReasoner:
    name = "prior"

    def __init__(self, encoder: TextEncoder | None = None, rooms: str = "any",
                 distance_cost: float = 0.015, switch_margin: float = 0.04,
                 type_weight: float = 2.0, object_weight: float = 1.0,
                 glimpse_floor: float = 0.3, unexplored_bonus: float | None = None) -> None:
        """``unexplored_bonus``: what the unexplored part of the building scores above a
        room unseen (``UNEXPLORED``); by default ``BUILDING_UNEXPLORED`` in buildings, where
        the unexplored holds many rooms, and nothing in homes, where it holds one or two."""
        if rooms not in V.ROOM_PRESETS:
            raise ValueError(f"unknown room vocabulary {rooms!r}; choose one of "
                             f"{', '.join(V.ROOM_PRESETS)}")
        self.encoder = encoder or shared_encoder()
        self.room_types = V.ROOM_PRESETS[rooms]
        self.distance_cost = distance_cost
        self.switch_margin = switch_margin
        self.type_weight = type_weight
        self.object_weight = object_weight
        self.glimpse_floor = glimpse_floor
        self.unexplored_bonus = (BUILDING_UNEXPLORED if rooms == "building" else 0.0) \
            if unexplored_bonus is None else unexplored_bonus
        self.log = DecisionLog()
        self._room_emb = _ensemble(self.encoder, _ROOM_TEMPLATES[rooms],
                                   [_ROOM_PROMPTS.get(t, V.phrase(t)) for t in self.room_types])
        vocab = self._objects(list(V.OBJECTS))
        self._base = (vocab @ self._room_emb.T).mean(axis=0)
        # Calibrated affinity of every vocabulary object to every room type.
        self._affinity = vocab @ self._room_emb.T - self._base
        self._room_words = self.encoder.encode([V.phrase(t) for t in self.room_types])
        self._unknown: dict[tuple, float] = {}

    def _objects(self, categories: list[str]) -> np.ndarray:
        return _ensemble(self.encoder, _OBJECT_TEMPLATES, [V.phrase(c) for c in categories])

    def reset(self, goal: Goal) -> None:
        self.log.clear()

    def type_scores(self, categories: list[str]) -> np.ndarray:
        """Calibrated affinity of each room type to the set of object categories seen (each
        category counts once: five chairs say no more about a room than one)."""
        if not categories:
            return np.zeros(len(self.room_types))
        unique = sorted(set(categories))
        return (self._objects(unique) @ self._room_emb.T - self._base).mean(axis=0)

    def room_category(self, room: RoomInfo) -> RoomType:
        t0 = time.perf_counter()
        cats = [o.category for o in room.objects]
        if not cats:
            ans = RoomType("unknown", 0.0)
        else:
            s = self.type_scores(cats)
            z = np.exp((s - s.max()) / 0.02)
            p = z / z.sum()
            i = int(np.argmax(s))
            ans = RoomType(self.room_types[i], float(p[i]))
        self.log.record("room_category", self.name, room_category_question(room),
                        {"room": room.id, "objects": sorted(set(cats))},
                        {"type": ans.type, "confidence": round(ans.confidence, 3)}, ans, t0)
        return ans

    def room_match(self, room_type: str, wanted: str) -> float:
        """How well an inferred room type meets a goal's room constraint, in [0, 1]; 0.75 or
        more meets it. A type the rooms are typed among names a room of its own: any other
        type is another room, however alike the words (a bedroom and a living room read 0.92
        alike, and a picture in a bedroom was taken for one "in the living room"), and scores
        below that, by likeness, for ranking near misses. A type the rooms are not typed
        among (a home's "lounge") is met by its counterpart (``ROOM_EQUIVALENTS``)."""
        if room_type == wanted:
            return 1.0
        if room_type == "unknown":
            return 0.5
        if wanted not in self.room_types and V.ROOM_EQUIVALENTS.get(wanted) == room_type:
            return 1.0
        e = self.encoder.encode([V.phrase(room_type), V.phrase(wanted)])
        return OTHER_ROOM * float(np.clip((e[0] @ e[1] - 0.4) / 0.4, 0.0, 1.0))

    def relevance(self, room: RoomInfo, goal: Goal) -> float:
        """How promising a room is for the goal (higher is better; roughly in [-0.2, 1.5]).
        Of a room with nothing seen in it and no type yet, the type and object terms are
        what the model expects of a room unseen (``unknown_relevance``), not zero: any room
        with a few objects seen scored above zero on their likeness to the goal alone, so a
        restroom next door beat the whole unseen building for a microwave, and the robot
        covered it in full."""
        seen = 1.0 if goal.category in {o.category for o in room.objects} else max(
            [self.glimpse_weight(o.confidence) for o in room.glimpses
             if o.category == goal.category], default=0.0)
        if not room.objects and room.type_confidence <= 0:
            context = self.unknown_relevance(goal) + \
                (self.unexplored_bonus if room.id == UNEXPLORED else 0.0)
        else:
            context = self._context_relevance(room, goal)
        if room.coverage and context > 0:
            context *= uncovered_odds(room.coverage)
        return context + seen

    def unknown_relevance(self, goal: Goal) -> float:
        """The relevance expected of a room unseen: the mean over the room types of a room
        of that type holding the four objects the model finds likeliest there (the goal
        left out), every type counted alike."""
        key = (goal.category, tuple((c.kind, c.value) for c in goal.constraints))
        if key not in self._unknown:
            vals = []
            for k, rtype in enumerate(self.room_types):
                likeliest = [V.OBJECTS[i] for i in np.argsort(-self._affinity[:, k])
                             if V.OBJECTS[i] != goal.category][:4]
                objs = [ObjectInfo(f"typical_{n}", c, 1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
                        for n, c in enumerate(likeliest)]
                vals.append(self._context_relevance(
                    RoomInfo(f"typical_{rtype}", rtype, 0.5, objs), goal))
            self._unknown[key] = float(np.mean(vals))
        return self._unknown[key]

    def _context_relevance(self, room: RoomInfo, goal: Goal) -> float:
        """The type, object and room-constraint terms (all but the goal seen itself)."""
        g = self._objects([goal.category])[0]
        cats = [o.category for o in room.objects]
        if room.type in self.room_types and room.type_confidence > 0:
            k = self.room_types.index(room.type)
            type_term = float(g @ self._room_emb[k] - self._base[k]) * \
                min(1.0, 0.5 + room.type_confidence)
        elif cats:
            s = self.type_scores(cats)
            w = np.exp((s - s.max()) / 0.02)
            type_term = float(((g @ self._room_emb.T - self._base) * w).sum() / w.sum())
        else:
            type_term = 0.0
        obj_term = 0.0
        if cats:
            sims = self.encoder.encode([f"a {V.phrase(c)}" for c in cats]) @ \
                self.encoder.encode([f"a {V.phrase(goal.category)}"])[0]
            obj_term = float(np.sort(sims)[-3:].mean())
        score = self.type_weight * type_term + self.object_weight * obj_term
        for c in goal.constraints:
            if c.kind == "room":
                score += 0.6 * (self.room_match(room.type, c.value) - 0.5)
        return score

    def glimpse_weight(self, confidence: float) -> float:
        """How much a goal-category detection seen once counts, against 1 for a confirmed
        one. Measured in six hard building episodes (realistic detector): of the goal-category
        instances created, the twelve false ones left unconfirmed scored 0.25-0.46 (most
        within 2 m, on a wall beside the robot), the six true ones 0.46-0.62 (7-10 m away);
        below ``glimpse_floor`` a glimpse counts for nothing, and 0.3 above it in full."""
        return float(np.clip((confidence - self.glimpse_floor) / 0.3, 0.0, 1.0))

    def early_stop(self, current: RoomInfo, new: RoomInfo, goal: Goal) -> EarlyStop:
        t0 = time.perf_counter()
        here, there = self.relevance(current, goal), self.relevance(new, goal)
        has_target = goal.category in {o.category for o in current.objects}
        switch = (not has_target) and there > here + self.switch_margin
        reason = (f"relevance here {here:.2f}, there {there:.2f}" +
                  ("; a candidate is in this room" if has_target else ""))
        ans = EarlyStop(switch, reason)
        question = early_stop_question(current, new, goal)
        self.log.record("early_stop", self.name, question, question,
                        {"switch": switch, "reason": reason}, ans, t0)
        return ans

    def room_query(self, candidates: list[RoomInfo], goal: Goal,
                   trajectory: np.ndarray | None = None) -> RoomChoice:
        t0 = time.perf_counter()
        if not candidates:
            raise ValueError("room query with no candidate rooms")
        scores = {r.id: self.relevance(r, goal) - self.distance_cost * r.distance
                  for r in candidates}
        best = max(candidates, key=lambda r: (scores[r.id], -r.distance, r.id))
        ans = RoomChoice(best.id, f"highest relevance minus distance cost "
                                  f"({scores[best.id]:.2f})", scores)
        question = room_query_question(candidates, goal)
        self.log.record("room_query", self.name, question, question,
                        {"room_id": best.id,
                         "scores": {k: round(v, 3) for k, v in scores.items()}}, ans, t0)
        return ans

    def object_attribute(self, obj: ObjectInfo, attribute: str) -> AttributeValue:
        t0 = time.perf_counter()
        if attribute in ("color", "colour"):
            if obj.image is None or obj.image.size == 0:
                ans = AttributeValue("unknown", 0.0)
            else:
                mask = obj.image.reshape(-1, obj.image.shape[-1])[:, -1] > 0 \
                    if obj.image.shape[-1] == 4 else None
                rgb = obj.image[..., :3].reshape(-1, 3)
                name, share = dominant_colour(rgb, mask)
                ans = AttributeValue(name, share)
        else:
            value = obj.attributes.get(attribute)
            ans = AttributeValue(str(value), 0.5) if value is not None else \
                AttributeValue("unknown", 0.0)
        question = attribute_question(obj, attribute)
        self.log.record("object_attribute", self.name, question, question,
                        {"value": ans.value, "confidence": round(ans.confidence, 3)}, ans, t0)
        return ans

    def relation(self, a: ObjectInfo, b: ObjectInfo, relation: str,
                 images: list[np.ndarray] | None = None) -> RelationVerdict:
        t0 = time.perf_counter()
        holds, conf = relation_holds(a, b, relation)
        ans = RelationVerdict(holds, conf)
        question = relation_question(a, b, relation)
        self.log.record("relation", self.name, question, question,
                        {"holds": holds, "confidence": round(conf, 3)}, ans, t0)
        return ans

