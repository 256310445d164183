"""Object categories (sizes, colours, materials) and room-type furnishing rules.

Sizes are (width along the wall it backs onto, depth, height) ranges in metres. Placement modes:
``wall`` (back against a wall), ``hung`` (on a wall, above the floor), ``free`` (anywhere with
clearance), ``corner`` (a wall object pushed into a corner), and ``on`` (stands on a support).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

Range = tuple[float, float]


@dataclass(frozen=True)
class Category:
    name: str
    width: Range
    depth: Range
    height: Range
    colours: tuple[str, ...]
    materials: tuple[str, ...] = ("wood",)
    mode: str = "wall"
    hung_bottom: Range = (0.0, 0.0)


def _c(name: str, w: Range, d: Range, h: Range, colours: str, materials: str = "wood",
       mode: str = "wall", hung: Range = (0.0, 0.0)) -> Category:
    return Category(name, w, d, h, tuple(colours.split()), tuple(materials.split()), mode, hung)


WOODS = "brown beige white black"
FABRIC = "gray blue beige brown red green black white"
CATEGORIES: dict[str, Category] = {c.name: c for c in [
    _c("bed", (1.4, 1.8), (1.95, 2.1), (0.5, 0.6), "white gray beige blue brown", "wood fabric"),
    _c("nightstand", (0.4, 0.5), (0.35, 0.45), (0.5, 0.6), WOODS),
    _c("wardrobe", (1.0, 1.8), (0.55, 0.65), (1.9, 2.1), WOODS),
    _c("chest_of_drawers", (0.8, 1.2), (0.45, 0.55), (0.8, 1.0), WOODS),
    _c("sofa", (1.8, 2.4), (0.85, 0.95), (0.8, 0.9), FABRIC, "fabric leather"),
    _c("armchair", (0.8, 0.9), (0.8, 0.9), (0.85, 0.95), FABRIC, "fabric leather"),
    _c("coffee_table", (1.0, 1.2), (0.5, 0.6), (0.4, 0.45), "brown black white beige",
       "wood glass", "free"),
    _c("tv_stand", (1.2, 1.8), (0.4, 0.5), (0.5, 0.6), "black brown white"),
    _c("tv_monitor", (0.9, 1.4), (0.08, 0.12), (0.55, 0.8), "black gray", "plastic", "on",
       (1.0, 1.3)),
    _c("table", (1.2, 1.8), (0.8, 1.0), (0.74, 0.76), "brown white black beige", "wood glass",
       "free"),
    _c("chair", (0.45, 0.5), (0.45, 0.5), (0.85, 0.95), "red blue green black white brown gray "
       "yellow orange", "wood plastic fabric", "free"),
    _c("desk", (1.2, 1.6), (0.6, 0.75), (0.72, 0.76), "brown white black gray", "wood metal"),
    _c("bookshelf", (0.8, 1.2), (0.3, 0.4), (1.8, 2.0), WOODS),
    _c("cabinet", (0.6, 1.2), (0.4, 0.6), (0.8, 1.0), "white brown gray beige black",
       "wood metal"),
    _c("counter", (1.8, 3.0), (0.6, 0.65), (0.88, 0.92), "white gray beige black",
       "stone wood"),
    _c("sink", (0.6, 0.8), (0.5, 0.55), (0.85, 0.9), "white gray", "ceramic metal"),
    _c("refrigerator", (0.7, 0.9), (0.7, 0.75), (1.7, 1.9), "white gray black", "metal"),
    _c("oven", (0.6, 0.6), (0.6, 0.6), (0.88, 0.92), "black white gray", "metal"),
    _c("dishwasher", (0.6, 0.6), (0.6, 0.6), (0.84, 0.86), "white gray", "metal"),
    _c("microwave", (0.45, 0.55), (0.35, 0.4), (0.28, 0.32), "black white gray", "metal", "on"),
    _c("kettle", (0.18, 0.22), (0.15, 0.18), (0.22, 0.26), "white black red gray", "metal",
       "on"),
    _c("toaster", (0.28, 0.32), (0.18, 0.22), (0.18, 0.22), "white black red gray", "metal",
       "on"),
    _c("coffee_machine", (0.28, 0.35), (0.3, 0.38), (0.35, 0.42), "black gray red", "metal",
       "on"),
    _c("toilet", (0.38, 0.42), (0.65, 0.72), (0.75, 0.8), "white", "ceramic"),
    _c("bathtub", (1.5, 1.7), (0.7, 0.8), (0.55, 0.6), "white", "ceramic"),
    _c("shower", (0.85, 0.95), (0.85, 0.95), (2.0, 2.05), "white gray", "glass", "corner"),
    _c("towel", (0.5, 0.7), (0.04, 0.05), (0.7, 0.9), "white blue pink yellow gray green",
       "fabric", "hung", (0.8, 0.9)),
    _c("mirror", (0.5, 0.8), (0.03, 0.04), (0.7, 0.9), "white gray", "glass", "hung",
       (1.1, 1.3)),
    _c("picture", (0.5, 1.2), (0.03, 0.04), (0.4, 0.9), "blue red green yellow black white "
       "orange purple", "wood", "hung", (1.25, 1.5)),
    _c("whiteboard", (1.5, 2.4), (0.03, 0.04), (1.0, 1.2), "white", "plastic", "hung",
       (0.9, 1.0)),
    _c("plant", (0.3, 0.5), (0.3, 0.5), (0.5, 1.4), "green", "plastic", "corner"),
    _c("lamp", (0.3, 0.35), (0.3, 0.35), (1.4, 1.6), "white black beige gray", "metal",
       "corner"),
    _c("cushion", (0.38, 0.45), (0.38, 0.45), (0.12, 0.15), "red blue yellow gray white green "
       "orange purple pink", "fabric", "on"),
    _c("clothes", (0.4, 0.6), (0.3, 0.5), (0.05, 0.15), "blue black white red gray green",
       "fabric", "on"),
    _c("fireplace", (1.2, 1.6), (0.4, 0.5), (1.0, 1.2), "white gray black brown", "stone"),
    _c("gym_equipment", (0.75, 0.85), (1.7, 1.9), (1.3, 1.45), "black gray", "metal"),
    _c("seating", (1.2, 1.8), (0.4, 0.5), (0.45, 0.5), "brown black gray blue", "wood fabric"),
    _c("stool", (0.35, 0.4), (0.35, 0.4), (0.45, 0.7), "black brown white red", "wood metal",
       "free"),
    _c("washing_machine", (0.6, 0.6), (0.6, 0.6), (0.84, 0.86), "white gray", "metal"),
    _c("dryer", (0.6, 0.6), (0.6, 0.6), (0.84, 0.86), "white gray", "metal"),
    _c("trash_can", (0.3, 0.4), (0.3, 0.4), (0.4, 0.7), "gray black white blue green",
       "plastic metal", "corner"),
    _c("cup", (0.08, 0.09), (0.08, 0.09), (0.09, 0.11), "white red blue yellow black green",
       "ceramic", "on"),
    _c("bottle", (0.07, 0.08), (0.07, 0.08), (0.25, 0.3), "green blue white", "glass plastic",
       "on"),
    _c("book", (0.15, 0.25), (0.2, 0.3), (0.03, 0.05), "red blue green yellow black white",
       "paper", "on"),
    _c("laptop", (0.32, 0.36), (0.22, 0.25), (0.02, 0.03), "gray black white", "metal", "on"),
    _c("vase", (0.12, 0.2), (0.12, 0.2), (0.25, 0.4), "white blue green red", "ceramic glass",
       "on"),
    _c("bowl", (0.15, 0.2), (0.15, 0.2), (0.06, 0.08), "white red blue green", "ceramic", "on"),
    _c("keyboard", (0.42, 0.46), (0.13, 0.15), (0.02, 0.03), "black white gray", "plastic",
       "on"),
    _c("printer", (0.45, 0.55), (0.4, 0.5), (0.3, 0.4), "white gray black", "plastic", "on"),
    _c("shelf", (1.0, 2.0), (0.4, 0.6), (1.8, 2.0), "gray white black", "metal"),
    _c("workbench", (1.8, 2.4), (0.7, 0.9), (0.88, 0.92), "gray white", "metal"),
    _c("vending_machine", (0.85, 0.95), (0.75, 0.85), (1.75, 1.85), "red blue black", "metal"),
    _c("box", (0.35, 0.6), (0.35, 0.6), (0.3, 0.5), "brown", "cardboard", "free"),
]}

HM3D_CATEGORIES = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")
MP3D_CATEGORIES = ("chair", "table", "picture", "cabinet", "cushion", "sofa", "bed",
                   "chest_of_drawers", "plant", "sink", "toilet", "stool", "towel", "tv_monitor",
                   "shower", "bathtub", "counter", "fireplace", "gym_equipment", "seating",
                   "clothes")


@dataclass(frozen=True)
class Rule:
    """``count`` copies of ``category`` with probability ``p``.

    ``group`` is ``dining`` (a free table with chairs around it), ``desk`` (a chair in front of
    it) or empty; ``on`` lists support categories for stacked objects; ``hung`` places a
    normally stacked category on a wall instead.
    """

    category: str
    p: float = 1.0
    count: tuple[int, int] = (1, 1)
    group: str = ""
    on: tuple[str, ...] = ()
    chairs: tuple[int, int] = (0, 0)
    scale: float = 1.0
    hung: bool = False


def _r(category: str, p: float = 1.0, count: tuple[int, int] = (1, 1), **kw) -> Rule:
    if "on" in kw and isinstance(kw["on"], str):
        kw["on"] = tuple(kw["on"].split())
    return Rule(category, p, count, **kw)


ROOM_RULES: dict[str, list[Rule]] = {
    "living_room": [
        _r("sofa", 1.0, (1, 2)), _r("tv_stand", 0.85), _r("fireplace", 0.2),
        _r("bookshelf", 0.4), _r("coffee_table", 0.8), _r("armchair", 0.6, (1, 2)),
        _r("gym_equipment", 0.1), _r("plant", 0.8, (1, 2)), _r("lamp", 0.5),
        _r("picture", 0.8, (1, 3)), _r("tv_monitor", 0.95, on="tv_stand"),
        _r("cushion", 0.8, (1, 3), on="sofa armchair"), _r("vase", 0.4, on="coffee_table"),
        _r("book", 0.4, (1, 2), on="coffee_table bookshelf"),
        _r("cup", 0.4, on="coffee_table"),
    ],
    "kitchen": [
        _r("counter", 1.0, (1, 2)), _r("refrigerator", 0.95), _r("sink", 0.9), _r("oven", 0.8),
        _r("dishwasher", 0.4), _r("cabinet", 0.5), _r("table", 0.4, group="dining",
                                                      chairs=(2, 4)),
        _r("stool", 0.3, (1, 2)), _r("trash_can", 0.6), _r("plant", 0.2),
        _r("microwave", 0.85, on="counter"), _r("kettle", 0.5, on="counter"),
        _r("toaster", 0.3, on="counter"), _r("coffee_machine", 0.3, on="counter"),
        _r("bowl", 0.5, on="counter table"), _r("cup", 0.6, (1, 2), on="counter table"),
        _r("bottle", 0.4, on="counter table"),
    ],
    "dining_room": [
        _r("table", 1.0, group="dining", chairs=(4, 6)), _r("cabinet", 0.5),
        _r("plant", 0.5), _r("picture", 0.7, (1, 2)), _r("lamp", 0.2),
        _r("vase", 0.5, on="table"), _r("cup", 0.5, (1, 3), on="table"),
        _r("bowl", 0.4, on="table"), _r("bottle", 0.3, on="table"),
    ],
    "bedroom": [
        _r("bed", 1.0), _r("wardrobe", 0.7), _r("nightstand", 0.9, (1, 2)),
        _r("chest_of_drawers", 0.5), _r("desk", 0.3, group="desk"), _r("tv_stand", 0.15),
        _r("armchair", 0.15), _r("plant", 0.4), _r("picture", 0.6, (1, 2)), _r("mirror", 0.3),
        _r("lamp", 0.7, on="nightstand"), _r("clothes", 0.3, on="bed chair"),
        _r("cushion", 0.5, (1, 2), on="bed"), _r("book", 0.4, on="nightstand desk"),
        _r("tv_monitor", 0.9, on="tv_stand"), _r("laptop", 0.5, on="desk"),
    ],
    "bathroom": [
        _r("toilet", 1.0), _r("sink", 1.0), _r("bathtub", 0.5), _r("shower", 0.5),
        _r("cabinet", 0.3), _r("trash_can", 0.5), _r("towel", 0.9, (1, 2)),
        _r("mirror", 0.8), _r("plant", 0.15),
    ],
    "office": [
        _r("desk", 1.0, group="desk"), _r("bookshelf", 0.7), _r("cabinet", 0.5),
        _r("gym_equipment", 0.15), _r("plant", 0.5), _r("trash_can", 0.5), _r("lamp", 0.4),
        _r("picture", 0.5), _r("tv_monitor", 0.8, on="desk"), _r("laptop", 0.5, on="desk"),
        _r("keyboard", 0.5, on="desk"), _r("printer", 0.3, on="cabinet"),
        _r("book", 0.5, (1, 2), on="desk bookshelf"), _r("cup", 0.4, on="desk"),
    ],
    "hallway": [
        _r("chest_of_drawers", 0.3), _r("cabinet", 0.3), _r("seating", 0.3), _r("plant", 0.4),
        _r("picture", 0.7, (1, 2)), _r("mirror", 0.3), _r("vase", 0.3, on="chest_of_drawers"),
    ],
    "laundry": [
        _r("washing_machine", 1.0), _r("dryer", 0.7), _r("sink", 0.4), _r("cabinet", 0.5),
        _r("trash_can", 0.3), _r("clothes", 0.5, on="washing_machine dryer"),
        _r("towel", 0.4),
    ],
    "classroom": [
        _r("whiteboard", 1.0), _r("desk", 1.0, group="desk"),
        _r("desk", 1.0, (4, 12), group="free_desk"), _r("cabinet", 0.4), _r("plant", 0.4),
        _r("trash_can", 0.6), _r("tv_monitor", 0.3, hung=True), _r("book", 0.5, (1, 3), on="desk"),
        _r("laptop", 0.4, on="desk"),
    ],
    "lounge": [
        _r("sofa", 1.0, (1, 2)), _r("armchair", 0.8, (1, 3)), _r("coffee_table", 1.0),
        _r("tv_stand", 0.5), _r("vending_machine", 0.4), _r("seating", 0.3),
        _r("plant", 0.8, (1, 2)), _r("picture", 0.6, (1, 2)), _r("lamp", 0.3),
        _r("tv_monitor", 0.9, on="tv_stand"), _r("cushion", 0.6, (1, 3), on="sofa armchair"),
        _r("cup", 0.4, on="coffee_table"), _r("book", 0.3, on="coffee_table"),
    ],
    "pantry": [
        _r("counter", 1.0), _r("refrigerator", 0.9), _r("sink", 0.8),
        _r("vending_machine", 0.3), _r("table", 0.6, group="dining", chairs=(2, 4)),
        _r("trash_can", 0.8), _r("microwave", 0.9, on="counter"),
        _r("coffee_machine", 0.6, on="counter"), _r("kettle", 0.4, on="counter"),
        _r("cup", 0.6, (1, 3), on="counter table"), _r("bottle", 0.3, on="counter table"),
    ],
    "restroom": [
        _r("toilet", 1.0, (1, 3)), _r("sink", 1.0, (1, 2)), _r("mirror", 0.9),
        _r("trash_can", 0.8), _r("towel", 0.3),
    ],
    "storage": [
        _r("shelf", 1.0, (1, 4)), _r("cabinet", 0.6, (1, 2)), _r("box", 0.9, (2, 6)),
        _r("box", 0.3, (1, 2), on="shelf cabinet"),
    ],
    "conference_room": [
        _r("table", 1.0, group="dining", chairs=(6, 10), scale=1.8), _r("tv_stand", 0.4),
        _r("whiteboard", 0.7), _r("plant", 0.5), _r("picture", 0.4),
        _r("tv_monitor", 0.9, on="tv_stand"), _r("tv_monitor", 0.4, hung=True),
        _r("cup", 0.5, (1, 4), on="table"), _r("laptop", 0.5, (1, 2), on="table"),
        _r("bottle", 0.4, (1, 2), on="table"),
    ],
    "lab": [
        _r("workbench", 1.0, (1, 3)), _r("shelf", 0.7), _r("cabinet", 0.6), _r("sink", 0.5),
        _r("stool", 0.8, (1, 3)), _r("trash_can", 0.5), _r("whiteboard", 0.3),
        _r("tv_monitor", 0.7, on="workbench"), _r("laptop", 0.5, on="workbench"),
        _r("bottle", 0.5, (1, 3), on="workbench shelf"),
    ],
    "corridor": [
        _r("seating", 0.3, (1, 2)), _r("plant", 0.5, (1, 2)), _r("picture", 0.6, (1, 3)),
        _r("trash_can", 0.4), _r("vending_machine", 0.15),
    ],
}

# Offices in a corridor building are workplaces, not a study in a flat.
BUILDING_RULES: dict[str, list[Rule]] = {
    "office": [
        _r("desk", 1.0, (1, 3), group="desk"), _r("cabinet", 0.6), _r("bookshelf", 0.5),
        _r("plant", 0.5), _r("trash_can", 0.6), _r("whiteboard", 0.3), _r("picture", 0.3),
        _r("tv_monitor", 0.9, (1, 2), on="desk"), _r("keyboard", 0.6, on="desk"),
        _r("laptop", 0.4, on="desk"), _r("cup", 0.4, on="desk"), _r("printer", 0.3, on="cabinet"),
    ],
}


# Real homes' pieces (furniture makers' common sizes): double beds, wide wardrobes, long
# kitchen runs, large sofas and tables; the other categories keep their sizes.
REALISTIC_SIZES: dict[str, tuple[Range, Range]] = {
    "bed": ((1.6, 1.8), (2.0, 2.1)), "wardrobe": ((1.6, 2.4), (0.58, 0.65)),
    "counter": ((2.4, 3.6), (0.6, 0.65)), "sofa": ((2.0, 2.8), (0.9, 1.0)),
    "table": ((1.4, 2.0), (0.85, 1.0)), "chest_of_drawers": ((1.0, 1.4), (0.45, 0.55)),
    "tv_stand": ((1.6, 2.2), (0.4, 0.5)), "bookshelf": ((0.8, 1.6), (0.3, 0.4)),
    "desk": ((1.4, 1.8), (0.7, 0.8)), "cabinet": ((0.8, 1.6), (0.4, 0.6)),
}
REALISTIC_CATEGORIES: dict[str, Category] = {
    name: replace(cat, width=REALISTIC_SIZES[name][0], depth=REALISTIC_SIZES[name][1])
    if name in REALISTIC_SIZES else cat for name, cat in CATEGORIES.items()}

# A furnished home as lived in: every bedroom has its bed, wardrobes and nightstands, the
# living room its sofa, chairs and dining set, the kitchen its runs and appliances.
REALISTIC_RULES: dict[str, list[Rule]] = {
    "living_room": [
        _r("sofa", 1.0), _r("tv_stand", 0.95), _r("bookshelf", 0.7, (1, 2)),
        _r("cabinet", 0.5), _r("coffee_table", 1.0), _r("armchair", 0.8, (1, 2)),
        _r("table", 0.7, group="dining", chairs=(4, 6)), _r("plant", 0.8, (1, 2)),
        _r("lamp", 0.6), _r("picture", 0.8, (1, 3)), _r("tv_monitor", 0.95, on="tv_stand"),
        _r("cushion", 0.8, (1, 3), on="sofa armchair"), _r("vase", 0.4, on="coffee_table"),
        _r("book", 0.5, (1, 2), on="coffee_table bookshelf"),
        _r("cup", 0.4, on="coffee_table table"),
    ],
    "kitchen": [
        _r("counter", 1.0, (2, 2)), _r("refrigerator", 1.0), _r("sink", 0.9), _r("oven", 0.9),
        _r("dishwasher", 0.7), _r("cabinet", 0.6), _r("table", 0.4, group="dining",
                                                      chairs=(2, 4)),
        _r("trash_can", 0.7), _r("microwave", 0.9, on="counter"),
        _r("kettle", 0.6, on="counter"), _r("toaster", 0.3, on="counter"),
        _r("coffee_machine", 0.4, on="counter"), _r("bowl", 0.5, on="counter table"),
        _r("cup", 0.6, (1, 2), on="counter table"), _r("bottle", 0.5, on="counter table"),
    ],
    "bedroom": [
        _r("bed", 1.0), _r("wardrobe", 1.0, (1, 2)), _r("nightstand", 1.0, (2, 2)),
        _r("chest_of_drawers", 0.6), _r("desk", 0.35, group="desk"), _r("tv_stand", 0.15),
        _r("armchair", 0.2), _r("plant", 0.3), _r("picture", 0.6, (1, 2)), _r("mirror", 0.4),
        _r("lamp", 0.8, on="nightstand"), _r("clothes", 0.4, on="bed chair"),
        _r("cushion", 0.6, (1, 2), on="bed"), _r("book", 0.5, on="nightstand desk"),
        _r("tv_monitor", 0.9, on="tv_stand"), _r("laptop", 0.4, on="desk"),
    ],
    "bathroom": [
        _r("toilet", 1.0), _r("sink", 1.0), _r("bathtub", 0.6), _r("shower", 0.5),
        _r("cabinet", 0.5), _r("washing_machine", 0.2), _r("trash_can", 0.6),
        _r("towel", 0.9, (1, 2)), _r("mirror", 0.9),
    ],
    "office": [
        _r("desk", 1.0, group="desk"), _r("bookshelf", 1.0, (1, 2)), _r("cabinet", 0.6),
        _r("armchair", 0.3), _r("plant", 0.5), _r("trash_can", 0.5), _r("picture", 0.5),
        _r("tv_monitor", 0.7, on="desk"), _r("laptop", 0.6, on="desk"),
        _r("book", 0.7, (1, 3), on="desk bookshelf"), _r("cup", 0.4, on="desk"),
    ],
    "hallway": [
        _r("chest_of_drawers", 0.5), _r("cabinet", 0.6), _r("seating", 0.3),
        _r("plant", 0.3), _r("picture", 0.8, (1, 3)), _r("mirror", 0.5),
        _r("vase", 0.3, on="chest_of_drawers cabinet"),
    ],
    "laundry": [
        _r("washing_machine", 1.0), _r("dryer", 0.8), _r("sink", 0.5), _r("cabinet", 0.8),
        _r("trash_can", 0.3), _r("clothes", 0.6, on="washing_machine dryer"),
        _r("towel", 0.5),
    ],
}


def rules_for(room_type: str, kind: str, style: str = "procedural") -> list[Rule]:
    """The furnishing rules of a room type in an ``apartment`` or a ``building``, in the
    generator's ``procedural`` style or the ``realistic`` one."""
    if style == "realistic" and room_type in REALISTIC_RULES:
        return REALISTIC_RULES[room_type]
    if kind == "building" and room_type in BUILDING_RULES:
        return BUILDING_RULES[room_type]
    return ROOM_RULES.get(room_type, [])


def categories_for(style: str) -> dict[str, Category]:
    return REALISTIC_CATEGORIES if style == "realistic" else CATEGORIES
