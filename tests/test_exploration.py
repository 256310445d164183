"""The in-room explorer on hand-drawn maps: tours follow paths rather than straight lines,
viewpoints the robot cannot reach are never offered, and following the plan covers the room."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sysnav.grid import GridSpec
from scipy import ndimage

from sysnav.planning.exploration import (ExplorerConfig, InRoomExplorer, goal_cover,
                                         line_of_sight, tsp_order)
from sysnav.scene.builder import coverage_cells

RADIUS = 0.25


def _room(w: float = 8.0, h: float = 4.0, margin: float = 0.3
          ) -> tuple[GridSpec, np.ndarray, np.ndarray]:
    """A walled w x h room, fully mapped, unknown outside: (grid, free, occupied)."""
    grid = GridSpec.covering(0.0, 0.0, w, h, 0.05, margin=margin)
    rr, cc = np.indices(grid.shape)
    xy = grid.to_world(rr.ravel(), cc.ravel()).reshape(grid.shape + (2,))
    inside = (xy[..., 0] > 0) & (xy[..., 0] < w) & (xy[..., 1] > 0) & (xy[..., 1] < h)
    wall = ~inside & (xy[..., 0] > -0.15) & (xy[..., 0] < w + 0.15) & \
        (xy[..., 1] > -0.15) & (xy[..., 1] < h + 0.15)
    return grid, inside, wall


def _cells(grid: GridSpec, x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    rr, cc = np.indices(grid.shape)
    xy = grid.to_world(rr.ravel(), cc.ravel()).reshape(grid.shape + (2,))
    return (xy[..., 0] >= x0) & (xy[..., 0] <= x1) & (xy[..., 1] >= y0) & (xy[..., 1] <= y1)


def _l_room() -> tuple[GridSpec, np.ndarray, np.ndarray]:
    """An 8 x 6 m room with its north-east quarter walled off: an L (grid, free, occupied)."""
    grid, free, occ = _room(8.0, 6.0)
    block = _cells(grid, 4.0, 8.3, 3.0, 6.3)
    return grid, free & ~block, occ | (block & ~_cells(grid, 4.15, 8.3, 3.15, 6.3))


def test_the_tour_starts_on_the_robots_side_of_a_wall():
    """A wall splits the room but for a gap at the far end: the viewpoint just behind it is
    near in a straight line and 7 m away by path, so the tour must not start there."""
    grid, free, occ = _room()
    wall = _cells(grid, 3.95, 4.05, -0.2, 3.2)
    free, occ = free & ~wall, occ | wall
    robot = np.array([3.6, 0.5])
    plan = InRoomExplorer(RADIUS, rng=np.random.default_rng(1)).plan(
        grid, free, occ, free.copy(), np.zeros(grid.shape, dtype=bool), robot)
    assert len(plan.waypoints) >= 2
    assert plan.waypoints[0][0] < 4.0
    assert plan.waypoints[:, 0].max() > 4.0, "the far side still needs covering"


def test_no_viewpoint_is_offered_where_the_robot_cannot_go():
    """A walled-off pocket and a pocket open only to unknown space outside the room stay
    out of the plan, however much surface they hold; a rejected viewpoint is not offered
    again."""
    grid, free, occ = _room(margin=1.5)
    closed = _cells(grid, 5.5, 5.6, -0.2, 4.2)
    free, occ = free & ~closed, occ | closed
    for hole in (_cells(grid, 7.9, 8.2, 1.5, 2.5), _cells(grid, 0.5, 1.5, -0.2, 0.05)):
        free, occ = free & ~hole, occ & ~hole
    room = free.copy()
    explorer = InRoomExplorer(RADIUS, rng=np.random.default_rng(2))
    plan = explorer.plan(grid, free, occ, room, np.zeros(grid.shape, dtype=bool),
                         np.array([1.0, 1.0]))
    assert len(plan.waypoints) and plan.waypoints[:, 0].max() < 5.5
    first = plan.waypoints[0].copy()
    explorer.reject(first)
    again = explorer.plan(grid, free, occ, room, np.zeros(grid.shape, dtype=bool),
                          np.array([1.0, 1.0]))
    gap = np.linalg.norm(again.waypoints - first, axis=1)
    assert (gap > ExplorerConfig().reject_radius).all()


def _tour(rays: int, short: float, credit: bool, limit: int, d_cover: float = 3.0,
          visited: list[np.ndarray] | None = None) -> tuple[int | None, np.ndarray]:
    """Explore the L room from (1, 1): each step marks what a panorama of ``rays`` rays sees,
    plans, and moves to ``short`` metres before the first viewpoint (a goal tolerance);
    with ``credit`` the viewpoint's expected view is marked as well. Returns how many plans
    it took to finish (None if it had not after ``limit``) and the room's floor mask with
    what was covered."""
    grid, free, occ = _l_room()
    room = free.copy()
    covered = np.zeros(grid.rows * grid.cols, dtype=bool)
    robot = np.array([1.0, 1.0])
    explorer = InRoomExplorer(RADIUS, ExplorerConfig(d_cover=d_cover),
                              rng=np.random.default_rng(3))
    for k in range(limit):
        if visited is not None:
            visited.append(robot.copy())
        covered[coverage_cells(grid, occ, tuple(robot), d_cover, rays)] = True
        plan = explorer.plan(grid, free, occ, room, covered.reshape(grid.shape), robot)
        if not len(plan.waypoints):
            return k, covered.reshape(grid.shape)[room]
        step = plan.waypoints[0] - robot
        gap = np.linalg.norm(step)
        robot = robot + step * max(0.0, gap - short) / max(gap, 1e-9)
        if credit:
            r, c = grid.to_index(plan.views[0])
            covered[r * grid.cols + c] = True
    return None, covered.reshape(grid.shape)[room]


def test_following_the_plan_covers_the_room():
    """Drive to each plan's first viewpoint, mark what it sees, and replan: the free floor of
    an L-shaped room is covered and the explorer then reports nothing left."""
    plans, seen = _tour(rays=360, short=0.0, credit=False, limit=40)
    assert plans is not None, "the explorer never finished"
    assert seen.mean() >= 0.95, seen.mean()


def test_a_cup_is_searched_for_from_nearer_than_a_sofa():
    """The coverage distance follows the goal: 1.5 m for a cup, 3 m for a sofa. Following
    the cup's tours takes more stops, and every stretch of the L room's walls was within
    1.5 m of one of them."""
    cfg = ExplorerConfig()
    assert goal_cover(cfg, "cup") == pytest.approx(1.5)
    assert goal_cover(cfg, "book") == pytest.approx(3.0 * (0.24 / 0.5) ** 0.5)
    assert goal_cover(cfg, "sofa") == goal_cover(cfg, "unheard_of_thing") == 3.0
    assert goal_cover(ExplorerConfig(goal_sized=False), "cup") == 3.0
    stops: dict[str, list[np.ndarray]] = {"cup": [], "sofa": []}
    for goal, at in stops.items():
        plans, seen = _tour(rays=360, short=0.0, credit=False, limit=80,
                            d_cover=goal_cover(cfg, goal), visited=at)
        assert plans is not None and seen.mean() >= 0.95
    assert len(stops["cup"]) > len(stops["sofa"])
    grid, free, occ = _l_room()
    wall = occ & ndimage.binary_dilation(free)
    r, c = np.nonzero(wall)
    near = np.linalg.norm(grid.to_world(r, c)[:, None] - np.array(stops["cup"])[None],
                          axis=2).min(axis=1)
    assert near.max() <= 1.5 + 0.05


def test_tsp_legs_respect_the_path_costs_from_the_start():
    """Two points a metre apart, one 1 m from the start by path and one 9 m: the tour visits
    the near one first and its cost counts the detour."""
    pts = np.array([[1.0, 0.0], [1.0, 1.0]])
    order, cost = tsp_order(pts, np.zeros(2), np.array([1.0, 9.0]))
    assert order == [0, 1]
    assert cost >= 9.0
    order, cost = tsp_order(pts, np.zeros(2), np.array([9.0, 1.5]))
    assert order == [1, 0]


def test_the_open_tour_is_the_shortest_path_through_the_points():
    """Against brute force over every order of 7 random points: the tour starts at the
    start, ends anywhere, and is the shortest (an earlier version closed the loop)."""
    rng = np.random.default_rng(0)
    for _ in range(10):
        pts, start = rng.uniform(0.0, 10.0, (7, 2)), np.zeros(2)
        _, cost = tsp_order(pts, start)
        best = min(np.linalg.norm(np.diff(np.vstack([start, pts[list(p)]]), axis=0),
                                  axis=1).sum() for p in itertools.permutations(range(7)))
        assert cost <= best + 0.05


def test_each_waypoint_comes_with_the_surface_it_is_expected_to_see():
    grid, free, occ = _room(8.0, 4.0)
    plan = InRoomExplorer(RADIUS, rng=np.random.default_rng(2)).plan(
        grid, free, occ, free.copy(), np.zeros(grid.shape, dtype=bool), np.array([1.0, 1.0]))
    assert len(plan.views) == len(plan.waypoints) >= 2
    for wp, view, gain in zip(plan.waypoints, plan.views, plan.gains):
        assert len(view) >= gain
        assert np.linalg.norm(view - wp, axis=1).max() <= ExplorerConfig().d_cover + 1e-9


def test_a_reached_viewpoint_credited_with_its_view_is_not_offered_again():
    """The robot stops within its goal tolerance, short of each viewpoint, and its panorama
    (coarse rays) misses some of the grazing wall cells the explorer's sight test promised.
    Crediting each reached viewpoint with its expected view ends the tour; without the
    credit the explorer keeps offering the spot the robot stands on."""
    assert _tour(rays=90, short=0.25, credit=True, limit=60)[0] is not None
    assert _tour(rays=90, short=0.25, credit=False, limit=60)[0] is None


def test_a_room_whose_way_in_runs_far_round_is_not_taken_for_covered():
    """The robot stands in a long room beside the unseen room it is sent to, a wall between
    them; the only way round runs through a corridor 4 m beyond both. The sweep's window
    around the room and the robot does not reach the corridor, and an explorer that stopped
    there found no reachable viewpoint and called the room covered (the demo's office). It
    now plans the room from a wider sweep."""
    grid = GridSpec.covering(0.0, 0.0, 12.0, 9.0, 0.05, margin=0.5)
    target = _cells(grid, 0.2, 2.9, 0.2, 2.9)
    free = target | _cells(grid, 3.3, 11.0, 0.2, 2.9) | _cells(grid, 0.2, 11.0, 7.2, 8.5) | \
        _cells(grid, 0.5, 2.5, 2.9, 7.2) | _cells(grid, 9.5, 11.0, 2.9, 7.2)
    plan = InRoomExplorer(RADIUS, rng=np.random.default_rng(4)).plan(
        grid, free, ~free, target, np.zeros(grid.shape, dtype=bool), np.array([4.5, 1.5]))
    assert len(plan.waypoints)
    assert (plan.waypoints[:, 0] < 3.0).all() and (plan.waypoints[:, 1] < 3.0).all()
    assert plan.cost > 18.0, "the tour's cost is the way round, not the 3 m through the wall"


@pytest.mark.parametrize("aligned", [False, True])
def test_line_of_sight_matches_marching_each_segment_in_world_units(aligned):
    """The compiled walk against the plain reading of its rule: sample each segment every
    ``step``, convert each sample to its cell, and call the pair visible when every sample
    off the end cell's neighbourhood lies on a free-or-unknown cell (or off the grid).
    ``aligned``: ends on cell corners and half-cells, where samples fall on cell
    boundaries."""
    rng = np.random.default_rng(3)
    grid = GridSpec(-1.0, -2.0, 0.1, 60, 80)
    passable = rng.random(grid.shape) > 0.08
    a = rng.uniform([-1.5, -2.5], [7.5, 4.5], (400, 2))
    b = a + rng.uniform(-3.0, 3.0, (400, 2))
    if aligned:
        a, b = np.round(a / 0.1) * 0.1, np.round(b / 0.05) * 0.05
    step = 0.08
    n = max(2, int(np.ceil(np.linalg.norm(b - a, axis=1).max() / step)))
    want = []
    for p, q in zip(a, b):
        ok = True
        for t in np.linspace(0.0, 1.0, n)[1:-1]:
            s = p + (q - p) * t
            if np.linalg.norm(s - q) < grid.resolution * 1.5:
                continue
            r, c = grid.to_index(s)
            if grid.contains(r, c) and not passable[r, c]:
                ok = False
                break
        want.append(ok)
    got = line_of_sight(passable, grid, a, b, step)
    assert got.tolist() == want
    assert 0.2 < np.mean(want) < 0.9


def test_the_tables_surface_is_toured_first_and_the_rest_of_the_room_after():
    """With a table's surroundings marked first, the first plan keeps to them; once they are
    covered (or when no viewpoint can cover them), the rest of the room is planned."""
    grid, free, occ = _room(8.0, 4.0)
    table = _cells(grid, 6.0, 6.8, 1.5, 2.3)
    free, occ = free & ~table, occ | table
    first = _cells(grid, 5.6, 7.2, 1.1, 2.7)
    room = free.copy()
    covered = np.zeros(grid.shape, dtype=bool)
    explorer = InRoomExplorer(RADIUS, ExplorerConfig(d_cover=1.5), rng=np.random.default_rng(4))
    plan = explorer.plan(grid, free, occ, room, covered, np.array([1.0, 2.0]), first)
    assert len(plan.waypoints)
    assert all((first.ravel()[np.ravel_multi_index(grid.to_index(v), grid.shape)]).all()
               for v in plan.views)
    covered = first.copy()
    rest = explorer.plan(grid, free, occ, room, covered, np.array([1.0, 2.0]), first)
    assert len(rest.waypoints) and np.linalg.norm(rest.waypoints - [6.4, 1.9], axis=1).min() > 1.0
    # A few cells of wall: too little for any viewpoint's gain to count.
    scrap = _cells(grid, -0.15, 0.0, 1.9, 2.0)
    none = np.zeros(grid.shape, dtype=bool)
    assert not len(explorer._plan(grid, free, occ, room, none, np.array([1.0, 2.0]),
                                  scrap).waypoints)
    assert len(explorer.plan(grid, free, occ, room, none, np.array([1.0, 2.0]),
                             scrap).waypoints)


def test_a_frontier_of_a_few_cells_is_still_a_way_on():
    """A mapped room whose only opening onto unknown space is a gap of a few cells: the
    fallback goes there rather than giving up, and gives up once it is rejected."""
    from sysnav.agents.rooms import nearest_frontier

    grid, free, occ = _room(6.0, 4.0, margin=1.0)
    gap = _cells(grid, 5.95, 6.2, 1.75, 2.25)
    occ = occ & ~gap
    free = free | gap
    known = free | occ
    never = lambda xy: np.zeros(len(xy), dtype=bool)  # noqa: E731
    roomy = free & ndimage.binary_dilation(~known) & \
        (ndimage.distance_transform_edt(~occ) * grid.resolution > 0.2)
    assert 0 < roomy.sum() < 5
    target = nearest_frontier(grid, free, known, occ, np.array([1.0, 2.0]), 0.1, never)
    assert target is not None and target[0] > 5.9 and abs(target[1] - 2.0) < 0.2
    everywhere = lambda xy: np.ones(len(xy), dtype=bool)  # noqa: E731
    assert nearest_frontier(grid, free, known, occ, np.array([1.0, 2.0]), 0.1,
                            everywhere) is None


def test_the_opening_the_robot_heads_for_is_kept_while_it_is_nearly_the_nearest():
    """A room with a doorway onto unknown space at each end and the robot a little nearer
    the west one: held to the east doorway, the search keeps it while the west one is nearer
    by less than a metre (building-0040 drove between two such openings for 140 s, each in
    turn the nearer as the path to the other wound round a wall), not once the west one is
    much the nearer; once the east doorway is seen through it no longer opens onto
    anything, and the search turns to the nearest again."""
    from sysnav.agents.rooms import open_frontier

    grid, free, occ = _room(8.0, 4.0, margin=3.0)
    west = _cells(grid, -0.2, 0.05, 1.5, 2.5)
    east = _cells(grid, 7.95, 8.2, 1.5, 2.5)
    occ = occ & ~west & ~east
    free = free | west | east
    known = free | occ
    never = lambda xy: np.zeros(len(xy), dtype=bool)  # noqa: E731
    robot = np.array([3.6, 2.0])
    nearest = open_frontier(grid, free, known, occ, robot, 0.1, never)
    assert nearest is not None and nearest[0] < 0.5
    held = open_frontier(grid, free, known, occ, robot, 0.1, never, np.array([8.0, 2.0]))
    assert held is not None and held[0] > 7.5
    let_go = open_frontier(grid, free, known, occ, np.array([2.0, 2.0]), 0.1, never,
                           np.array([8.0, 2.0]))
    assert let_go is not None and let_go[0] < 0.5
    beyond_east = _cells(grid, 8.0, 11.0, 0.5, 3.5)
    seen = known | beyond_east
    again = open_frontier(grid, free | beyond_east, seen, occ, robot, 0.1, never,
                          np.array([8.0, 2.0]))
    assert again is not None and again[0] < 0.5


def test_the_unexplored_opens_at_a_doorway_not_at_the_shadow_behind_a_desk():
    """A mapped room with a door onto unknown space at its far end and, near the robot, a
    desk whose back was never seen: the nearest frontier is the desk's shadow, the place
    where the unexplored begins is the doorway."""
    from sysnav.agents.rooms import nearest_frontier, open_frontier

    grid, free, occ = _room(8.0, 4.0, margin=3.0)
    door = _cells(grid, 7.95, 8.2, 1.5, 2.5)
    occ = occ & ~door
    free = free | door
    desk = _cells(grid, 2.0, 2.6, 1.0, 1.6)
    shadow = _cells(grid, 2.0, 2.6, 1.6, 2.0)
    occ = occ | desk
    free = free & ~desk & ~shadow
    known = (free | occ) & ~shadow
    never = lambda xy: np.zeros(len(xy), dtype=bool)  # noqa: E731
    robot = np.array([1.0, 2.6])
    near = nearest_frontier(grid, free, known, occ, robot, 0.1, never)
    assert near is not None and near[0] < 3.0
    far = open_frontier(grid, free, known, occ, robot, 0.1, never)
    assert far is not None and far[0] > 7.8 and abs(far[1] - 2.0) < 0.6


def test_the_reasoner_chooses_the_opening_into_the_unexplored_and_it_is_kept_till_gone():
    """A room with a doorway onto unknown space at each end, the robot nearer the west one
    and a counter and a fridge seen by the east one: for a microwave the offline reasoner
    chooses the east doorway (the nearest-opening rule takes the west one); the choice is
    kept without another question while the doorway still opens onto unknown space, and
    made afresh once the robot has seen through it, the one opening left taken without a
    question (building-0002: the nearest openings
    led the robot into room after room east along the corridor while the pantries, seen
    from the start, lay west)."""
    from sysnav.agents.rooms import choose_opening, open_frontier
    from sysnav.planning.contexts import frontier_infos
    from sysnav.reasoning.embedding import shared_encoder
    from sysnav.reasoning.prior import PriorReasoner
    from sysnav.scene.graph import ObjectNode
    from sysnav.types import Goal

    grid, free, occ = _room(8.0, 4.0, margin=3.0)
    west = _cells(grid, -0.2, 0.05, 1.5, 2.5)
    east = _cells(grid, 7.95, 8.2, 1.5, 2.5)
    occ, free = occ & ~west & ~east, free | west | east
    known = free | occ
    never = lambda xy: np.zeros(len(xy), dtype=bool)  # noqa: E731
    robot = np.array([3.0, 2.0])
    nearest = open_frontier(grid, free, known, occ, robot, RADIUS, never)
    assert nearest is not None and nearest[0] < 0.5

    prior = PriorReasoner(shared_encoder(), rooms="building")
    goal = Goal("microwave", [], "microwave")
    objects = [ObjectNode("o1", "counter", 0.9, (7.3, 1.0, 0.45), (1.2, 0.6, 0.9)),
               ObjectNode("o2", "refrigerator", 0.9, (7.3, 3.2, 0.9), (0.7, 0.7, 1.8)),
               ObjectNode("o3", "chair", 0.9, (0.8, 3.3, 0.45), (0.5, 0.5, 0.9))]
    asked: list[list[str]] = []

    def ask(clusters):
        asked.append([f"frontier_{f.id}" for f in clusters])
        cands = frontier_infos(clusters, objects, [], grid.resolution ** 2)
        choice = prior.room_query(cands, goal)
        return {f"frontier_{f.id}": f for f in clusters}.get(choice.room_id)

    at, keep = choose_opening(grid, free, known, occ, robot, RADIUS, never, None, ask)
    assert at is not None and at[0] > 7.5 and len(asked) == 1 and len(asked[0]) == 2
    ahead = np.array([5.5, 2.0])
    again, kept = choose_opening(grid, free, known, occ, ahead, RADIUS, never, keep, ask)
    assert again is not None and again[0] > 7.5 and len(asked) == 1, "kept, not asked again"
    assert np.array_equal(kept, keep)
    # Through the east doorway a closet, seen whole: the west doorway is the one left.
    closet = _cells(grid, 8.0, 10.0, 0.5, 3.5)
    box = _cells(grid, 7.9, 10.2, 0.3, 3.7)
    free, occ, known = free | closet, occ | (box & ~closet & ~east), known | box
    at, keep = choose_opening(grid, free, known, occ, ahead, RADIUS, never, keep, ask)
    assert at is not None and at[0] < 0.5 and len(asked) == 1, \
        "one opening left: no question, that one"
    everything = np.ones_like(known)
    at, keep = choose_opening(grid, free, everything, occ, ahead, RADIUS, never, keep, ask)
    assert at is None and keep is None, "nothing left unexplored"
