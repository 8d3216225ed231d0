"""The paper-scale reward and its guard, on numbers and on the co-simulated fish."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.rl.landscape import Fish, measure_gaits
from nacpg_cosim.rl.reward import PAPER_INITIAL_SPEED, PAPER_INITIAL_SWING, GaitReward
from nacpg_cosim.rl.swim import PAPER_INITIAL_GAIT, SwingDefinition

speeds = st.floats(0.01, 1.0)
swings = st.floats(0.001, 1.0)


def test_the_raw_reward_is_the_papers_equation_18():
    reward = GaitReward()
    assert reward(0.3, 0.12) == pytest.approx(200 * 0.09 - 100 * 0.12)
    assert reward(-0.01, 0.0) == -100.0  # the paper's rule: a negative speed is penalised
    assert reward(np.array([0.3, -0.1]), np.array([0.1, 0.1])) == pytest.approx([8.0, -100.0])


@given(initial_speed=speeds, initial_swing=swings)
def test_the_paper_scale_scores_any_initial_gait_at_200_v0_squared_minus_24(initial_speed, initial_swing):
    reward = GaitReward.at_paper_scale(initial_speed, initial_swing)
    assert reward(initial_speed, initial_swing) == pytest.approx(200 * initial_speed ** 2 - 24, abs=1e-9)
    speed_term, swing_term = reward.terms(initial_speed, initial_swing)
    assert swing_term == pytest.approx(-100 * PAPER_INITIAL_SWING)
    # the paper's own fish: its -6.0
    paper = GaitReward.at_paper_scale(PAPER_INITIAL_SPEED, PAPER_INITIAL_SWING)
    assert paper(PAPER_INITIAL_SPEED, PAPER_INITIAL_SWING) == pytest.approx(-6.0)


@given(initial_speed=speeds, initial_swing=swings, fraction=st.floats(0.0, 0.4999),
       swing=st.floats(0.0, 10.0))
def test_not_swimming_never_beats_the_initial_gait(initial_speed, initial_swing, fraction, swing):
    reward = GaitReward.at_paper_scale(initial_speed, initial_swing)
    for speed in (fraction * initial_speed, -fraction * initial_speed):
        assert not reward.swims(speed)
        assert reward(speed, swing) < reward(initial_speed, initial_swing)


@given(speed=speeds, level=st.floats(-50, 50))
def test_iso_lines_hold_the_reward_they_are_drawn_for(speed, level):
    reward = GaitReward.at_paper_scale(0.3, 0.095)
    assert reward.terms(speed, reward.iso_swing(level, speed))[0] + reward.terms(
        speed, reward.iso_swing(level, speed))[1] == pytest.approx(level, abs=1e-9)


@pytest.mark.parametrize("arguments, message", [
    ({"swing_scale": 0.0}, "swing_scale = 0.0 must be a finite number > 0"),
    ({"speed_weight": -1.0}, "speed_weight = -1.0 must be a finite number >= 0"),
    ({"speed_floor": math.nan}, "speed_floor = nan must be a finite number >= 0"),
])
def test_bad_weights_are_refused_by_name(arguments, message):
    with pytest.raises(ValueError, match=message):
        GaitReward(**arguments)
    with pytest.raises(ValueError, match="initial_swing = 0.0 must be"):
        GaitReward.at_paper_scale(0.3, 0.0)


def test_on_this_fish_the_initial_gait_scores_200_v0_squared_minus_24(swim):
    fish = Fish(definitions=(SwingDefinition("head"), SwingDefinition("world")))
    speed, head, world = measure_gaits(swim, fish, [np.array(PAPER_INITIAL_GAIT)])[0]
    assert 0.28 < speed < 0.31 and 0.08 < head < 0.11 < world < 0.14  # the fish's own V0, V_range
    for swing in (head, world):
        reward = GaitReward.at_paper_scale(speed, swing)
        assert reward(speed, swing) == pytest.approx(200 * speed ** 2 - 24)


@settings(max_examples=12, deadline=None)
@given(amplitudes=st.lists(st.floats(0.0, 1.5), min_size=4, max_size=4),
       lags=st.lists(st.floats(0.0, 60.0), min_size=3, max_size=3))
def test_on_this_fish_a_gait_that_barely_flaps_never_beats_the_initial_gait(swim, amplitudes, lags):
    fish = Fish(definitions=(SwingDefinition("head"),))
    initial, still = measure_gaits(swim, fish, [np.array(PAPER_INITIAL_GAIT),
                                                np.radians(sorted(amplitudes) + lags)])
    reward = GaitReward.at_paper_scale(initial[0], initial[1])
    assert still[0] < 0.1 and still[1] < 0.02  # a fish that hardly swims and hardly sways ...
    assert reward(*initial) == pytest.approx(200 * initial[0] ** 2 - 24)
    assert reward(*still) < reward(*initial)  # ... scores below the initial gait
    # the paper's literal rule (only a negative speed is penalised) is no guard: a stopped fish's
    # speed is a few um/s of either sign, and forwards it would beat the initial gait
    assert GaitReward(swing_scale=reward.swing_scale)(abs(still[0]), still[1]) > reward(*initial)
