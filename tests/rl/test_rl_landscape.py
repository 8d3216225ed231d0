"""Gaits measured under several swing definitions at once, on changed fish, and scored."""

import numpy as np
import pytest

from nacpg_cosim.rl.landscape import Fish, ScoredGaits, fish_values, measure_gaits
from nacpg_cosim.rl.reward import GaitReward
from nacpg_cosim.rl.swim import PAPER_INITIAL_GAIT, FishSwim, SwingDefinition

INITIAL = np.array(PAPER_INITIAL_GAIT)
DEFINITIONS = (SwingDefinition("head"), SwingDefinition("world"), SwingDefinition("world", "nose"))


def test_one_swim_read_every_way_agrees_with_the_envs_own_measurement(swim):
    speed, head, world, nose = measure_gaits(swim, Fish(definitions=DEFINITIONS), [INITIAL])[0]
    swim.restart(INITIAL)
    env_reading = swim.settle_and_measure(5.0, 2)  # how the env measures its reset today
    assert speed == pytest.approx(env_reading.speed, rel=1e-12)
    assert world == pytest.approx(env_reading.lateral_swing, rel=1e-12)
    swim.restart(INITIAL)
    assert head == pytest.approx(swim.settle_and_measure(5.0, 2, swing_frame="head").lateral_swing, rel=1e-12)
    # the fish's figures (components/fish_fmu/README.md): 0.30 m/s, 0.125 m/s at the centre of mass,
    # 0.53 m/s at the nose; the head frame turns with the head's 33 deg of yaw and reads less
    assert speed == pytest.approx(0.297, abs=0.005) and world == pytest.approx(0.125, abs=0.005)
    assert nose == pytest.approx(0.526, abs=0.01) and head < 0.8 * world


def test_a_changed_fish_is_swum_with_its_own_start_values(fmu_dir):
    slim = FishSwim(fmu_dir=fmu_dir, fish_values={"head.width": 0.081})
    try:
        fish = Fish(fish_values({"head.width": 0.081}), DEFINITIONS[:1])
        speed = measure_gaits(slim, fish, [INITIAL])[0][0]
        assert slim.value("head.width") == pytest.approx(0.081)
        slim.restart(INITIAL)  # kept over restarts
        assert slim.value("head.width") == pytest.approx(0.081)
    finally:
        slim.close()
    default = FishSwim(fmu_dir=fmu_dir)
    try:
        default_speed = measure_gaits(default, Fish(definitions=DEFINITIONS[:1]), [INITIAL])[0][0]
    finally:
        default.close()
    assert speed / default_speed - 1 > 0.02  # a slimmer head yaws more freely forward


def test_scored_gaits_are_swum_as_projected_and_scored_by_the_definition_asked(swim):
    fish = Fish(definitions=DEFINITIONS[:2])
    reward = GaitReward.at_paper_scale(0.3, 0.095)
    scored = ScoredGaits(lambda gaits: measure_gaits(swim, fish, gaits), reward, 7.0,
                         lambda gait: np.concatenate([np.sort(gait[:4]), gait[4:]]))
    unsorted = INITIAL[[3, 2, 1, 0, 4, 5, 6]]
    (score,) = scored([unsorted])
    assert np.array_equal(score.parameters, INITIAL) and score.simulated_time == 7.0
    (gait, row), = scored.measured
    assert score.reward == pytest.approx(reward(row[0], row[1]))
    assert score.reward == pytest.approx(200 * row[0] ** 2 - 24 * row[1] / 0.095)
    by_world = ScoredGaits(lambda gaits: measure_gaits(swim, fish, gaits), reward, 7.0, np.copy, definition=1)
    assert by_world([INITIAL])[0].reward == pytest.approx(reward(row[0], row[2]))
    assert row[2] > row[1]  # the two readings differ, so the scores do
