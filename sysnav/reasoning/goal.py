"""Goal parsing: ``category[, constraint]*`` (the paper's form) and plain phrases into ``Goal``.

    refrigerator                       -> refrigerator
    chair, red                         -> chair + attribute colour=red
    tv_monitor, in the lounge          -> tv_monitor + room lounge
    microwave, near the refrigerator   -> microwave + relation near refrigerator
    the red chair near the window      -> chair + colour red + relation near window

Category words are matched to the vocabulary (``sysnav.vocabulary``: names, synonyms, plurals,
head nouns; "couch" is a sofa), then by sentence-embedding similarity; a phrase that matches
nothing but still reads as a noun (like the vocabulary's words, or words the language model
knows whole) is kept as a new category (open vocabulary). The user's own word is kept beside
the category for the detector's prompt. Empty or meaningless goals are refused with
``GoalError``, one line naming the goal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from sysnav.errors import SysNavInputError
from sysnav import vocabulary as V
from sysnav.reasoning.embedding import TextEncoder
from sysnav.types import Constraint, Goal

MATCH_THRESHOLD = 0.62
MEANING_THRESHOLD = 0.45
_LEAD = re.compile(r"^(please\s+)?((go\s+to|navigate\s+to|find|look\s+for|search\s+for|"
                   r"locate|get\s+to|take\s+me\s+to)\s+)?((the|a|an|some|my)\s+)?")
_ARTICLE = re.compile(r"^(the|a|an|some|my)\s+")
_REL_WORDS = sorted(V.RELATIONS, key=len, reverse=True)
_REL_SPLIT = re.compile(r"\s+(" + "|".join(re.escape(r) for r in _REL_WORDS) + r")\s+")


class GoalError(SysNavInputError):
    pass


@dataclass
class _Resolved:
    name: str
    score: float


class GoalParser:
    """Parses goal texts against a vocabulary, with an optional encoder for open vocabulary."""

    def __init__(self, encoder: TextEncoder | None = None,
                 objects: tuple[str, ...] = V.OBJECTS,
                 room_types: tuple[str, ...] = V.ROOM_PRESETS["any"]) -> None:
        self.encoder = encoder
        self.objects = objects
        self.room_types = room_types

    def _nearest(self, text: str, names: tuple[str, ...]) -> _Resolved:
        if self.encoder is None:
            return _Resolved("", 0.0)
        emb = self.encoder.encode([f"a {text}"] + [f"a {V.phrase(n)}" for n in names])
        sims = emb[1:] @ emb[0]
        i = int(np.argmax(sims))
        return _Resolved(names[i], float(sims[i]))

    def resolve_category(self, text: str) -> str:
        words = _ARTICLE.sub("", text.strip().lower()).strip()
        if not re.search(r"[a-z]", words):
            raise GoalError(f"goal {text!r}: no object named")
        known = V.canonical(words, self.objects)
        if known is not None:
            return known
        near = self._nearest(words, self.objects)
        if near.score >= MATCH_THRESHOLD:
            return near.name
        if self.encoder is not None and near.score < MEANING_THRESHOLD and not all(
                self.encoder.is_word(w) for w in re.split(r"[\s_-]+", words) if w):
            raise GoalError(f"goal {text!r}: cannot make out an object in it")
        if not re.fullmatch(r"[a-z][a-z _-]*", words):
            raise GoalError(f"goal {text!r}: cannot make out an object in it")
        return V.normalize(words)

    def resolve_room(self, text: str) -> str | None:
        words = _ARTICLE.sub("", text.strip().lower()).strip()
        snake = re.sub(r"[\s-]+", "_", words)
        if snake in self.room_types:
            return snake
        if words in V.ROOM_SYNONYMS:
            return V.ROOM_SYNONYMS[words]
        if words.endswith(" room") and re.sub(r"\s+room$", "", words).replace(" ", "_") in \
                self.room_types:
            return re.sub(r"\s+room$", "", words).replace(" ", "_")
        near = self._nearest(words, self.room_types)
        if near.score >= MATCH_THRESHOLD and ("room" in words or near.score >= 0.75):
            return near.name
        return None

    def _modifiers(self, head: str) -> tuple[str, list[Constraint]]:
        """Split colour and material words off the front of a noun phrase."""
        words = head.split()
        cons: list[Constraint] = []
        while len(words) > 1:
            w = words[0]
            colour = V.colour(w)
            if colour is not None:
                cons.append(Constraint("attribute", colour, "color"))
            elif w in V.MATERIALS:
                cons.append(Constraint("attribute", V.MATERIALS[w], "material"))
            else:
                break
            words = words[1:]
        return " ".join(words), cons

    def _constraint(self, part: str, goal_text: str) -> Constraint:
        part = _ARTICLE.sub("", part.strip().lower()).strip()
        if not part:
            raise GoalError(f"goal {goal_text!r}: empty constraint")
        colour = V.colour(part)
        if colour is not None:
            return Constraint("attribute", colour, "color")
        if part in V.MATERIALS:
            return Constraint("attribute", V.MATERIALS[part], "material")
        for rel in _REL_WORDS:
            if part.startswith(rel + " "):
                rest = part[len(rel):].strip()
                kind = V.RELATIONS[rel]
                if kind == "in":
                    room = self.resolve_room(rest)
                    if room is not None:
                        return Constraint("room", room)
                return Constraint("relation", self.resolve_category(rest), kind)
        room = self.resolve_room(part)
        if room is not None:
            return Constraint("room", room)
        words = part.split()
        colour = V.colour(words[0])
        if colour is not None and len(words) == 2 and words[1] in ("colour", "color",
                                                                   "coloured", "colored"):
            return Constraint("attribute", colour, "color")
        raise GoalError(f"goal {goal_text!r}: cannot read the constraint {part!r} (expected a "
                        f"colour, a material, 'in the <room>' or '<on|near|next to|under> the "
                        f"<object>')")

    def parse(self, text: str) -> Goal:
        if text is None or not text.strip():
            raise GoalError("goal is empty: name an object, e.g. 'chair, red'")
        clean = re.sub(r"[.!?;]+$", "", text.strip().lower())
        clean = re.sub(r"\s+", " ", clean)
        parts = [p.strip() for p in clean.split(",")]
        head = _LEAD.sub("", parts[0]).strip()
        rest = parts[1:]
        pieces = _REL_SPLIT.split(f" {head} ")
        head = pieces[0].strip()
        for k in range(1, len(pieces) - 1, 2):
            rest.insert(0, f"{pieces[k]} {pieces[k + 1].strip()}")
        head, constraints = self._modifiers(head)
        category = self.resolve_category(head)
        for part in rest:
            if part:
                constraints.append(self._constraint(part, text))
        word = V.normalize(_ARTICLE.sub("", head))
        return Goal(category, constraints, text, word if word != category else "")
