"""Episode making and scoring truth."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from sysnav.embodiments import get_embodiment
from sysnav.errors import FormatError
from sysnav.eval.episodes import (
    EpisodeMaker,
    goal_candidates,
    load_episodes,
    make_episodes_file,
)
from sysnav.eval.metrics import bootstrap_mean, paired_difference, spl, spt, wilson
from sysnav.sim.scoring import EpisodeScorer
from sysnav.sim.simulator import WorldScene
from sysnav.sim.truth import visible_from
from sysnav.sim.world import WorldObject
from sysnav.sim.world_io import save_world
from sysnav.types import Pose
from tests.conftest import cached_world
from tests.worlds import box_room, two_rooms_world


def _targets(world, text):
    for specs in goal_candidates(world).values():
        for s in specs:
            if s.text == text:
                return sorted(s.targets)
    return None


def test_constraint_goals_list_exactly_the_right_targets():
    w = two_rooms_world()
    assert _targets(w, "chair") == ["obj_0", "obj_1", "obj_2"]
    assert _targets(w, "chair, red") == ["obj_0", "obj_2"]
    assert _targets(w, "chair, blue") == ["obj_1"]
    assert _targets(w, "cup, on the table") == ["obj_4"]
    assert _targets(w, "cup, on the counter") == ["obj_6"]
    assert _targets(w, "microwave, near the refrigerator") == ["obj_8"]
    assert _targets(w, "tv_monitor, in the bedroom") == ["obj_10"]
    assert _targets(w, "tv_monitor, in the living room") == ["obj_11"]
    assert _targets(w, "chair, in the living room") == ["obj_0", "obj_1"]
    assert _targets(w, "microwave, black") is None


@pytest.mark.slow
def test_made_episodes_carry_correct_difficulty_and_targets(tmp_path):
    worlds = []
    for seed in (21, 22, 23):
        path = tmp_path / f"apt{seed}.json"
        save_world(cached_world("apartment", seed), path)
        worlds.append(path)
    out = tmp_path / "eps.json"
    eps = make_episodes_file(worlds, 30, 5, out)
    again = make_episodes_file(worlds, 30, 5, tmp_path / "eps2.json")
    assert [e.__dict__ for e in eps] == [e.__dict__ for e in again]
    assert {e.difficulty for e in eps} == {"easy", "medium", "hard"}
    assert {e.extra["goal_kind"] for e in eps} == {"plain", "attribute", "relation", "room"}
    body = get_embodiment("wheeled")
    loaded = load_episodes(out)
    assert [e.id for e in loaded] == [e.id for e in eps]
    for e in loaded:
        world = cached_world("apartment", int(e.world.removeprefix("apt").removesuffix(".json")))
        assert e.world_path(out.parent).exists()
        scene = WorldScene(world)
        objs = world.object_by_id()
        targets = [objs[t] for t in e.target_ids]
        assert sorted(e.target_ids) == _targets(world, e.goal)
        start_room = world.room_at(e.start[0], e.start[1])
        in_room = start_room in {t.room for t in targets}
        eye = np.array([[e.start[0], e.start[1], body.camera_height]])
        seen = any(visible_from(scene.caster, t, eye)[0] for t in targets)
        if e.difficulty == "hard":
            assert not in_room
        else:
            assert in_room
            assert seen == (e.difficulty == "easy")
        assert e.time_limit_s == (180.0 if e.difficulty == "easy" else 240.0)
        scorer = EpisodeScorer(scene, body, e.target_ids)
        assert math.isfinite(scorer.shortest_path(Pose(*e.start[:2], 0.0, e.start[2])))


def test_success_needs_distance_and_visibility():
    w = two_rooms_world()
    scene = WorldScene(w)
    body = get_embodiment("wheeled")
    scorer = EpisodeScorer(scene, body, ["obj_10"])
    tv = w.object_by_id()["obj_10"]
    near_in_view = Pose(tv.center[0], tv.center[1] + 0.9, 0.0, 0.0)
    assert scorer.check(near_in_view).success
    too_far = Pose(tv.center[0] - 2.0, tv.center[1] + 2.0, 0.0, 0.0)
    assert not scorer.check(too_far).success
    behind_wall = Pose(4.5, 1.0, 0.0, 0.0)
    s = EpisodeScorer(scene, body, ["obj_1"]).check(Pose(5.5, 1.0, 0.0, 0.0))
    assert not s.success and s.distance < 1.8
    assert EpisodeScorer(scene, body, ["obj_1"]).check(behind_wall).success
    start = Pose(1.5, 2.5, 0.0, 0.0)
    sp = scorer.shortest_path(start)
    assert math.isfinite(sp) and sp > np.hypot(9.5 - 1.5, 1.0 - 2.5) - 1.0 - 0.6
    with pytest.raises(ValueError):
        EpisodeScorer(scene, body, ["obj_99"])


def test_spl_and_spt():
    assert spl(True, 5.0, 10.0) == 0.5
    assert spl(True, 5.0, 4.0) == 1.0
    assert spl(False, 5.0, 5.0) == 0.0
    assert spt(True, 60.0, 240.0) == 0.75
    assert spt(False, 60.0, 240.0) == 0.0
    assert spt(True, 300.0, 240.0) == 0.0


def test_intervals_cover_what_fifty_episodes_can_and_cannot_tell_apart():
    # Wilson's interval: 45 of 50 and 42 of 50 overlap, and a perfect row is not certain.
    lo, hi = wilson(45, 50)
    assert lo == pytest.approx(0.7864, abs=1e-4) and hi == pytest.approx(0.9565, abs=1e-4)
    assert wilson(42, 50)[1] > lo and wilson(50, 50) == (pytest.approx(0.9286, abs=1e-4), 1.0)
    assert wilson(0, 0) is None
    # The bootstrap of a mean: drawn from a fixed seed, so a summary is reproducible, and
    # wider for fewer episodes.
    rng = np.random.default_rng(3)
    spls = np.where(rng.random(50) < 0.9, rng.random(50), 0.0)
    ci = bootstrap_mean(spls)
    assert ci == bootstrap_mean(spls) and ci[0] < spls.mean() < ci[1]
    assert bootstrap_mean(spls[:1]) is None, "one episode: no interval to speak of"
    few = bootstrap_mean(spls[:10])
    assert few[1] - few[0] > ci[1] - ci[0]
    # Paired: one agent a constant 0.05 SPL better everywhere is surely better, whatever
    # the spread of the episodes themselves; equal agents differ by exactly nothing.
    a = [{"success": True, "spl": float(x) + 0.05} for x in spls]
    b = [{"success": True, "spl": float(x)} for x in spls]
    d = paired_difference(a, b)
    assert d["SPL"] == pytest.approx(0.05) and d["SPL_ci95"][0] == pytest.approx(0.05)
    assert paired_difference(b, b)["SPL_ci95"] == (0.0, 0.0)
    assert paired_difference([], [])["SPL"] is None
    with pytest.raises(ValueError):
        paired_difference(a, b[:-1])


def test_episode_file_errors(tmp_path):
    f = tmp_path / "e.json"
    f.write_text(json.dumps({"format": "sysnav-episodes/1", "episodes": [
        {"id": "a", "world": "w.json", "start": [0, 0], "goal": "chair"}]}))
    with pytest.raises(FormatError, match=r"\$\.episodes\[0\]\.start: expected a list of 3"):
        load_episodes(f)
    f.write_text(json.dumps({"format": "sysnav-episodes/0", "episodes": []}))
    with pytest.raises(FormatError, match="unsupported format version"):
        load_episodes(f)


@pytest.mark.slow
def test_cli_episodes_make(tmp_path):
    w = tmp_path / "w.json"
    save_world(cached_world("apartment", 21), w)
    run = lambda *a: subprocess.run([sys.executable, "-m", "sysnav.cli.main", *a],  # noqa: E731
                                    capture_output=True, text=True, timeout=300)
    res = run("episodes", "make", "--world", str(w), "--n", "6", "--seed", "2", "--out",
              str(tmp_path / "e.json"))
    assert res.returncode == 0, res.stderr
    assert len(load_episodes(tmp_path / "e.json")) == 6
    res = run("episodes", "make", "--world", str(tmp_path / "nope.json"), "--n", "6", "--out",
              str(tmp_path / "e.json"))
    assert res.returncode == 2 and "no such file" in res.stderr
    res = run("episodes", "make", "--world", str(w), "--n", "6", "--difficulty", "brutal",
              "--out", str(tmp_path / "e.json"))
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1


def test_maker_difficulty_subset():
    world = cached_world("apartment", 24)
    eps = EpisodeMaker("wheeled").make([("w.json", world)], 8, 1, difficulties=("hard",))
    assert {e.difficulty for e in eps} == {"hard"}


def test_a_failed_episode_is_put_down_to_the_first_thing_that_went_wrong():
    from sysnav.sim.scoring import BeliefObject, failure_kind
    from sysnav.sim.world import WorldObject

    cup = WorldObject("obj_1", "cup", (2.0, 2.0, 0.8), (0.1, 0.1, 0.1), 0.0, "red", {}, "r")
    objs = {"obj_1": cup}
    near = BeliefObject("cup", (2.2, 2.1, 0.8), False)
    far = BeliefObject("cup", (5.0, 5.0, 0.8), False)

    def kind(reported, believed, stop="time_limit", targets=("obj_1",)):
        return failure_kind(objs, list(targets), "cup", reported, believed, stop)

    assert kind({}, [], targets=()) == "no_target"
    assert kind({"obj_1": {"bottle"}}, [near]) == "never_seen", "reported, but not as a cup"
    assert kind({"obj_1": {"cup"}}, [far]) == "seen_not_confirmed"
    assert kind({"obj_1": {"cup"}}, [BeliefObject("cup", near.center, True)]) == "rejected"
    assert kind({"obj_1": {"cup"}}, [near], "gave_up") == "not_reached"
    assert kind({"obj_1": {"cup"}}, [near], "wrong_object") == "wrong_object"
    assert kind({}, [], "error") == "error"


def test_the_maker_draws_no_goal_that_no_pose_can_succeed_at():
    """Constraints episode 0049: a book lying on top of a 1.96 m bookshelf is in view from
    no pose within 1 m of it (to a camera 1.05 m up, the shelf's front edge hides it), so no
    agent could succeed; the maker drew it all the same. A book on a table is drawn."""
    shelf = WorldObject("obj_0", "bookshelf", (1.0, 3.6, 0.98), (0.8, 0.34, 1.96), 0.0,
                        "brown", {}, "room_0")
    top = WorldObject("obj_1", "book", (1.0, 3.65, 1.975), (0.18, 0.26, 0.03), 0.0, "red",
                      {}, "room_0", {"support": "obj_0"})
    table = WorldObject("obj_2", "table", (4.0, 2.0, 0.375), (1.2, 0.8, 0.75), 0.0, "brown",
                        {}, "room_0")
    low = WorldObject("obj_3", "book", (4.0, 2.0, 0.765), (0.18, 0.26, 0.03), 0.0, "red",
                      {}, "room_0", {"support": "obj_2"})
    maker = EpisodeMaker("wheeled")
    with pytest.raises(RuntimeError, match="could only draw 0 of 1"):
        maker.make([("w.json", box_room(objects=[shelf, top]))], 1, 0, difficulties=("medium",),
                   categories=("book",))
    ep, = maker.make([("v.json", box_room(objects=[shelf, table, low]))], 1, 0,
                     difficulties=("easy",), categories=("book",))
    assert ep.target_ids == ["obj_3"]


def test_the_maker_starts_no_episode_behind_a_gap_the_robot_cannot_drive_through():
    """Constraints episode 0025 (suite version 1): the start lay in a pocket behind a
    wardrobe whose one way out was 0.62 m wide, which a 0.6 m robot fits only touching both
    sides; it turned on the spot for 240 s. A plant behind a 0.62 m gap gives no episode,
    behind a 0.80 m gap it does."""
    from sysnav.sim.world import WorldObject as Obj

    def world(gap: float):
        wardrobe = Obj("obj_0", "wardrobe", (2.3, (3.94 - gap) / 2, 1.0),
                       (0.6, 3.94 - gap, 2.0), 0.0, "beige", {}, "room_0")
        plant = Obj("obj_1", "plant", (1.0, 2.0, 0.5), (0.4, 0.4, 1.0), 0.0, "green", {},
                    "room_0")
        return box_room(objects=[wardrobe, plant])

    maker = EpisodeMaker("wheeled")
    with pytest.raises(RuntimeError, match="could only draw 0 of 1"):
        maker.make([("w.json", world(0.62))], 1, 0, difficulties=("medium",))
    ep, = maker.make([("v.json", world(0.80))], 1, 0, difficulties=("medium",))
    assert ep.target_ids == ["obj_1"] and ep.start[0] > 2.6
