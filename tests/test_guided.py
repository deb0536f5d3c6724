"""The route over the belief (papf.planning.route) and the planner that follows it
(papf-guided): the chance constraint, the least-risk route, the lazy risk evaluation
against the whole lattice, replanning, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from papf.pipeline import get_scenario, run_episode
from papf.planning.collision import collision_probability
from papf.planning.guided import GuidedPAPF
from papf.planning.lattice import lattice_path
from papf.planning.registry import make_planner
from papf.planning.route import check_route_parameters, plan_route, risk_grid


def point_risk(points, means, covs, radius=5.0):
    """p_any at each point, eq. (12) directly."""
    out = []
    for x in points:
        p = collision_probability(means - x, covs, radius)
        out.append(1.0 - np.prod(1.0 - p))
    return np.array(out)


def along(route, step=0.1):
    """Points every ``step`` metres along a route."""
    pts = [route.points[0]]
    for a, b in zip(route.points[:-1], route.points[1:]):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / step)))
        pts += [a + (b - a) * t for t in np.arange(1, n + 1) / n]
    return np.array(pts)


def test_the_route_goes_round_an_obstacle_on_the_line_within_the_bound():
    means, covs = np.array([[15.0, 0.3]]), np.array([[[1.0, 0.2], [0.2, 0.8]]])
    route = plan_route((0.0, 0.0), (30.0, 0.0), means, covs, 5.0, 0.05)
    assert route.feasible and route.bound == 0.05 and route.risk <= 0.05
    assert (route.points[0] == (0, 0)).all() and (route.points[-1] == (30, 0)).all()
    # round it, not through: longer than the line, and never nearer than R_s to the mean
    assert 30.0 < route.length < 36.0
    samples = along(route)
    assert np.hypot(*(samples - means[0]).T).min() > 5.0
    # the bound holds along the whole route to the lattice's resolution: within 1.5 δ
    # between nodes (the segments are checked every h/2 at their nearest node)
    assert point_risk(samples, means, covs).max() <= 1.5 * 0.05


def test_a_wide_gap_is_taken_and_a_narrow_one_is_not():
    covs = np.array([np.eye(2) * 0.04] * 2)
    wide = plan_route((0.0, 0.0), (30.0, 0.0), np.array([[15.0, 6.5], [15.0, -6.5]]), covs, 5.0, 0.05)
    narrow = plan_route((0.0, 0.0), (30.0, 0.0), np.array([[15.0, 3.0], [15.0, -3.0]]), covs, 5.0, 0.05)
    assert wide.feasible and wide.length < 30.5  # straight through the gap
    assert narrow.feasible and narrow.length > 33.0  # round the pair


def same_lattice(start, goal, means, covs, h, bound=0.05):
    """The lattice a route was searched on, every node's risk known (risk_grid), and the
    free mask under a bound (the start's neighbourhood within R_s allowed its own risk)."""
    from papf.planning import route as module

    reach = module.sigma_major(covs) * math.sqrt(2 * math.log(1 / (1e-3 * bound)))
    pts = np.vstack([start, goal, means])
    pad = 5.0 + reach.max() + module.CLEARANCE
    lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
    xs = lo[0] + h * np.arange(int(math.ceil((hi[0] - lo[0]) / h)) + 1)
    ys = lo[1] + h * np.arange(int(math.ceil((hi[1] - lo[1]) / h)) + 1)
    risk = risk_grid(xs, ys, means, covs, 5.0, 1e-3 * bound)
    s = tuple(int(round(v)) for v in (np.asarray(start) - lo) / h)
    g = tuple(int(round(v)) for v in (np.asarray(goal) - lo) / h)
    I, J = np.meshgrid(np.arange(len(xs)), np.arange(len(ys)), indexing="ij")
    near = (I - s[0]) ** 2 + (J - s[1]) ** 2 <= int((5.0 / h) ** 2)

    def free_under(level):
        free = (risk <= level) | (near & (risk <= max(level, risk[s])))
        free[s] = True
        return free

    return free_under, s, g


def test_no_route_within_the_bound_gives_the_least_risk_route_flagged():
    # the goal lies inside a sharp obstacle's danger zone: no route meets δ
    means, covs = np.array([[28.0, 0.0]]), np.array([np.eye(2) * 0.01])
    route = plan_route((0.0, 0.0), (30.0, 0.0), means, covs, 5.0, 0.05)
    assert not route.feasible and route.bound > 0.05 and route.risk <= route.bound
    assert (route.points[-1] == (30, 0)).all()
    # the least risk: on the same lattice a route exists under its bound and none below it
    free_under, s, g = same_lattice((0.0, 0.0), (30.0, 0.0), means, covs, route.resolution)
    assert len(lattice_path(free_under(route.bound), route.resolution, s, g))
    assert not len(lattice_path(free_under(np.nextafter(route.bound, 0)), route.resolution, s, g))


@pytest.mark.parametrize("ties", [False, True])
@pytest.mark.parametrize("seed", range(8))
def test_the_bottleneck_level_is_the_least_bound_with_a_path(seed, ties):
    # the least-risk route's bound by one minimax search, against a bisection over the
    # lattice's values with lattice_path (what route.py did before), on random lattices
    # with -inf (always passable) nodes near the start, as route.py makes them; with
    # ties, the values take five levels only, so that many nodes are reached at the same
    # level and the search's A* order among them decides which it takes first
    from papf.planning.lattice import bottleneck_level
    from references import bisection_level

    rng = np.random.default_rng(seed)
    nx, ny = rng.integers(5, 40, 2)
    values = rng.random((nx, ny)) ** 3
    if ties:
        values = np.round(values * 4) / 4
    values[: nx // 3, : ny // 3][rng.random((nx // 3, ny // 3)) < 0.3] = -np.inf
    s, g = (0, 0), (int(nx) - 1, int(ny) - 1)
    level = bottleneck_level(values, s, g)

    def path_under(bound):
        free = values <= bound
        free[s] = True
        return len(lattice_path(free, 1.0, s, g)) > 0

    assert level == bisection_level(values, s, g)  # the goal's own value is finite, so the level is too
    assert path_under(level) and not path_under(np.nextafter(level, -np.inf))


@pytest.mark.parametrize("seed", range(6))
def test_the_lazy_search_finds_what_the_whole_lattice_gives(seed):
    """The route search evaluates the risk of the nodes it visits only; on the whole
    lattice (risk_grid) the same bound finds a route exactly when it does, and the lattice
    path is never shorter than the route pulled straight."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 9))
    means = rng.uniform([8, -8], [32, 8], (n, 2))
    a = rng.normal(size=(n, 2, 2)) * 0.6
    covs = a @ np.swapaxes(a, 1, 2) + 0.05 * np.eye(2)
    route = plan_route((0.0, 0.0), (40.0, 0.0), means, covs, 5.0, 0.05)
    free_under, s, g = same_lattice((0.0, 0.0), (40.0, 0.0), means, covs, route.resolution)
    path = lattice_path(free_under(0.05), route.resolution, s, g)
    assert route.feasible == (len(path) > 0)
    if len(path):
        steps = np.diff(path, axis=0)
        assert route.length <= route.resolution * np.hypot(steps[:, 0], steps[:, 1]).sum() + 1e-9


def test_the_node_bound_bounds_the_point_risk_and_is_tight_where_it_matters():
    # node_bound (one error function per obstacle: the half-plane beyond the disk's
    # tangent) is never below node_risk, and within three times it where p_any is between
    # 1e-6 and 0.5, so it settles most free nodes without eq. (12)
    import math

    from papf.planning.point_risk import node_bound, node_risk
    from papf.planning.route import sigma_major

    rng = np.random.default_rng(11)
    flags = np.zeros(1, np.bool_)
    ratios = []
    for _ in range(40):
        n = int(rng.integers(1, 12))
        means = rng.uniform(0, 30, (n, 2))
        a = rng.normal(size=(n, 2, 2)) * rng.uniform(0.2, 2.0)
        covs = a @ np.swapaxes(a, 1, 2) + 0.02 * np.eye(2)
        reach = sigma_major(covs) * math.sqrt(2.0 * math.log(1.0 / 5e-5))
        for x, y in rng.uniform(-5, 35, (50, 2)):
            flags[0] = False
            p = node_risk(x, y, means, covs, 5.0, reach, flags)
            if flags[0]:  # not certified by the ray rule: the route takes the whole lattice's risk
                continue
            u = node_bound(x, y, means, covs, 5.0, reach)
            assert u >= p
            if 1e-6 < p < 0.5:
                ratios.append(u / p)
    assert len(ratios) > 200
    assert np.median(ratios) < 3.0


@pytest.mark.parametrize("seed", range(6))
def test_bounds_first_and_the_lazy_least_risk_route_give_the_routes_of_the_whole_lattice(seed, monkeypatch):
    # the search that settles nodes by their bound first, and the least-risk route by the
    # lazy bottleneck search (with the ring's lower bound), against eq. (12) at every
    # visited node and the least-risk route over the whole lattice's risk (BOUNDS_FIRST =
    # False, the code path before, where a case the ray rule does not certify sent the
    # whole lattice to collision_probability): the same bound, points, risk and flag, in
    # worlds where the vehicle starts among broad beliefs (no route within δ) and where it
    # does not, and among sharp or elongated ones
    from papf.planning import route as route_module

    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 25))
    means = rng.uniform(0, 30, (n, 2))
    if seed % 2:  # broad beliefs
        a = rng.normal(size=(n, 2, 2)) * rng.uniform(0.5, 1.6)
        covs = a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(2)
    else:  # sharp or elongated ones (condition numbers to 10³), which the ray rule does not all certify
        angle = rng.uniform(0, np.pi, n)
        c, s = np.cos(angle), np.sin(angle)
        turn = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
        major = rng.uniform(0.05, 1.5)
        covs = turn @ np.diag([major**2, major**2 / 10 ** rng.uniform(0, 3)]) @ np.swapaxes(turn, 1, 2)
    cases = [(means[0] + rng.normal(size=2), rng.uniform(0, 30, 2)),  # among them
             (rng.uniform(0, 30, 2), means[1] + rng.normal(size=2) * 0.5),  # a goal in a danger zone
             (np.array([-10.0, -10.0]), np.array([40.0, 40.0])),  # across
             (means[0], means[0] + np.array([3.0, 1.0]))]  # the goal inside the start's ring
    infeasible = 0
    for start, goal in cases:
        for delta in (0.01, 0.05, 0.3):
            new = plan_route(start, goal, means, covs, 5.0, delta)
            monkeypatch.setattr(route_module, "BOUNDS_FIRST", False)
            old = plan_route(start, goal, means, covs, 5.0, delta)
            monkeypatch.setattr(route_module, "BOUNDS_FIRST", True)
            assert (new.bound, new.risk, new.feasible, new.length) == (old.bound, old.risk, old.feasible, old.length)
            np.testing.assert_array_equal(new.points, old.points)
            infeasible += not new.feasible
    assert infeasible >= 2  # the least-risk route was met


def test_the_least_risk_route_among_very_broad_beliefs_is_the_whole_lattice_s(monkeypatch):
    # the planner benchmark's slowest case before the bottleneck search took equal levels
    # in A*'s order: 30 beliefs of σ 4 m over a 60 m square, the vehicle among them, no
    # route within δ (the whole lattice but the goal's band reached at the bottleneck's
    # level); the same route as the whole lattice's least-risk route
    from papf.planning import route as route_module

    rng = np.random.default_rng(37)
    means = rng.uniform(0, 60, (30, 2))
    angle = rng.uniform(0, np.pi, 30)
    c, s = np.cos(angle), np.sin(angle)
    turn = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    covs = turn @ np.diag([16.0, 8.0]) @ np.swapaxes(turn, 1, 2)
    new = plan_route(means[0] + 0.5, (60.0, 60.0), means, covs, 5.0, 0.05)
    monkeypatch.setattr(route_module, "BOUNDS_FIRST", False)
    old = plan_route(means[0] + 0.5, (60.0, 60.0), means, covs, 5.0, 0.05)
    assert not new.feasible and 0.05 < new.bound < 1
    assert (new.bound, new.risk, new.feasible, new.length) == (old.bound, old.risk, old.feasible, old.length)
    np.testing.assert_array_equal(new.points, old.points)


def test_bad_route_parameters_are_value_errors_naming_them():
    for kwargs, message in [(dict(risk_bound=0.0), "risk_bound"), (dict(risk_bound=1.0), "risk_bound"),
                            (dict(look_ahead=0.0), "look_ahead"), (dict(resolution=0.0), "resolution"),
                            (dict(resolution=0.05), "too fine"), (dict(replan_period=0), "replan_period"),
                            (dict(replan_shrink=1.0), "replan_shrink"), (dict(replan_shift=-1.0), "replan_shift"),
                            (dict(sweep_points=-1), "sweep_points"), (dict(fade_radius=0.0), "fade_radius")]:
        with pytest.raises(ValueError, match=message):
            make_planner("papf-guided", **kwargs)
    with pytest.raises(ValueError, match="max_nodes"):
        check_route_parameters(0.05, 0.5, max_nodes=1000)


def test_replanned_on_material_change_not_every_step():
    planner = GuidedPAPF(replan_period=50)
    means, covs = np.array([[15.0, 0.5]]), np.array([[[1.0, 0.2], [0.2, 0.8]]])
    goal, rng = np.array([30.0, 0.0]), np.random.default_rng(0)
    position = np.zeros(2)
    for _ in range(20):  # estimates unchanged, the vehicle on the route: one route
        cmd = planner.command(position, 0.0, goal, means, covs, rng)
        position = position + 0.1 * np.array([math.cos(cmd.heading), math.sin(cmd.heading)])
    assert len(planner.routes) == 1
    planner.command(position, 0.0, goal, means + [0.2, 0.0], covs, rng)  # a small shift: kept
    assert len(planner.routes) == 1
    planner.command(position, 0.0, goal, means + [1.0, 0.0], covs, rng)  # moved 1 m: replanned
    assert len(planner.routes) == 2
    planner.command(position, 0.0, goal, means + [1.0, 0.0], covs * 0.25, rng)  # σ halved: replanned
    assert len(planner.routes) == 3
    two = np.vstack([means + [1.0, 0.0], [[20.0, 5.0]]])
    planner.command(position, 0.0, goal, two, np.concatenate([covs * 0.25, covs]), rng)  # a new track
    assert len(planner.routes) == 4
    for _ in range(50):  # the period
        planner.command(position, 0.0, goal, two, np.concatenate([covs * 0.25, covs]), rng)
    assert len(planner.routes) == 5
    planner.reset()
    assert planner.route is None and planner.routes == []


def test_far_off_the_route_it_replans():
    planner = GuidedPAPF(replan_deviation=2.0)
    means, covs = np.array([[15.0, 0.5]]), np.array([[[1.0, 0.2], [0.2, 0.8]]])
    rng = np.random.default_rng(0)
    planner.command(np.zeros(2), 0.0, np.array([30.0, 0.0]), means, covs, rng)
    planner.command(np.array([0.0, 5.0]), 0.0, np.array([30.0, 0.0]), means, covs, rng)
    assert len(planner.routes) == 2


def test_the_loop_resets_it_so_one_planner_runs_many_episodes_alike():
    planner = make_planner("papf-guided")
    scenario = get_scenario("paper-case2")
    first = run_episode(scenario, planner, seed=3)
    routes = len(planner.routes)
    second = run_episode(scenario, planner, seed=3)
    assert first.summary["outcome"] == second.summary["outcome"] == "reached"
    assert first.summary["path_length_m"] == second.summary["path_length_m"] and len(planner.routes) == routes


def test_it_leaves_the_trap_the_local_planners_stay_in():
    trap = get_scenario("apf-trap")
    stuck = run_episode(trap, make_planner("papf-exact"), seed=1)
    guided = run_episode(trap, make_planner("papf-guided"), seed=1)
    assert stuck.summary["outcome"] == "stuck" and guided.summary["outcome"] == "reached"


def test_the_fade_near_the_goal_lets_it_reach_a_goal_at_the_edge_of_a_danger_zone():
    from papf.pipeline.scenarios import ObstaclePrior, Scenario

    for mean in ((35.0, 0.0), (34.5, 0.5)):  # the obstacle 5 m past the goal, σ = 1 m
        scenario = Scenario("edge", (0.0, 0.0), (30.0, 0.0), (ObstaclePrior(mean, ((1.0, 0.0), (0.0, 1.0)), truth=mean),))
        faded = run_episode(scenario, GuidedPAPF(), seed=0, max_steps=600).summary
        unfaded = run_episode(scenario, GuidedPAPF(fade_radius=1e-3), seed=0, max_steps=600).summary
        assert faded["outcome"] == "reached" and unfaded["outcome"] == "stuck"
