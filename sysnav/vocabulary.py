"""One vocabulary for goals, detectors and worlds: object names, synonyms, room types, colours,
relations, and the rules that fold a word onto a name (case, spacing, plurals, synonyms).

It sits below both the agent and the simulator, so that "stove" in a goal and "stove" in a
world file name the same category (``oven``) on both sides. These are words, like a
detector's prompt list; they say nothing about which objects stand in which rooms (that
knowledge comes from the language model, never from the world generator).
"""

from __future__ import annotations

import functools
import re

OBJECTS: tuple[str, ...] = (
    "armchair", "backpack", "bathtub", "bed", "bench", "bicycle", "book", "bookshelf", "bottle",
    "bowl", "box", "cabinet", "chair", "chest_of_drawers", "clock", "clothes", "coffee_machine",
    "coffee_table", "computer", "counter", "cup", "curtain", "cushion", "desk", "dishwasher",
    "door", "dryer", "fan", "fireplace", "gym_equipment", "kettle", "keyboard", "lamp",
    "laptop", "microwave", "mirror", "nightstand", "oven", "person", "piano", "picture",
    "plant", "printer", "radiator", "refrigerator", "rug", "seating", "shelf", "shoe",
    "shower", "sink", "sofa", "stool", "suitcase", "table", "toaster", "toilet", "towel",
    "trash_can", "tv_monitor", "tv_stand", "umbrella", "vase", "vending_machine",
    "wardrobe", "washing_machine", "whiteboard", "window", "workbench",
)

# The largest side, in metres, of the small things a search must come close to see: what
# anyone knows of a cup or a book, not what a world holds. Furniture is left out (no goal
# of that size needs a nearer look than the default).
TYPICAL_SIZE: dict[str, float] = {
    "backpack": 0.45, "book": 0.24, "bottle": 0.28, "bowl": 0.18, "box": 0.4, "clock": 0.3,
    "coffee_machine": 0.35, "computer": 0.45, "cup": 0.1, "cushion": 0.45, "fan": 0.5,
    "kettle": 0.25, "keyboard": 0.45, "lamp": 0.5, "laptop": 0.35, "microwave": 0.5,
    "printer": 0.45, "shoe": 0.3, "toaster": 0.3, "towel": 0.5, "trash_can": 0.4,
    "vase": 0.3,
}

# Furniture with a top that small things are put on: where a search for a cup looks first.
SUPPORTS: frozenset[str] = frozenset({
    "bookshelf", "cabinet", "chest_of_drawers", "coffee_table", "counter", "desk",
    "nightstand", "shelf", "table", "tv_stand", "workbench",
})

SYNONYMS: dict[str, str] = {
    "couch": "sofa", "settee": "sofa", "loveseat": "sofa", "fridge": "refrigerator",
    "freezer": "refrigerator", "tv": "tv_monitor", "television": "tv_monitor",
    "monitor": "tv_monitor", "screen": "tv_monitor", "tv monitor": "tv_monitor",
    "display": "tv_monitor", "potted plant": "plant", "houseplant": "plant",
    "flower pot": "plant", "commode": "toilet", "wc": "toilet", "bin": "trash_can",
    "trash bin": "trash_can", "garbage can": "trash_can", "wastebasket": "trash_can",
    "dresser": "chest_of_drawers", "drawers": "chest_of_drawers", "cupboard": "cabinet",
    "mug": "cup", "glass": "cup", "notebook computer": "laptop", "painting": "picture",
    "photo": "picture", "poster": "picture", "frame": "picture", "bath": "bathtub",
    "tub": "bathtub", "washer": "washing_machine", "bookcase": "bookshelf",
    "stove": "oven", "cooker": "oven", "bedside table": "nightstand", "closet": "wardrobe",
    "dining table": "table", "desk chair": "chair", "office chair": "chair",
    "sofa chair": "armchair", "easy chair": "armchair", "recliner": "armchair",
    "microwave oven": "microwave", "coffee maker": "coffee_machine", "pillow": "cushion",
    "treadmill": "gym_equipment", "exercise bike": "gym_equipment",
    "worktop": "counter", "kitchen counter": "counter", "rack": "shelf",
    "shelving": "shelf", "basin": "sink", "washbasin": "sink", "shower stall": "shower",
    "sectional": "sofa", "chaise longue": "sofa", "hob": "oven", "cooktop": "oven",
    "range": "oven", "stovetop": "oven", "countertop": "counter", "kitchen island": "counter",
    "sideboard": "cabinet", "credenza": "cabinet", "armoire": "wardrobe",
    "night stand": "nightstand", "bedside cabinet": "nightstand", "chest": "chest_of_drawers",
    "drawer chest": "chest_of_drawers", "tea table": "coffee_table", "tv cabinet": "tv_stand",
    "tv unit": "tv_stand", "media console": "tv_stand", "carpet": "rug", "mat": "rug",
    "drapes": "curtain", "heater": "radiator", "ottoman": "stool", "footstool": "stool",
    "artwork": "picture", "wall art": "picture", "fridge freezer": "refrigerator",
    "laundry machine": "washing_machine", "tumble dryer": "dryer", "dustbin": "trash_can",
    "waste bin": "trash_can", "garbage bin": "trash_can", "plant pot": "plant",
    "book shelf": "bookshelf", "pc": "computer", "desktop computer": "computer",
}

