"""Goal parsing, with and without the embedding model."""

from __future__ import annotations

import pytest

from sysnav.reasoning.goal import GoalError, GoalParser
from sysnav.types import Constraint


@pytest.fixture(scope="module")
def parser(encoder):
    return GoalParser(encoder)


@pytest.mark.parametrize("text, category, constraints", [
    ("refrigerator", "refrigerator", []),
    ("chair, red", "chair", [Constraint("attribute", "red", "color")]),
    ("tv_monitor, in the lounge", "tv_monitor", [Constraint("room", "lounge")]),
    ("microwave, near the refrigerator", "microwave",
     [Constraint("relation", "refrigerator", "near")]),
    ("cup, on the table", "cup", [Constraint("relation", "table", "on")]),
    ("the red chair near the window", "chair",
     [Constraint("attribute", "red", "color"), Constraint("relation", "window", "near")]),
    ("Find the couch.", "sofa", []),
    ("fridge", "refrigerator", []),
    ("television, in the bedroom", "tv_monitor", [Constraint("room", "bedroom")]),
    ("a wooden table in the kitchen", "table",
     [Constraint("attribute", "wood", "material"), Constraint("room", "kitchen")]),
    ("bed, next to the nightstand", "bed", [Constraint("relation", "nightstand", "next_to")]),
    ("chest of drawers, white", "chest_of_drawers", [Constraint("attribute", "white", "color")]),
    ("laptop on the desk", "laptop", [Constraint("relation", "desk", "on")]),
    ("grey sofa", "sofa", [Constraint("attribute", "gray", "color")]),
    ("chairs", "chair", []),
])
def test_goal_forms(parser, text, category, constraints):
    goal = parser.parse(text)
    assert goal.category == category
    assert goal.constraints == constraints
    assert goal.text == text


def test_open_vocabulary(parser):
    assert parser.parse("umbrella").category == "umbrella"
    assert parser.parse("skateboard").category == "skateboard"
    assert parser.parse("aquarium").category == "aquarium"
    assert parser.parse("fish_tank").category == "fish_tank"
    assert parser.parse("bookcases").category == "bookshelf"
    assert parser.parse("potted plant").category == "plant"
    assert parser.parse("tv, in the sitting room").constraints == [Constraint("room",
                                                                              "living_room")]


@pytest.mark.parametrize("text", ["", "   ", "123 456", "xkcd qwzt", ",,,", "chair, sparkly"])
def test_bad_goals_are_refused_with_one_line(parser, text):
    with pytest.raises(GoalError) as exc:
        parser.parse(text)
    assert "\n" not in str(exc.value) and "goal" in str(exc.value)


def test_the_users_own_word_is_kept_beside_the_category(parser):
    stove = parser.parse("the stove, in the kitchen")
    assert (stove.category, stove.word) == ("oven", "stove")
    assert parser.parse("Kitchen counter").names == ("counter", "kitchen_counter")
    assert parser.parse("red chair").names == ("chair",)


def test_parser_without_a_model_still_reads_the_paper_form():
    p = GoalParser(None)
    assert p.parse("chair, red").constraints == [Constraint("attribute", "red", "color")]
    assert p.parse("couch").category == "sofa"
    assert p.parse("cup, on the table").constraints[0].value == "table"
