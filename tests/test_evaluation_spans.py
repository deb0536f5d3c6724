"""The evaluation's compiled loops over an episode's spans (papf.pipeline.spans) against
the Python loops they replaced (tests/references.py): the same pairs, the same per-step
arrays and the same tracking metrics, bit for bit; and the compiled assignment against
SciPy's, tie for tie."""

from __future__ import annotations

import numpy as np
import pytest
from references import python_paired_spans, python_step_arrays, python_tracking_metrics
from scipy.optimize import linear_sum_assignment

from papf.pipeline import evaluation, get_scenario, run_episode
from papf.pipeline.assignment import least_cost_assignment
from papf.pipeline.families import FAMILIES
from papf.planning.planners import ClassicAPF, ProbabilisticAPF
from papf.tracking import RangeBearingSensor, make_tracker


def test_the_assignment_is_scipys_tie_for_tie():
    rng = np.random.default_rng(0)
    for t in range(30000):
        rows, cols = rng.integers(0, 8, 2)
        if t % 3 == 0:  # integer costs: many optimal assignments, SciPy's choice among them
            cost = rng.integers(0, 3, (rows, cols)).astype(float)
        elif t % 3 == 1:
            cost = rng.normal(size=(rows, cols))
        else:  # OSPA's capped costs: ties at the cut-off
            cost = np.minimum(rng.uniform(0, 8, (rows, cols)), 5.0) ** 2
        want, got = linear_sum_assignment(cost), least_cost_assignment(cost)
        assert np.array_equal(want[0], got[0]) and np.array_equal(want[1], got[1]), cost


def _episodes():
    moving = FAMILIES["random-moving"]().draw(np.random.default_rng(4))
    cluttered = RangeBearingSensor(clutter_rate=10.0, detection_probability=0.7)
    return [
        run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=0),  # the oracle: one span
        run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=1, tracker=make_tracker("ekf")),
        run_episode(get_scenario("paper-case1"), ClassicAPF(), seed=2, tracker=make_tracker("ukf"), max_steps=300),
        # tracks started from detections: spans with no estimates, then with false and broken tracks
        run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=3, sensor=cluttered,
                    tracker=make_tracker("ekf", start="measurement"), max_steps=400),
        run_episode(get_scenario("crossing"), ProbabilisticAPF(), seed=5, tracker=make_tracker("ekf")),  # moving truth
        run_episode(get_scenario("crossing"), ProbabilisticAPF(), seed=6),  # the oracle of moving obstacles
        run_episode(moving, ProbabilisticAPF(), seed=7, tracker=make_tracker("ekf", start="measurement")),
    ]


@pytest.fixture(scope="module")
def episodes():
    return _episodes()


def test_the_compiled_span_loops_give_the_python_loops_bits(episodes):
    seen = {"empty": 0, "false": 0, "breaks": 0, "moving": 0}
    for episode in episodes:
        rec = episode.recording
        packed, before = evaluation.paired_spans(rec), python_paired_spans(rec)
        assert len(packed) == len(before) and list(packed) == before
        got, want = evaluation.step_arrays(rec, packed), python_step_arrays(rec, before)
        for name in ("est", "est_cov", "p", "tracks", "p_any"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        metrics, metrics_before = evaluation.tracking_metrics(rec, packed), python_tracking_metrics(rec, before)
        assert metrics == metrics_before  # the floats too: the same sums in the same order
        seen["empty"] += any(not e.confirmed.any() for _, _, e, _ in before)
        seen["false"] += metrics["false_tracks"] > 0
        seen["breaks"] += metrics["track_breaks"] > 0
        seen["moving"] += not np.all(rec.truth[:rec.rows] == rec.truth[0])
    assert all(seen.values()), seen  # the episodes reach every branch


def test_the_packed_spans_read_as_the_list_they_replaced(episodes):
    packed = evaluation.paired_spans(episodes[1].recording)
    assert packed[-1] == list(packed)[-1] and packed[0][0] == 0 and packed[-1][1] == episodes[1].recording.rows
    with pytest.raises(IndexError, match="span 1501 of 1501"):
        packed[len(packed)]
