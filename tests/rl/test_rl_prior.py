"""The paper's prior knowledge: amplitudes non-decreasing head to tail, lags positive."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nacpg_cosim.rl.prior import follows_prior, prior_violation, project_to_prior, sample_prior_gaits, step_gait
from nacpg_cosim.rl.swim import PAPER_INITIAL_GAIT

STEP, LOW, HIGH = math.radians(5), 0.0, math.radians(60)


def deg(*values):
    return np.radians(values)


def test_the_initial_gait_keeps_the_rule_and_a_dqn_gait_of_today_breaks_it():
    assert follows_prior(PAPER_INITIAL_GAIT)
    broken = deg(40, 15, 60, 45, 30, 15, 15)
    assert not follows_prior(broken)
    assert prior_violation(broken) == pytest.approx(math.radians(25 + 15))
    assert prior_violation(deg(10, 15, 20, 25, 30, -5, 15)) == pytest.approx(math.radians(5))


def test_an_action_that_would_break_the_rule_leaves_the_gait_unchanged():
    gait = np.array(PAPER_INITIAL_GAIT)
    lowered = step_gait(gait, 1, -STEP, LOW, HIGH)  # A_2 15 -> 10: equal to A_1 is allowed
    assert np.degrees(lowered[:4]) == pytest.approx([10, 10, 20, 25])
    refused = step_gait(lowered, 1, -STEP, LOW, HIGH)  # A_2 10 -> 5 < A_1: refused
    assert np.array_equal(refused, lowered) and refused is not lowered
    assert np.degrees(step_gait(lowered, 1, -STEP, LOW, HIGH, prior=False)[1]) == pytest.approx(5)
    assert np.degrees(step_gait(gait, 3, math.radians(40), LOW, HIGH)[3]) == pytest.approx(60)  # clipped


@given(actions=st.lists(st.tuples(st.integers(0, 6), st.sampled_from([-1.0, 1.0])), max_size=60))
def test_any_walk_of_actions_from_the_initial_gait_keeps_the_rule(actions):
    gait = np.array(PAPER_INITIAL_GAIT)
    for index, sign in actions:
        stepped = step_gait(gait, index, sign * STEP, LOW, HIGH)
        assert follows_prior(stepped)
        assert np.all((stepped >= LOW) & (stepped <= HIGH))
        changed = np.flatnonzero(stepped != gait)
        assert set(changed) <= {index}  # one parameter or none ...
        assert abs(stepped[index] - gait[index]) <= STEP + 1e-12  # ... by at most one step
        gait = stepped


def test_a_start_that_breaks_the_rule_is_not_frozen():
    gait = deg(40, 15, 60, 45, 30, 15, 15)
    mended = step_gait(gait, 1, STEP, LOW, HIGH)  # A_2 up: breaks it less, taken
    assert np.degrees(mended[1]) == pytest.approx(20)
    assert np.array_equal(step_gait(gait, 1, -STEP, LOW, HIGH), gait)  # breaks it more: refused


def test_sampled_gaits_are_uniform_over_the_rules_part_of_the_box():
    gaits = sample_prior_gaits(np.random.default_rng(1), 20000, LOW, HIGH)
    assert all(follows_prior(gait) for gait in gaits[:2000])
    assert gaits.min() >= LOW and gaits.max() <= HIGH
    # sorted uniforms are order statistics: E[A_k] = k/5 of the range, the lags stay uniform
    assert np.degrees(gaits.mean(axis=0)) == pytest.approx([12, 24, 36, 48, 30, 30, 30], abs=0.6)


@given(st.lists(st.floats(-2.0, 2.0), min_size=7, max_size=7))
def test_a_projected_gait_keeps_the_rule_and_the_box_and_a_kept_one_is_unchanged(values):
    projected = project_to_prior(np.array(values), LOW, HIGH)
    assert follows_prior(projected)
    assert projected.min() >= LOW and projected.max() <= HIGH
    clipped = np.clip(values, LOW, HIGH)
    assert sorted(projected[:4]) == sorted(clipped[:4])  # the same amplitudes, in the rule's order
    np.testing.assert_array_equal(project_to_prior(projected, LOW, HIGH), projected)
