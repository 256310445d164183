"""The agent's default open vocabulary: object names, synonyms, room types, colours, relations.

These are words, like a detector's prompt list; they say nothing about which objects stand in
which rooms (that knowledge comes from the language model, never from the world generator).
"""

from __future__ import annotations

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
ROOM_SYNONYMS: dict[str, str] = {
    "lounge": "lounge", "sitting room": "living_room", "family room": "living_room",
    "den": "living_room", "study": "office", "washroom": "bathroom", "toilet room": "restroom",
    "wc": "restroom", "hall": "hallway", "entrance": "hallway", "laundry room": "laundry",
    "utility room": "laundry", "storage room": "storage", "store room": "storage",
    "meeting room": "conference_room", "laboratory": "lab", "break room": "pantry",
    "kitchenette": "pantry", "bath room": "bathroom", "bed room": "bedroom",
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
