"""Forces, planners and the vehicle: formulas against hand-computed values and edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from papf.pipeline.vehicles import HolonomicVehicle, VehicleState
from papf.planning import collision_probability
from papf.planning.planners import ClassicAPF, Command, Planner, ProbabilisticAPF
from papf.planning.potentials import (
    MIN_COMPLEMENT,
    attraction_force,
    heading_from_force,
    khatib_repulsion,
    paper_repulsion,
    probability_potential,
)
from papf.planning.registry import PLANNERS, make_planner

O1_MEAN = np.array([[12.0, 9.0]])
O1_COV = np.array([[[3.6, 1.2], [1.2, 2.4]]])


def test_attraction_is_eq17_not_the_gradient_of_eq4():
    force = attraction_force([0.0, 0.0], [3.0, 4.0], 0.2)
    assert force == pytest.approx([0.6, 0.8])  # ε ρ_g n_vg with ρ_g = 5


def test_paper_repulsion_hand_computed():
    # Σ = diag(2, 1), p − μ = (1, 1): Σ⁻¹(p − μ) = (0.5, 1); p = 0.5 → p/(1 − p) = 1
    force = paper_repulsion(np.array([1.0, 1.0]), np.zeros((1, 2)), np.array([np.diag([2.0, 1.0])]),
                            np.array([0.5]), np.array([0.5]), 20.0)
    assert force[0] == pytest.approx([10.0, 20.0])


def test_repulsion_saturates_instead_of_diverging():
    force = paper_repulsion(np.array([0.1, 0.0]), np.zeros((1, 2)), np.array([np.eye(2)]),
                            np.array([1.0]), np.array([0.0]), 20.0)
    assert np.all(np.isfinite(force))
    assert force[0, 0] == pytest.approx(20.0 / MIN_COMPLEMENT * 0.1)


def test_khatib_force_hand_computed_and_clamped():
    # ρ = 5, η = 600, ρ0 = 15: 600 (1/5 − 1/15)/25 = 3.2, pointing away
    force = khatib_repulsion(np.array([5.0, 0.0]), np.zeros((1, 2)), 600.0, 15.0)
    assert force[0] == pytest.approx([3.2, 0.0])
    assert khatib_repulsion(np.array([20.0, 0.0]), np.zeros((1, 2)), 600.0, 15.0)[0] == pytest.approx([0, 0])
    on_top = khatib_repulsion(np.zeros(2), np.zeros((1, 2)), 600.0, 15.0)
    assert np.all(np.isfinite(on_top))
    near = khatib_repulsion(np.array([1e-9, 0.0]), np.zeros((1, 2)), 600.0, 15.0)
    assert np.isfinite(near).all() and near[0, 0] == pytest.approx(600 * (10 - 1 / 15) / 0.01)


def test_potential_from_the_complement():
    assert probability_potential(0.5, 20.0) == pytest.approx(20 * math.log(2))
    assert probability_potential(None, 20.0, q=1e-300) == pytest.approx(-20 * math.log(1e-300))


def test_heading_is_defined_at_a_local_minimum():
    assert heading_from_force(np.array([0.0, 0.0]), 1.25) == 1.25
    assert heading_from_force(np.array([0.0, 2.0]), 0.0) == pytest.approx(math.pi / 2)


def test_registry_is_read_only_and_complete():
    assert set(PLANNERS) == {"papf", "papf-exact", "apf", "risk-sampling", "papf-velocity", "papf-guided"}
    with pytest.raises(TypeError):
        PLANNERS["mine"] = ClassicAPF  # type: ignore[index]
    with pytest.raises(ValueError, match="unknown planner 'nope'; known: papf, papf-exact, apf, risk-sampling, papf-velocity, papf-guided"):
        make_planner("nope")
    with pytest.raises(ValueError, match="planner 'papf'"):
        make_planner("papf", gain=3)


BAD_PARAMETER = {"papf": ("epsilon", -1.0), "papf-exact": ("eta_p", 0.0), "apf": ("influence_range", -5.0),
                 "risk-sampling": ("horizon", 0.0), "papf-velocity": ("horizon", 0.0),
                 "papf-guided": ("look_ahead", 0.0)}


@pytest.mark.parametrize("name", sorted(PLANNERS))
class TestPlannerConformance:
    """Every registered planner meets the protocol and its promises."""

    def test_meets_the_protocol(self, name):
        assert isinstance(make_planner(name), Planner)

    def test_heads_for_the_goal_without_obstacles(self, name):
        cmd = make_planner(name).command(np.zeros(2), 0.0, np.array([0.0, 10.0]), np.zeros((0, 2)),
                                         np.zeros((0, 2, 2)), np.random.default_rng(0))
        assert isinstance(cmd, Command)
        assert cmd.heading == pytest.approx(math.pi / 2)

    def test_turns_away_from_an_obstacle_ahead(self, name):
        # goal straight east, obstacle slightly north of the line: the command turns south
        cmd = make_planner(name).command(np.zeros(2), 0.0, np.array([30.0, 0.0]), np.array([[5.0, 0.5]]),
                                         np.array([np.eye(2)]), np.random.default_rng(0))
        assert cmd.heading < 0

    def test_never_nan_even_on_top_of_a_certain_obstacle(self, name):
        tight = np.array([[[1e-6, 0.0], [0.0, 1e-6]]])
        planner = make_planner(name)
        for offset in ([0.0, 0.0], [1e-4, 0.0], [4.999, 0.0]):
            cmd = planner.command(np.array(offset), 0.3, np.array([30.0, 30.0]), np.zeros((1, 2)), tight,
                                  np.random.default_rng(1))
            assert math.isfinite(cmd.heading) and np.all(np.isfinite(cmd.force))

    def test_a_nan_estimate_is_a_value_error(self, name):
        # every planner as the PAPF: never a heading from a NaN mean (the APF turned it into 0)
        planner = make_planner(name)
        means = np.array([[5.0, 0.5], [np.nan, 1.0]])
        with pytest.raises(ValueError, match="NaN or infinite"):
            planner.command(np.zeros(2), 0.0, np.array([30.0, 0.0]), means, np.array([np.eye(2)] * 2),
                            np.random.default_rng(0))

    def test_vectorised_over_many_obstacles(self, name):
        rng = np.random.default_rng(2)
        means = rng.uniform(0, 30, (40, 2))
        covs = np.tile(np.eye(2), (40, 1, 1))
        cmd = make_planner(name).command(np.array([15.0, 15.0]), 0.0, np.array([30.0, 30.0]), means, covs, rng)
        assert math.isfinite(cmd.heading)

    def test_rejects_bad_parameters(self, name):
        key, value = BAD_PARAMETER[name]
        with pytest.raises(ValueError, match=key):
            make_planner(name, **{key: value})


def test_papf_reports_the_probabilities_it_used():
    cmd = ProbabilisticAPF().command(np.array([6.0, 6.0]), 0.0, np.array([30.0, 30.0]), O1_MEAN, O1_COV,
                                     np.random.default_rng(0))
    assert cmd.probabilities == pytest.approx(collision_probability(O1_MEAN - [6.0, 6.0], O1_COV, 5.0))


def test_exact_variant_follows_the_negative_gradient_of_eq13():
    planner = ProbabilisticAPF(exact=True)
    position, h = np.array([7.0, 5.0]), 1e-6
    u = lambda pos: -20 * np.log1p(-collision_probability(O1_MEAN - pos, O1_COV, 5.0)[0])  # noqa: E731
    grad_u = np.array([(u(position + [h, 0]) - u(position - [h, 0])) / (2 * h),
                       (u(position + [0, h]) - u(position - [0, h])) / (2 * h)])
    cmd = planner.command(position, 0.0, position, O1_MEAN, O1_COV, np.random.default_rng(0))  # no attraction
    assert cmd.force == pytest.approx(-grad_u, rel=1e-6)


def test_apf_samples_come_from_the_generator():
    planner = ClassicAPF()
    args = (np.array([6.0, 6.0]), 0.0, np.array([30.0, 30.0]), O1_MEAN, O1_COV)
    a = planner.command(*args, np.random.default_rng(5)).heading
    b = planner.command(*args, np.random.default_rng(5)).heading
    c = planner.command(*args, np.random.default_rng(6)).heading
    assert a == b and a != c


def test_holonomic_vehicle_is_eq5():
    state = HolonomicVehicle(speed=1.0).step(VehicleState(0.0, 0.0, 0.0, 1.0), math.pi / 3, 0.1)
    assert (state.x, state.y) == pytest.approx((0.1 * math.cos(math.pi / 3), 0.1 * math.sin(math.pi / 3)))
    assert state.heading == pytest.approx(math.pi / 3)
    with pytest.raises(ValueError, match="speed"):
        HolonomicVehicle(speed=0.0)


def test_unicycle_turns_at_most_its_rate_and_accelerates_within_its_limit():
    from papf.pipeline.vehicles import UnicycleVehicle

    vehicle = UnicycleVehicle(speed=2.0, max_turn_rate=0.5, max_acceleration=1.0)
    state = VehicleState(0.0, 0.0, 0.0, 0.0)
    state = vehicle.step(state, math.pi / 2, 0.1)
    assert state.heading == pytest.approx(0.05) and state.speed == pytest.approx(0.1)
    assert (state.x, state.y) == pytest.approx((0.1 * 0.1 * math.cos(0.05), 0.1 * 0.1 * math.sin(0.05)))
    small = vehicle.step(VehicleState(0.0, 0.0, 0.0, 2.0), 0.01, 0.1)
    assert small.heading == pytest.approx(0.01)  # within the limit: taken at once
    wrap = vehicle.step(VehicleState(0.0, 0.0, math.pi - 0.01, 2.0), -math.pi + 0.01, 0.1)
    assert wrap.heading == pytest.approx(-math.pi + 0.01)  # the short way round
    for kwargs, message in [(dict(speed=0.0), "speed"), (dict(max_turn_rate=-1.0), "max_turn_rate"),
                            (dict(max_acceleration=0.0), "max_acceleration")]:
        with pytest.raises(ValueError, match=message):
            UnicycleVehicle(**kwargs)


def test_a_slow_turning_fast_vehicle_reacts_too_late():
    # the paper's remark, in the closed loop: same planner, the unicycle at 3 m/s that turns
    # at 0.2 rad/s comes closer to the obstacle than the holonomic vehicle at 1 m/s
    from papf.pipeline import get_scenario, run_episode
    from papf.pipeline.vehicles import UnicycleVehicle

    scenario = get_scenario("paper-case1")
    agile = run_episode(scenario, ProbabilisticAPF(), seed=0)
    sluggish = run_episode(scenario, ProbabilisticAPF(), seed=0, vehicle=UnicycleVehicle(speed=3.0, max_turn_rate=0.2))
    assert sluggish.summary["vehicle"] == "unicycle"
    assert sluggish.summary["max_p_any"] > agile.summary["max_p_any"]


def test_risk_sampling_keeps_the_risk_bound_when_it_can():
    from papf.planning.planners import RiskSampling

    planner = RiskSampling(risk_bound=0.05)
    means, covs = np.array([[6.0, 0.0]]), np.array([np.eye(2)])
    cmd = planner.command(np.zeros(2), 0.0, np.array([30.0, 0.0]), means, covs, np.random.default_rng(0))
    assert abs(cmd.heading) > 0.3  # straight on is too risky
    future = 3.0 * np.array([np.cos(cmd.heading), np.sin(cmd.heading)])
    assert collision_probability(means - future, covs, 5.0)[0] <= 0.05
    clear = planner.command(np.zeros(2), 0.0, np.array([30.0, 0.0]), np.array([[0.0, 20.0]]), covs,
                            np.random.default_rng(0))
    assert clear.heading == pytest.approx(0.0)  # nothing in the way: straight at the goal
    for kwargs, message in [(dict(horizon=0.0), "horizon"), (dict(risk_bound=1.5), "risk_bound"),
                            (dict(candidates=2), "candidates")]:
        with pytest.raises(ValueError, match=message):
            RiskSampling(**kwargs)


def test_the_compiled_papf_step_gives_the_bits_of_the_numpy_step():
    # risk_and_complement and paper_field against two collision_probability calls, the
    # NumPy paper_repulsion and a NumPy sum, on cases of the whole domain (some taken by the
    # general method, some with p > 1/2 where q is its own integral)
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from references import numpy_papf_command, random_cases, two_call_papf

    from papf.planning.collision import collision_probability_gradient, risk_and_complement, risk_and_gradient

    rng = np.random.default_rng(5)
    planner = ProbabilisticAPF()
    two_calls = two_call_papf()
    general_cases = high = 0
    for _ in range(300):
        k = int(rng.integers(1, 6))
        mu, cov, radius = random_cases(rng, k, max_condition=1e3, radius_range=(0.1, 30.0))
        cov = 0.5 * (cov + cov.transpose(0, 2, 1))
        position = rng.normal(size=2) * 3
        means = mu + position
        for r in (float(radius[0]), planner.safety_radius):
            p, q = risk_and_complement(means - position, cov, r)
            want_p = collision_probability(means - position, cov, r)
            want_q = 1.0 - want_p
            big = want_p > 0.5
            if big.any():
                want_q[big] = collision_probability((means - position)[big], cov[big], r, complement=True)
            np.testing.assert_array_equal(p, want_p)
            np.testing.assert_array_equal(q, want_q)
            p, q, grad = risk_and_gradient(means - position, cov, r)
            np.testing.assert_array_equal(p, want_p)
            np.testing.assert_array_equal(q, want_q)
            np.testing.assert_array_equal(grad, collision_probability_gradient(means - position, cov, r))
            high += int(big.sum())
        got = planner.command(position, 0.3, np.array([30.0, 30.0]), means, cov, None)
        want = numpy_papf_command(planner, position, 0.3, np.array([30.0, 30.0]), means, cov)
        np.testing.assert_array_equal(got.force, want.force)
        np.testing.assert_array_equal(got.probabilities, want.probabilities)
        assert got.heading == want.heading
        # the fused step (one compiled call) against the two calls it replaced, and on
        # estimates that are not C-ordered (the two calls' path)
        two = two_calls.command(position, 0.3, np.array([30.0, 30.0]), means, cov, None)
        strided = planner.command(position, 0.3, [30.0, 30.0], np.hstack([means, means])[:, :2],
                                  np.asfortranarray(cov), None)
        for other in (two, strided):
            np.testing.assert_array_equal(got.force, other.force)
            np.testing.assert_array_equal(got.probabilities, other.probabilities)
        eig = np.linalg.eigvalsh(cov)
        general_cases += int(np.sum(eig[:, 1] > 50 * eig[:, 0]))
    assert general_cases > 50 and high > 50  # both branches were met


@pytest.mark.parametrize("means, covs, message", [
    (np.array([[np.nan, 1.0]]), O1_COV, "mu_rel holds NaN"),
    (O1_MEAN, np.array([[[1.0, 2.0], [2.0, 1.0]]]), "cov is not positive definite"),
    (O1_MEAN, np.array([[[1.0, 0.5], [0.2, 1.0]]]), "cov is not symmetric"),
])
@pytest.mark.parametrize("exact", [False, True])
def test_the_compiled_papf_step_names_a_bad_estimate(means, covs, message, exact):
    with pytest.raises(ValueError, match=message):
        ProbabilisticAPF(exact=exact).command(np.zeros(2), 0.0, np.array([30.0, 30.0]), means, covs, None)


@pytest.mark.parametrize("exact", [False, True])
def test_the_compiled_papf_step_refuses_a_case_beyond_the_certified_domain(exact):
    # R/σ_minor > 1e5: the general method's limit, as for collision_probability
    cov = np.array([[[1e-12, 0.0], [0.0, 1.0]]])
    with pytest.raises(ValueError, match="certified"):
        ProbabilisticAPF(exact=exact).command(np.zeros(2), 0.0, np.array([30.0, 30.0]), np.array([[0.5, 0.0]]), cov, None)


def test_the_fans_first_bounded_heading_is_the_whole_fans():
    # heading by heading, stopping at the first within δ, against the bound of the whole
    # fan in NumPy (tests/references.py): the same heading on static and moving fans of up
    # to 30 obstacles, and the same bounds bit for bit (the heading moves with δ set at them)
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from references import whole_fan_first_bounded

    from papf.planning.point_risk import first_bounded_heading, probability_bound

    rng = np.random.default_rng(5)
    reached = set()
    for trial in range(600):
        n, C, H = int(rng.integers(1, 31)), 36, 6
        position = rng.uniform(0, 30, 2)
        headings = rng.uniform(-np.pi, np.pi) + np.linspace(-np.pi, np.pi, C, endpoint=False)
        direction = np.stack([np.cos(headings), np.sin(headings)], axis=-1)
        steps = rng.uniform(0.5, 2.0) * np.arange(1, H + 1) / H * 3.0
        T = H if trial % 2 else 1
        ahead = position + rng.normal(size=(T, n, 2)) * rng.uniform(2, 15)
        a = rng.normal(size=(T, n, 2, 2)) * rng.uniform(0.05, 2.0)
        spread = a @ np.swapaxes(a, -1, -2) + 0.01 * np.eye(2)
        future = position + steps[None, :, None] * direction[:, None, :]
        bounds = 1.0 - np.prod(1.0 - probability_bound(ahead[None] - future[:, :, None, :], spread[None], 5.0),
                               axis=-1).min(axis=-1)
        for delta in (0.05, float(rng.choice(bounds))):  # δ set at one of the bounds: equality decides
            got = first_bounded_heading(position, steps, direction, ahead, spread, 5.0, delta)
            assert got == whole_fan_first_bounded(position, steps, direction, ahead, spread, 5.0, delta), (trial, delta)
            reached.add(min(got, 2) if got < C else "none")
    assert reached == {0, 1, 2, "none"}


def test_risk_sampling_settled_by_the_bound_chooses_the_heading_of_every_heading_computed():
    # the first heading whose upper bound (point_risk.first_bounded_heading) is within δ is
    # taken without eq. (12); against the step that computes every heading
    # (tests/references.py), on static and moving estimates, in free space and among
    # obstacles, where no heading is admissible too
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from references import every_heading_risk_sampling

    from papf.planning.planners import RiskSampling
    from papf.planning.point_risk import probability_bound

    rng = np.random.default_rng(21)
    chosen_without = 0
    for trial in range(300):
        delta = float(rng.choice([0.01, 0.05, 0.3]))
        planner, peer = RiskSampling(risk_bound=delta), every_heading_risk_sampling(risk_bound=delta)
        n = int(rng.integers(1, 12))
        position = rng.uniform(0, 30, 2)
        means = position + rng.normal(size=(n, 2)) * rng.uniform(2, 12)
        a = rng.normal(size=(n, 2, 2)) * rng.uniform(0.1, 2.0)
        covs = a @ np.swapaxes(a, 1, 2) + 0.01 * np.eye(2)
        extra = {}
        if trial % 3 == 0:
            extra = dict(velocities=rng.normal(size=(n, 2)), velocity_covs=np.tile(np.eye(2) * 0.02, (n, 1, 1)),
                         cross_covs=np.zeros((n, 2, 2)), own_speed=1.0)
        goal = rng.uniform(0, 30, 2)
        got = planner.command(position, 0.0, goal, means, covs, None, **extra)
        want = peer.command(position, 0.0, goal, means, covs, None, **extra)
        assert got.heading == want.heading
        np.testing.assert_array_equal(got.force, want.force)
        np.testing.assert_array_equal(got.probabilities, want.probabilities)
        chosen_without += got.heading == float(np.arctan2(*(goal - position)[::-1]))
    assert chosen_without > 30  # the goal heading itself was taken in many steps
    # the bound bounds eq. (12)
    mu = rng.normal(size=(5000, 2)) * 8
    a = rng.normal(size=(5000, 2, 2))
    cov = a @ np.swapaxes(a, 1, 2) + 0.05 * np.eye(2)
    assert np.all(probability_bound(mu, cov, 5.0) >= collision_probability(mu, cov, 5.0))


def test_check_estimates_names_a_position_or_goal_that_is_not_two_finite_numbers():
    # the float (2,) arrays of every step take a scalar path; anything else NumPy's
    from papf.planning.validation import check_estimates

    means, covs = np.array([[5.0, 5.0]]), np.eye(2)[None]
    check_estimates(np.zeros(2), [30.0, 30.0], means, covs)  # a list goal is fine
    check_estimates(np.zeros(2, np.float32), np.ones(2), means, covs)
    for position, goal, name in ((np.array([np.nan, 0.0]), np.ones(2), "position"),
                                 (np.zeros(2), np.array([0.0, np.inf]), "goal"),
                                 (np.zeros(3), np.ones(2), "position"), ([0.0, float("nan")], np.ones(2), "position"),
                                 (np.zeros(2), np.array([1.0, -np.inf], np.float32), "goal")):
        with pytest.raises(ValueError, match=f"^{name} must be two finite numbers"):
            check_estimates(position, goal, means, covs)
