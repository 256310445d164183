"""The assembled SysNav agent in small worlds: it stops by a real target only after looking at
it again from within reach, and a confident false detection is rejected, not stopped at."""

from __future__ import annotations

import numpy as np
import pytest

from sysnav.agents.registry import make_agent
from sysnav.embodiments import get_embodiment
from sysnav.eval.assemble import Assembled
from sysnav.eval.episodes import Episode
from sysnav.eval.runner import run_episode
from sysnav.perception.projection import project_to_panorama
from sysnav.reasoning.embedding import shared_encoder
from sysnav.reasoning.goal import GoalParser
from sysnav.reasoning.prior import PriorReasoner
from sysnav.sim.sim_detector import SimDetector
from sysnav.sim.simulator import WorldScene
from sysnav.sim.world import WorldObject
from sysnav.types import Detection, Pose
from tests.worlds import box_room, two_rooms_world

pytestmark = pytest.mark.slow

START = (1.0, 2.0, 0.0)


class OneOff:
    """The ideal detector, plus one made-up detection in the first panorama only: a patch of
    wall at ``x`` (``ys`` by ``zs``, in metres) labelled ``category``. What a real
    detector's one-off mistake, or a far object glimpsed once, looks like."""

    def __init__(self, inner: SimDetector, camera: Pose, category: str, confidence: float,
                 x: float, ys: tuple[float, float], zs: tuple[float, float]) -> None:
        self.inner = inner
        self.camera = camera
        self.label = (category, confidence)
        yy, zz = np.meshgrid(np.linspace(*ys, 40), np.linspace(*zs, 20))
        self.patch = np.column_stack([np.full(yy.size, x), yy.ravel(), zz.ravel()])
        self.calls = 0

    def detect(self, rgb, prompts, image_id="", instance=None, depth=None,
               full=None) -> list[Detection]:
        dets = self.inner.detect(rgb, prompts, image_id, instance, depth, full)
        self.calls += 1
        if self.calls == 1:
            h, w = rgb.shape[:2]
            v, u, _ = project_to_panorama(self.patch, self.camera, w, h)
            mask = np.zeros((h, w), dtype=bool)
            mask[v.min():v.max() + 1, u.min():u.max() + 1] = True
            dets.append(Detection(*self.label, mask, image_id))
        return dets


def wall_ghost(inner: SimDetector, camera: Pose) -> OneOff:
    """A confident "mirror" on the bare east wall of the 6 m box room."""
    return OneOff(inner, camera, "mirror", 0.9, 5.93, (1.6, 2.4), (1.3, 1.7))


def far_glimpse(inner: SimDetector, camera: Pose) -> OneOff:
    """A "toilet" at 0.55 on the bedroom's far wall of ``two_rooms_world``, seen through
    the door: the goal glimpsed once across the building, never confirmed."""
    return OneOff(inner, camera, "toilet", 0.55, 9.93, (2.3, 2.7), (0.3, 0.7))


def _run(world, goal_text: str, targets: list[str], detector_for, limit: float):
    body = get_embodiment("wheeled")
    scene = WorldScene(world)
    reasoner = PriorReasoner(rooms="home")
    detector = detector_for(SimDetector(world, scene.mesh, "ideal", seed=3), body)
    agent = make_agent("sysnav", body, detector, reasoner, seed=3)
    goal = GoalParser(shared_encoder()).parse(goal_text)
    run = run_episode(Assembled(scene, body, goal, agent, reasoner),
                      Episode("t", "w", START, goal_text, targets, limit), seed=3)
    return run.result, agent.artifacts()