HOME_ROOMS: tuple[str, ...] = ("living_room", "kitchen", "bedroom", "bathroom", "dining_room",
                               "office", "hallway", "laundry")
BUILDING_ROOMS: tuple[str, ...] = ("office", "classroom", "conference_room", "lab", "lounge",
                                   "pantry", "restroom", "storage", "corridor")
ROOM_PRESETS: dict[str, tuple[str, ...]] = {
    "home": HOME_ROOMS,
    "building": BUILDING_ROOMS,
    "any": tuple(dict.fromkeys(HOME_ROOMS + BUILDING_ROOMS)),
}
# A home's room and an office building's that serve alike, both ways: a goal "in the lounge"
# is met, in a home typed among home rooms, by its living room.
_EQUIVALENT_PAIRS = (("lounge", "living_room"), ("restroom", "bathroom"),
                     ("corridor", "hallway"), ("pantry", "kitchen"))
ROOM_EQUIVALENTS: dict[str, str] = dict(_EQUIVALENT_PAIRS) | {b: a for a, b in
                                                              _EQUIVALENT_PAIRS}
ROOM_SYNONYMS: dict[str, str] = {
    "lounge": "lounge", "sitting room": "living_room", "family room": "living_room",
    "den": "living_room", "study": "office", "washroom": "bathroom", "toilet room": "restroom",
    "wc": "restroom", "hall": "hallway", "entrance": "hallway", "laundry room": "laundry",
    "utility room": "laundry", "storage room": "storage", "store room": "storage",
    "meeting room": "conference_room", "laboratory": "lab", "break room": "pantry",
    "kitchenette": "pantry", "bath room": "bathroom", "bed room": "bedroom",
    "living": "living_room", "dining": "dining_room", "lobby": "hallway",
}
ROOM_PHRASES: dict[str, str] = {"laundry": "laundry room", "storage": "storage room"}

COLOURS: tuple[str, ...] = ("black", "white", "gray", "red", "orange", "yellow", "green",
                            "blue", "purple", "pink", "brown", "beige")
COLOUR_SYNONYMS: dict[str, str] = {"grey": "gray", "silver": "gray", "violet": "purple",
                                   "tan": "beige", "cream": "beige", "dark": "black"}
MATERIALS: dict[str, str] = {"wooden": "wood", "wood": "wood", "metal": "metal",
                             "metallic": "metal", "steel": "metal", "glass": "glass",
                             "fabric": "fabric", "leather": "leather", "plastic": "plastic",
                             "ceramic": "ceramic", "stone": "stone", "marble": "stone"}
