"""One config tree: a parameter set at the top reaches every module that uses it, the whole
tree round-trips through ``run.json``'s form, and a bad key or value is one clear line."""

from __future__ import annotations

import numpy as np
import pytest

from sysnav.agents.config import SysNavConfig
from sysnav.agents.registry import make_agent
from sysnav.embodiments import get_embodiment
from sysnav.errors import SysNavInputError
from sysnav.reasoning.embedding import shared_encoder
from sysnav.reasoning.goal import GoalParser
from sysnav.reasoning.prior import PriorReasoner
from sysnav.sim.sim_detector import SimDetector
from sysnav.sim.simulator import Simulator, WorldScene
from sysnav.types import Command, Pose
from tests.cli import run_cli
from tests.worlds import box_room


def _reach(d_cover: float) -> dict[str, float]:
    """Run the SysNav agent through its first panorama in an empty 14 x 10 m room (walls
    farther than any coverage radius tried) and measure how far each coverage reaches."""
    world = box_room(14.0, 10.0)
    scene = WorldScene(world)
    body = get_embodiment("wheeled")
    cfg = SysNavConfig().with_overrides([f"exploration.d_cover={d_cover}"])
    agent = make_agent("sysnav", body, SimDetector(world, scene.mesh, "ideal", seed=0),
                       PriorReasoner(shared_encoder(), rooms="home"), cfg, seed=0)
    sim = Simulator(scene, body, seed=0)
    here = np.array([7.0, 5.0])
    obs = sim.reset(Pose(here[0], here[1], 0.0, 0.0))
    agent.reset(GoalParser(shared_encoder()).parse("refrigerator"))
    for _ in range(12):
        agent.act(obs)
        obs = sim.step(Command())
    parts = agent.parts
    grid = parts.perception.map.grid

    def farthest(cells: np.ndarray) -> float:
        r, c = np.divmod(cells, grid.cols)
        return float(np.linalg.norm(grid.to_world(r, c) - here, axis=1).max())

    vps = list(parts.builder.graph.viewpoints.values())
    assert vps, "no viewpoint after the first panorama"
    return {"explorer": agent.mid.explorer.config.d_cover,
            "viewpoint": farthest(vps[0].coverage), "seen": farthest(agent.mid.seen)}


@pytest.mark.slow
def test_d_cover_set_at_the_top_reaches_the_explorer_the_viewpoints_and_the_coverage_mask():
    default, wide = _reach(3.0), _reach(4.5)
    assert default["explorer"] == 3.0 and wide["explorer"] == 4.5
    for key in ("viewpoint", "seen"):
        assert 2.8 < default[key] <= 3.05, (key, default)
        assert 4.3 < wide[key] <= 4.55, (key, wide)


def test_the_tree_round_trips_and_reports_what_differs_from_the_defaults():
    cfg = SysNavConfig().with_overrides(["exploration.d_cover=4.5",
                                         "room_policy.early_stop=false",
                                         "local_planner.curvatures=[-0.5, 0.0, 0.5]",
                                         "map.band_high=1.2"])
    again = SysNavConfig.from_dict(cfg.to_dict())
    assert again == cfg
    assert again.local_planner.curvatures == (-0.5, 0.0, 0.5)
    assert cfg.changes() == ["exploration.d_cover=4.5", "room_policy.early_stop=false",
                             "map.band_high=1.2", "local_planner.curvatures=[-0.5, 0.0, 0.5]"]
    assert SysNavConfig().changes() == []


@pytest.mark.parametrize("item, words", [
    ("exploration.d_cvr=4.5", "unknown key 'd_cvr'"),
    ("explore.d_cover=4.5", "unknown key 'explore'"),
    ("exploration=4.5", "is a section"),
    ("exploration.d_cover.x=1", "is a value"),
    ("exploration.d_cover=far", "expected a number"),
    ("agent.confirm_views=2.5", "expected a whole number"),
    ("room_policy.early_stop=1", "expected true or false"),
    ("d_cover", "expected KEY=VALUE"),
])
def test_a_bad_override_names_the_problem(item, words):
    with pytest.raises(SysNavInputError, match=words):
        SysNavConfig().with_overrides([item])


def test_an_unknown_key_on_the_command_line_exits_2_with_one_line(tmp_path):
    res = run_cli("eval", "--suite", "apartment-6", "--set", "exploration.d_cvr=4.5", "--out",
                  str(tmp_path / "o"))
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "d_cvr" in res.stderr, res.stderr
    assert not (tmp_path / "o").exists()


def test_a_hand_edited_run_json_with_a_bad_setting_exits_2_with_one_line(tmp_path):
    import json

    from sysnav.eval.assemble import EvalSettings

    run = {"format": "sysnav-eval-run/1", "source": "apartment-6", "limit": 1,
           "settings": dict(EvalSettings().to_dict(), seed="seven")}
    path = tmp_path / "run.json"
    path.write_text(json.dumps(run))
    res = run_cli("eval", "--rerun", str(path), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "seed" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    run["settings"] = dict(EvalSettings().to_dict(), early_stop=False)
    path.write_text(json.dumps(run))
    res = run_cli("eval", "--rerun", str(path), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "unknown key 'early_stop'" in res.stderr, res.stderr
    assert EvalSettings.from_dict(EvalSettings().to_dict()) == EvalSettings()
    # A run from before cameras were named saw the working image alone, and reruns so.
    before = EvalSettings().to_dict()
    del before["camera"]
    assert EvalSettings.from_dict(before).camera == "sim-1k"
    assert EvalSettings().camera == "theta-z1"
    run["settings"] = dict(EvalSettings().to_dict(), camera="gopro")
    path.write_text(json.dumps(run))
    res = run_cli("eval", "--rerun", str(path), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "unknown camera 'gopro'" in res.stderr, res.stderr


@pytest.mark.parametrize("vocabulary, items, lines", [
    ("home", [], True), ("building", [], False), ("any", [], False),
    ("home", ["scene.rooms.open_plan_lines=false", "scene.rooms.hallway_seeds=false"], False),
    ("building", ["scene.rooms.open_plan_lines=true", "scene.rooms.hallway_seeds=true"], True)])
def test_open_plan_lines_follow_the_room_vocabulary_unless_set(vocabulary, items, lines):
    """A home's kitchen open to its living room is segmented as two rooms; in a building the
    same lines would part corridors, so what is not set follows the vocabulary, and what the
    user sets is kept (the agent's scene-graph builder gets it)."""
    from dataclasses import replace

    from sysnav.eval.assemble import EvalSettings, assemble
    from sysnav.eval.episodes import demo_episode

    world, ep = demo_episode("wheeled")
    # As ``sysnav eval`` builds them: the defaults first, then the suite's vocabulary.
    settings = replace(EvalSettings(), room_vocabulary=vocabulary,
                       config=SysNavConfig().with_overrides(items))
    parts = assemble(WorldScene(world), ep, settings, 0)
    parts.agent.reset(parts.goal)
    rooms = parts.agent.parts.builder.config.rooms
    assert rooms.open_plan_lines is lines and rooms.hallway_seeds is lines
    stored = EvalSettings.from_dict(settings.to_dict()).agent_config().scene.rooms
    assert stored.open_plan_lines is lines and stored.hallway_seeds is lines