def test_a_confident_detection_on_a_bare_wall_is_rejected_close_up_not_stopped_at():
    chair = WorldObject("obj_0", "chair", (3.0, 0.6, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                        "room_0")
    camera = Pose(START[0], START[1], get_embodiment("wheeled").camera_height, START[2])
    result, art = _run(box_room(6.0, 4.0, objects=[chair]), "mirror", [],
                       lambda d, body: wall_ghost(d, camera), 60.0)
    events = [e for _, e in art.events]
    assert any(e.startswith("target candidate") for e in events), events
    assert any(e.startswith("reject") and "close up" in e for e in events), events
    assert result.stop_reason != "success" and art.stop_reason != "stopped", events


def test_a_real_target_is_confirmed_and_stopped_at_within_reach():
    chair = WorldObject("obj_0", "chair", (4.5, 1.0, 0.45), (0.5, 0.5, 0.9), 0.0, "red", {},
                        "room_0")
    result, art = _run(box_room(6.0, 4.0, objects=[chair]), "chair", ["obj_0"],
                       lambda d, body: d, 60.0)
    events = [e for _, e in art.events]
    assert result.success, (result, events)
    assert events[-1] == "stop at " + art.target
    assert art.mode == "done" and art.stop_reason == "stopped"


def _glimpse_run(agent_name: str):
    """The ``agent_name`` agent in ``two_rooms_world`` for 20 s, after a goal "toilet" glimpsed once
    through the door from the start."""
    start = Pose(1.5, 2.0, get_embodiment("wheeled").camera_height, 0.0)
    body = get_embodiment("wheeled")
    world = two_rooms_world()
    scene = WorldScene(world)
    reasoner = PriorReasoner(rooms="home")
    detector = far_glimpse(SimDetector(world, scene.mesh, "ideal", seed=3), start)
    agent = make_agent(agent_name, body, detector, reasoner, seed=3)
    goal = GoalParser(shared_encoder()).parse("toilet")
    run = run_episode(Assembled(scene, body, goal, agent, reasoner),
                      Episode("t", "w", (1.5, 2.0, 0.0), "toilet", [], 20.0), seed=3)
    assert run.result.stop_reason != "error", run.result
    return agent.artifacts(), reasoner


def test_a_goal_glimpsed_once_through_a_door_is_put_to_the_reasoner_as_room_evidence():
    """The glimpse is never confirmed, so it makes no object node; the room it lies in is
    still asked about, with the glimpse, and the prior switches to that room for it."""
    art, reasoner = _glimpse_run("sysnav")
    assert not any(o.category == "toilet" for o in art.scene_graph.objects.values())
    asked = [r for r in reasoner.log.records if r.kind == "early_stop"
             and "toilet" in r.context["new"].get("glimpsed", {})]
    assert asked, [r.context for r in reasoner.log.records if r.kind == "early_stop"]
    assert asked[0].answer["switch"], asked[0].answer
    events = [e for _, e in art.events]
    assert any(e.startswith("early stop: switch") for e in events), events


def test_semantic_frontier_describes_a_frontier_by_the_goal_glimpsed_near_it():
    """The VLM-like baseline gets the same glimpse, on the frontier it lies beyond."""
    _, reasoner = _glimpse_run("semantic-frontier")
    queries = [r.context["candidates"] for r in reasoner.log.records if r.kind == "room_query"]
    glimpsed = [c for q in queries for c in q if "toilet" in c.get("glimpsed", {})]
    assert queries and glimpsed, queries


def test_the_seen_cells_grow_by_a_sorted_merge_equal_to_a_union():
    """The agent's seen cells (sorted, unique) take each panorama's cells by insertion; the
    result is ``np.union1d``'s, duplicates and unsorted input included."""
    from sysnav.agents.rooms import merge_sorted

    rng = np.random.default_rng(0)
    seen = np.zeros(0, dtype=np.int64)
    for i in range(60):
        cells = rng.integers(0, 10 ** 6 if i % 2 else 5000, rng.integers(0, 3000))
        grown = merge_sorted(seen, cells)
        assert np.array_equal(grown, np.union1d(seen, cells)), i
        seen = grown
    assert len(seen) > 40000


def _heavy_steps(pace: bool, seconds: float = 15.0) -> list[set[str]]:
    """The heavy jobs of each step of the demo episode (a panorama, the scene graph's update,
    a replan of the global path) and the mode the step began in."""
    from sysnav.agents.config import SysNavConfig
    from sysnav.eval.assemble import EvalSettings, assemble
    from sysnav.eval.episodes import demo_episode
    from sysnav.sim.simulator import Simulator

    world, ep = demo_episode("wheeled")
    cfg = SysNavConfig().with_overrides([f"agent.pace={str(pace).lower()}"])
    parts = assemble(WorldScene(world), ep, EvalSettings(room_vocabulary="any", config=cfg), 0)
    agent = parts.agent
    sim = Simulator(parts.scene, parts.body, seed=0)
    obs = sim.reset(Pose(ep.start[0], ep.start[1], 0.0, ep.start[2]))
    agent.reset(parts.goal)
    jobs: set[str] = set()

    def spy(obj, name: str, job: str) -> None:
        inner = getattr(obj, name)

        def wrapped(*a, **kw):
            jobs.add(job)
            return inner(*a, **kw)
        setattr(obj, name, wrapped)

    spy(agent.parts.builder, "update_objects", "graph")
    spy(agent.parts.nav, "_replan", "replan")
    steps = []
    while sim.t < seconds:
        jobs.clear()
        if obs.panorama is not None:
            jobs.add("panorama")
        jobs.add(str(agent.mode))
        cmd = agent.act(obs)
        steps.append(set(jobs))
        if cmd.stop:
            break
        obs = sim.step(cmd)
    return steps


def test_heavy_work_is_paced_one_job_a_step_and_still_done_every_second():
    from sysnav.agents.protocol import Mode

    paced, unpaced = _heavy_steps(True), _heavy_steps(False)
    explore = str(Mode.EXPLORE)
    panoramas = sum("panorama" in s for s in paced)
    assert panoramas >= 14 and sum(explore in s for s in paced) >= 100
    # Unpaced, the scene graph's update and the replans fall on the panorama's step.
    assert sum({"panorama", "graph"} <= s for s in unpaced) >= 0.8 * panoramas
    # Paced, while exploring no panorama after the first shares its step with the graph's
    # update (approaching, the graph does not wait: the stop is decided on it), and the
    # graph is still updated about once a panorama.
    assert not any({"panorama", "graph", explore} <= s for s in paced[1:])
    assert sum("graph" in s for s in paced) >= 0.9 * panoramas

    def piled(steps):
        return sum(len(s - {str(m) for m in Mode}) > 1 for s in steps[1:])
    assert piled(paced) < piled(unpaced) / 2


def _corridor_run(world, passages: bool, seconds: float = 25.0):
    """SysNav started in the middle of the building's corridor, looking for a toilet: at
    each step the room the policy searches, the room the robot is in, the phase and the
    passages found so far."""
    from sysnav.agents.config import SysNavConfig
    from sysnav.eval.assemble import EvalSettings, assemble
    from sysnav.sim.simulator import Simulator

    corridor = next(r for r in world.rooms if r.type == "corridor")
    at = corridor.shape.representative_point()
    ep = Episode("corridor", "w", (at.x, at.y, 0.0), "toilet", [], seconds)
    cfg = SysNavConfig().with_overrides([f"room_policy.passages={str(passages).lower()}"])
    parts = assemble(WorldScene(world), ep, EvalSettings(room_vocabulary="building",
                                                         config=cfg), 0)
    agent = parts.agent
    sim = Simulator(parts.scene, parts.body, seed=0)
    obs = sim.reset(Pose(at.x, at.y, 0.0, 0.0))
    agent.reset(parts.goal)
    steps = []
    while sim.t < seconds:
        cmd = agent.act(obs)
        here = np.array([obs.pose.x, obs.pose.y])
        steps.append((agent.mid.current_room, agent.parts.builder.room_at(here),
                      agent.mid.phase(here), frozenset(agent.mid.passages)))
        if cmd.stop:
            break
        obs = sim.step(cmd)
    return steps


def test_a_corridor_is_walked_through_not_searched(buildings):
    """Started in a building's corridor, the robot takes the corridor for a passage once it
    has seen three doors off it, and from then on the room it searches is never the
    corridor, though it walks the corridor on to the rooms; without passages the corridor
    was searched viewpoint by viewpoint, as a room is (building-0020: 48 s covering the
    corridor for a microwave in the pantry across it)."""
    from sysnav.agents.protocol import Phase

    steps = _corridor_run(buildings[0], passages=True)
    found = steps[-1][3]
    assert len(found) == 1
    (corridor,) = found
    since = next(k for k, s in enumerate(steps) if corridor in s[3])
    assert since < 60, "three doors are seen within seconds"
    later = steps[since + 1:]
    assert all(cur != corridor for cur, _, _, _ in later)
    assert not any(room == corridor and phase is Phase.COVERAGE for _, room, phase, _ in later)
    assert sum(room == corridor for _, room, _, _ in later) > 50
    before = _corridor_run(buildings[0], passages=False)
    assert not before[-1][3]
    assert sum(cur == room == corridor and phase is Phase.COVERAGE
               for cur, room, phase, _ in before) > 30
    assert any(cur == corridor for cur, _, _, _ in before[since + 1:])