RELATIONS: dict[str, str] = {"on": "on", "on top of": "on", "atop": "on", "near": "near",
                             "by": "near", "close to": "near", "next to": "next_to",
                             "beside": "next_to", "alongside": "next_to", "under": "under",
                             "below": "under", "beneath": "under", "underneath": "under",
                             "inside": "in", "in": "in", "within": "in"}


def phrase(name: str) -> str:
    """A snake_case name as words, for prompts and for the language model."""
    return ROOM_PHRASES.get(name, name.replace("_", " "))


# Pairs a real open-vocabulary detector mixes up; fusion merges instances across them and the
# simulated detector draws its confusions from them.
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


def normalize(word: str) -> str:
    """Case and separators folded: ``TV Monitor``, ``tv-monitor``, ``tv_monitor`` and
    ``TvMonitor`` are one."""
    word = re.sub(r"(?<=[a-z])(?=[A-Z])", "_", word.strip())
    return re.sub(r"[\s_-]+", "_", word.lower()).strip("_")


_SYNONYMS_SNAKE: dict[str, str] = {normalize(k): v for k, v in SYNONYMS.items()}
_ROOM_SYNONYMS_SNAKE: dict[str, str] = {normalize(k): v for k, v in ROOM_SYNONYMS.items()}
_ROOM_TYPES: frozenset[str] = frozenset(ROOM_PRESETS["any"] + ("unknown",))


def _singulars(snake: str) -> list[str]:
    """The word, then what it would be were it a plural (``bookcases``, ``benches``,
    ``shelves``, ``ladies``)."""
    out = [snake]
    if snake.endswith("ies"):
        out.append(snake[:-3] + "y")
    if snake.endswith("ves"):
        out += [snake[:-3] + "f", snake[:-3] + "fe"]
    if snake.endswith("es"):
        out.append(snake[:-2])
    if snake.endswith("s") and not snake.endswith("ss"):
        out.append(snake[:-1])
    return out


def _known(snake: str, objects: tuple[str, ...]) -> str | None:
    forms = _singulars(snake)
    forms += [f.replace("_", "") for f in forms if "_" in f]
    for form in forms:
        if form in objects:
            return form
    for form in forms:
        if form in _SYNONYMS_SNAKE:
            return _SYNONYMS_SNAKE[form]
    return None


@functools.lru_cache(maxsize=4096)
def canonical(word: str, objects: tuple[str, ...] = OBJECTS) -> str | None:
    """The vocabulary's name for ``word`` (an object name or a synonym, in the plural too, in
    any case or spacing), or None for a word the vocabulary does not know. A compound names
    its head noun, the last words, where the whole is unknown: ``double bed``, ``floor
    lamp`` and ``kitchen sink`` are a bed, a lamp and a sink."""
    parts = normalize(word).split("_")
    for i in range(len(parts)):
        found = _known("_".join(parts[i:]), objects)
        if found is not None:
            return found
    return None


@functools.lru_cache(maxsize=4096)
def category(word: str) -> str:
    """The category ``word`` names: the canonical name where the vocabulary knows the word,
    else the word itself, normalized (an open-vocabulary category, matched as written)."""
    return canonical(word) or normalize(word)


def colour(word: str) -> str | None:
    """The palette colour ``word`` names (``grey`` is gray), or None for a word outside it."""
    w = word.strip().lower()
    w = COLOUR_SYNONYMS.get(w, w)
    return w if w in COLOURS else None


def room_type(word: str) -> str:
    """The room type ``word`` names (``Living Room``, ``sitting room``, ``master bedroom``):
    a known type or room synonym, also as the last words of the name; else the word itself,
    normalized."""
    snake = normalize(word)
    parts = snake.split("_")
    for i in range(len(parts)):
        tail = "_".join(parts[i:])
        for form in (tail, tail.removesuffix("_room"), tail.replace("_", "")):
            if form in _ROOM_TYPES:
                return form
            if form in _ROOM_SYNONYMS_SNAKE:
                return _ROOM_SYNONYMS_SNAKE[form]
    return snake

