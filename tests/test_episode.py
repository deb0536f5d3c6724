"""Scenarios and the closed loop, and the paper's two cases end to end."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from papf.experiments.paper import compare, run_paper
from papf.pipeline import ObstaclePrior, Scenario, get_scenario, run_episode
from papf.pipeline.scenarios import PAPER_GOAL, PAPER_START, PRINTED_O3_COVARIANCE
from papf.planning.planners import ClassicAPF, ProbabilisticAPF

SUMMARY_COLUMNS = {"scenario", "planner", "seed", "outcome", "time_to_goal_s", "path_length_m", "max_p_any",
                   "mean_p_any", "integrated_risk_s", "heading_variation_rad"}


def test_paper_scenarios_are_as_assumed():
    case1, case2 = get_scenario("paper-case1"), get_scenario("paper-case2")
    assert case1.start == PAPER_START == (0.0, 0.0) and case1.goal == PAPER_GOAL == (30.0, 30.0)
    assert len(case1.obstacles) == 1 and len(case2.obstacles) == 3
    assert case2.obstacles[2].cov == ((3.6, -1.2), (-1.2, 2.4))  # O3 corrected as in docs/paper-notes.md


def test_printed_o3_covariance_is_rejected():
    with pytest.raises(ValueError, match="obstacle cov is not symmetric"):
        ObstaclePrior((20.0, 28.0), PRINTED_O3_COVARIANCE)


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(ValueError, match="known: apf-trap, crossing, head-on, mixed, overtaking, paper-case1, paper-case2"):
        get_scenario("case3")


@pytest.mark.parametrize("field, value, message", [
    ("start", (0.0, 0.0, 1.0), r"start must have shape"),
    ("danger_radius", 0.0, "danger_radius"),
    ("max_steps", 0, "max_steps"),
])
def test_scenario_validation(field, value, message):
    kwargs = dict(name="x", start=(0.0, 0.0), goal=(1.0, 1.0), obstacles=()) | {field: value}
    with pytest.raises(ValueError, match=message):
        Scenario(**kwargs)


def test_one_call_runs_one_episode_and_returns_both_tables():
    episode = run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=0)
    assert isinstance(episode.steps, pd.DataFrame)
    assert {"t", "x", "y", "heading", "p_1", "p_2", "p_3", "p_any", "force_x", "force_y"} <= set(episode.steps)
    assert SUMMARY_COLUMNS <= set(episode.summary)
    assert episode.summary["outcome"] == "reached"
    last = episode.steps.iloc[-1]
    assert np.hypot(last.x - 30, last.y - 30) <= 0.5
    p = episode.steps[["p_1", "p_2", "p_3"]].to_numpy()
    assert episode.steps["p_any"].to_numpy() == pytest.approx(1 - np.prod(1 - p, axis=1))
    assert episode.summary["time_to_goal_s"] == pytest.approx(episode.steps["t"].iloc[-1])
    assert episode.summary["integrated_risk_s"] == pytest.approx(episode.steps["p_any"].iloc[:-1].sum() * 0.1)


def test_timeout_when_the_step_limit_is_reached():
    episode = run_episode(get_scenario("paper-case1"), ProbabilisticAPF(), seed=0, max_steps=50)
    assert episode.summary["outcome"] == "timeout" and np.isnan(episode.summary["time_to_goal_s"])
    assert len(episode.steps) == 51


def test_same_seed_same_table_and_seed_must_be_given():
    a = run_episode(get_scenario("paper-case1"), ClassicAPF(), seed=3).steps
    b = run_episode(get_scenario("paper-case1"), ClassicAPF(), seed=3).steps
    c = run_episode(get_scenario("paper-case1"), ClassicAPF(), seed=4).steps
    pd.testing.assert_frame_equal(a, b)
    assert not a.equals(c)
    with pytest.raises(ValueError, match="seed"):
        run_episode(get_scenario("paper-case1"), ClassicAPF(), seed=None)
    with pytest.raises(ValueError, match="dt"):
        run_episode(get_scenario("paper-case1"), ClassicAPF(), seed=1, dt=0.0)


def test_paper_claims_reproduced():
    # PAPF reaches the goal in both cases with a peak p_any well below APF's, and APF's
    # peak is at least 0.25 (the paper reports about 0.4 and 0.55)
    table = compare(run_paper(apf_seeds=20).runs).set_index(["scenario", "planner"])
    for case in ("paper-case1", "paper-case2"):
        papf, apf = table.loc[(case, "papf")], table.loc[(case, "apf")]
        assert papf["reached"] == 1.0
        assert apf["runs"] == 20
        assert apf["max_p_any_min"] >= 0.25
        assert papf["max_p_any_max"] < 0.5 * apf["max_p_any_median"]
        assert papf["heading_variation_rad"] < apf["heading_variation_rad"] / 5  # smooth vs fluctuating


def test_outcome_labels():
    from papf.pipeline.outcomes import OutcomeRules
    from papf.planning.planners import ClassicAPF

    trap = get_scenario("apf-trap")
    # the classic APF's local minimum holds it although it samples the obstacles afresh
    # each step, and holds the PAPF too
    for seed in range(5):
        episode = run_episode(trap, ClassicAPF(), seed=seed)
        assert episode.summary["outcome"] == "stuck"
        assert episode.steps["x"].iloc[-1] < 15.0 - 5.0 and abs(episode.steps["y"].iloc[-1]) < 1.0
    assert run_episode(trap, ProbabilisticAPF(), seed=0).summary["outcome"] == "stuck"
    wall = Scenario("wall", (0.0, 0.0), (30.0, 0.0),
                    (ObstaclePrior((5.0, 0.0), ((1.0, 0.0), (0.0, 1.0)), truth=(5.0, 0.0)),))
    from papf.planning.planners import Command

    class Blind:  # ignores every obstacle
        name = "blind"

        def command(self, position, heading, goal, means, covs, rng):
            return Command(0.0, np.array([1.0, 0.0]))

    collided = run_episode(wall, Blind(), seed=0)
    assert collided.summary["outcome"] == "collided" and collided.summary["steps"] == 40  # ends at 1 m
    assert collided.summary["collided"] and not run_episode(wall, ProbabilisticAPF(), seed=0).summary["collided"]

    rules = OutcomeRules(window_s=1.0)
    flipping = np.tile([0.0, 1.0], 30)
    assert rules.classify(reached=False, collided=False, goal_distance=np.linspace(30, 10, 60),
                          command=flipping, dt=0.1) == "oscillating"
    assert rules.classify(reached=False, collided=False, goal_distance=np.linspace(30, 10, 60),
                          command=np.zeros(60), dt=0.1) == "timeout"
    with pytest.raises(ValueError, match="window_s"):
        OutcomeRules(window_s=0.0)


def test_the_steps_table_is_made_only_when_asked_for_and_then_once():
    # a grid that keeps no steps never pays for the table; the row is made from the arrays
    ep = run_episode(get_scenario("paper-case1"), ProbabilisticAPF(), seed=0, max_steps=30)
    assert "steps" not in ep.__dict__
    steps = ep.steps
    assert ep.steps is steps and len(steps) == ep.summary["steps"] + 1
    gap = np.hypot(steps.filter(like="truth_x_").to_numpy() - steps[["x"]].to_numpy(),
                   steps.filter(like="truth_y_").to_numpy() - steps[["y"]].to_numpy())
    assert ep.summary["min_clearance_m"] == gap.min()


def test_nearest_squared_is_the_least_squared_distance():
    from papf.pipeline.world import nearest_squared

    rng = np.random.default_rng(3)
    points = rng.normal(size=(7, 2)) * 10
    assert nearest_squared(points, 1.5, -2.0) == np.min(np.sum((points - [1.5, -2.0]) ** 2, axis=1))
    assert nearest_squared(np.empty((0, 2)), 0.0, 0.0) == np.inf


def test_the_stacked_step_arrays_are_those_of_one_step_at_a_time():
    # step_arrays stacks a span's p_i and takes the union risk a column at a time; the
    # per-step form it replaced (tests/references.py) gives the same bits, on an oracle
    # episode and on tracked ones whose estimates change and whose track count varies
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from references import step_arrays_per_step

    from papf.pipeline import evaluation
    from papf.tracking import make_tracker

    episodes = [run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=0),
                run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=1, tracker=make_tracker("ekf", start="measurement"),
                            max_steps=200),
                run_episode(get_scenario("paper-case1"), ClassicAPF(), seed=2, tracker=make_tracker("ukf"),
                            max_steps=200)]
    varied = 0
    for episode in episodes:
        rec = episode.recording
        got, want = evaluation.step_arrays(rec, episode.spans), step_arrays_per_step(rec, episode.spans)
        for name in ("est", "est_cov", "p", "tracks", "p_any"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        varied += len({len(p) for p in rec.p}) > 1
    assert varied  # a tracked run handed the planner a changing number of estimates
