"""nacpg/FishSwim-v1 on the real co-simulation: spaces, clipping, the prior rule, the paper-scale
reward and its floor, a changed fish, episode end, reset, faults, both env checkers on the
default env, the literal reading as v0, and the reset to the best gait (a wrapper)."""

from __future__ import annotations

import logging
import math
import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from rl_fixtures import TINY_ENV, deg, diverging_scenario
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from nacpg_cosim import rl  # noqa: F401  (registers the env)
from nacpg_cosim.orchestration.fmi import instance_logger
from nacpg_cosim.rl import LITERAL_READING
from nacpg_cosim.rl import swim as swim_module
from nacpg_cosim.rl.env import NOOP, NacpgFishEnv, action_meaning
from nacpg_cosim.rl.reward import PAPER_INITIAL_SWING
from nacpg_cosim.rl.swim import FISH, PAPER_INITIAL_GAIT, GaitMeasurement
from nacpg_cosim.rl.wrappers import ResetToBestGait

pytestmark = pytest.mark.integration

A_1_UP, A_1_DOWN, A_2_DOWN, DPHI_1_UP, DPHI_1_DOWN = 0, 1, 3, 8, 9


@pytest.fixture
def make(fmu_dir):
    """``gym.make`` of the tiny env (3 actions an episode), with these arguments."""
    envs = []

    def factory(**kwargs):
        env = gym.make("nacpg/FishSwim-v1", fmu_dir=fmu_dir, **{**TINY_ENV, **kwargs})
        envs.append(env)
        return env

    yield factory
    for env in envs:
        env.close()


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_both_env_checkers_pass_on_the_default_env_without_a_warning(fmu_dir, render_mode):
    """The registered defaults, only the FMU folder given (and the render mode); gymnasium's
    checker compares two seeded runs, re-makes the env in every render mode and renders."""
    env = gym.make("nacpg/FishSwim-v1", fmu_dir=fmu_dir, render_mode=render_mode)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            gymnasium_check_env(env.unwrapped)
            sb3_check_env(env.unwrapped)  # its defaults: no render check (gymnasium's has one)
    finally:
        env.close()


def test_registered_id_builds_the_env_with_a_time_limit_of_30_actions(fmu_dir):
    env = gym.make("nacpg/FishSwim-v1", fmu_dir=fmu_dir)
    try:
        assert isinstance(env.unwrapped, NacpgFishEnv)
        assert isinstance(env, gym.wrappers.TimeLimit) and env.spec.max_episode_steps == 30
    finally:
        env.close()


def test_spaces_and_action_meanings(make):
    env = make()
    assert env.action_space == gym.spaces.Discrete(15)
    assert env.observation_space.shape == (8,)
    np.testing.assert_allclose(env.observation_space.high[:7], 60.0)
    np.testing.assert_allclose(env.observation_space.low[:7], 0.0)
    assert [action_meaning(a) for a in (0, 1, 7, 8, 13, 14)] == [
        "+A_1", "-A_1", "-A_4", "+dphi_1", "-dphi_3", "no-op"]


def test_actions_step_one_parameter_and_clip_to_the_box(make):
    env = make(amplitude_step=math.radians(5), lag_step=math.radians(4), prior=False)
    env.reset(options={"parameters": deg(58, 15, 20, 25, 2, 15, 15)})
    observation, *_ = env.step(A_1_UP)
    np.testing.assert_allclose(observation[:7], [60, 15, 20, 25, 2, 15, 15], atol=1e-4)
    observation, *_ = env.step(DPHI_1_DOWN)
    np.testing.assert_allclose(observation[:7], [60, 15, 20, 25, 0, 15, 15], atol=1e-4)
    observation, *_ = env.step(DPHI_1_UP)
    np.testing.assert_allclose(observation[4], 4.0, atol=1e-4)
    env.reset(options={"parameters": deg(58, 15, 20, 25, 2, 15, 15)})
    before, *_ = env.step(NOOP)
    np.testing.assert_allclose(before[:7], [58, 15, 20, 25, 2, 15, 15], atol=1e-4)


def test_initial_gait_speed_swing_and_reward_terms(make):
    """From rest, measured late: the model specification's 0.300 m/s and 0.127 m/s world-frame
    swing, and eq. 18 on it raw."""
    env = make(warmup_time=8.0, measure_periods=2, speed_weight=200.0, swing_weight=100.0,
               swing_frame="world", swing_scale=1.0)
    observation, info = env.reset()
    assert info["speed"] == pytest.approx(0.300, rel=0.02)
    assert info["lateral_swing"] == pytest.approx(0.127, rel=0.05)
    assert observation[7] == pytest.approx(info["speed"], rel=1e-6)
    assert info["reward_speed"] == pytest.approx(200.0 * info["speed"] ** 2)
    assert info["reward_swing"] == pytest.approx(-100.0 * info["lateral_swing"])
    assert info["reward"] == pytest.approx(info["reward_speed"] + info["reward_swing"])
    _, reward, terminated, truncated, info = env.step(NOOP)
    assert reward == pytest.approx(info["reward_speed"] + info["reward_swing"])
    assert not terminated and not truncated
    assert "cosim_wall_time" not in info  # on request only: it differs between two runs
    assert info["simulated_time"] == pytest.approx(0.5 + 2 * 1.0)
    timed = make(report_wall_time=True)
    _, info = timed.reset()
    assert info["cosim_wall_time"] > 0.0


def test_a_speed_below_min_speed_terminates_with_the_penalty(make):
    env = make(min_speed=0.5, negative_speed_penalty=123.0)
    env.reset()
    _, reward, terminated, truncated, info = env.step(NOOP)
    assert terminated and not truncated
    assert reward == -123.0
    assert 0.0 < info["speed"] < 0.5 and info["too_slow"]


def test_the_time_limit_truncates_after_max_episode_steps(make):
    env = make(max_episode_steps=3)
    for _ in range(2):  # and counts again from each reset
        env.reset()
        ends = [env.step(NOOP)[2:4] for _ in range(3)]
        assert ends == [(False, False), (False, False), (False, True)]


def test_a_reset_is_a_function_of_its_seed_and_options_alone(make):
    env = make(amplitude_step=math.radians(10))
    first, first_info = env.reset(seed=1)
    np.testing.assert_allclose(first[:7], np.degrees(PAPER_INITIAL_GAIT), atol=1e-4)
    for _ in range(2):
        env.step(A_1_UP)
    again, again_info = env.reset(seed=1)  # the steps between change nothing
    np.testing.assert_array_equal(again, first)
    assert again_info["reward"] == first_info["reward"]
    unseeded, _ = env.reset()
    np.testing.assert_array_equal(unseeded, first)
    gait = deg(20, 15, 20, 25, 30, 15, 15)
    observation, _ = env.reset(seed=1, options={"parameters": gait})
    np.testing.assert_allclose(observation[:7], [20, 15, 20, 25, 30, 15, 15], atol=1e-4)


def test_the_wrapper_resets_to_the_best_gait_measured_so_far(make):
    env = ResetToBestGait(make(amplitude_step=math.radians(10), **LITERAL_READING))
    _, first = env.reset(seed=1)
    assert env.best_reward == first["reward"]
    rewards = [env.step(A_1_UP)[1] for _ in range(2)]
    assert rewards[0] > first["reward"]  # +10 deg on A_1 swims faster: the best moved
    assert env.best_reward == max(first["reward"], *rewards)
    best = env.best_parameters.copy()
    observation, _ = env.reset(seed=1)  # a seeded reset keeps the optimizer's memory
    np.testing.assert_allclose(observation[:7], np.degrees(best), atol=1e-4)
    observation, _ = env.reset(options={"parameters": PAPER_INITIAL_GAIT})  # options win
    np.testing.assert_allclose(observation[:7], np.degrees(PAPER_INITIAL_GAIT), atol=1e-4)
    np.testing.assert_array_equal(env.best_parameters, best)


def test_the_wrapper_never_takes_a_too_slow_gait_and_takes_a_given_best(make):
    env = ResetToBestGait(make(min_speed=0.5))
    _, info = env.reset()
    assert info["too_slow"] and env.best_parameters is None and env.best_reward == -math.inf
    _, _, terminated, _, _ = env.step(A_1_UP)
    assert terminated and env.best_parameters is None
    gait = deg(30, 25, 20, 25, 30, 15, 15)
    env.remember_best(np.array(gait), 7.5, GaitMeasurement(0.4, 0.2))
    observation, _ = env.reset()
    np.testing.assert_allclose(observation[:7], [30, 25, 20, 25, 30, 15, 15], atol=1e-4)
    assert env.best_reward == 7.5 and env.best_measurement == GaitMeasurement(0.4, 0.2)


def test_render_returns_an_rgb_frame(make):
    env = make(render_mode="rgb_array")
    env.reset()
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something was drawn
    readme = (Path(rl.__file__).parent / "README.md").read_text()
    documented = re.search(r'^\| render \| `render_mode="rgb_array"`: (\(\d+, \d+, 3\)) uint8', readme,
                           re.MULTILINE)
    assert documented and documented.group(1) == str(frame.shape)  # rl/README.md says the shape


def test_bad_arguments_are_refused(make):
    with pytest.raises(ValueError, match="settle_time"):
        make(settle_time=0.0)
    with pytest.raises(ValueError, match="initial_parameters needs 7 values, got 2"):
        make(initial_parameters=(0.1, 0.2))
    with pytest.raises(ValueError, match="swing_frame = 'camera'"):
        make(swing_frame="camera")
    with pytest.raises(ValueError, match="reference_parameters swim at"):
        make(reference_parameters=(0.0,) * 7)  # a fish that does not swim sets no scale


def test_the_default_reward_is_at_the_paper_scale_with_a_floor(make):
    """The initial gait scores 200 V0^2 - 24 (the paper's -6.0 at its V0 = 0.30 m/s), the scale
    is 0.24 m/s over its head-frame V_range at the centre of mass, and a fish that does not swim
    (no amplitude) scores the penalty, below the initial gait."""
    env = make()
    _, info = env.reset()
    speed = info["speed"]
    assert info["reward_swing"] == pytest.approx(-24.0, rel=1e-9)
    assert info["reward"] == pytest.approx(200.0 * speed ** 2 - 24.0, rel=1e-9)
    reward = env.unwrapped.reward_function
    assert reward.swing_scale == pytest.approx(PAPER_INITIAL_SWING / info["lateral_swing"], rel=1e-12)
    assert reward.speed_floor == pytest.approx(0.5 * speed, rel=1e-12)
    still = deg(0, 0, 0, 0, 30, 15, 15)
    _, info_still = env.reset(options={"parameters": still})
    assert info_still["too_slow"] and abs(info_still["speed"]) < 0.01
    assert info_still["reward"] == -100.0 < info["reward"]
    _, reward_still, terminated, _, _ = env.step(NOOP)
    assert reward_still == -100.0 and not terminated  # the floor does not end the episode

def test_head_frame_sway_is_smaller_than_the_world_frame_swing_of_the_initial_gait(make):
    """The same swim read in both frames at the centre of mass: the head's IMU sees the yaw of
    the head about its centre of mass as no sway (0.095 against 0.125 m/s, docs/fig9.md)."""
    head, world = make(warmup_time=5.0, measure_periods=2), make(warmup_time=5.0, measure_periods=2,
                                                                 swing_frame="world")
    (_, head_info), (_, world_info) = head.reset(), world.reset()
    assert head_info["speed"] == world_info["speed"]
    assert head_info["lateral_swing"] == pytest.approx(0.095, rel=0.03)
    assert world_info["lateral_swing"] == pytest.approx(0.125, rel=0.03)


def test_an_action_that_breaks_the_prior_rule_leaves_the_gait_unchanged(make):
    """-A_2 from [10, 15, ...] is taken (A_2 = A_1 keeps the rule); again, it would put A_2
    below A_1: refused, unless the rule is off. -dphi_1 below 0 is clipped by the box first."""
    env = make(max_episode_steps=10)
    env.reset()
    observation, _, _, _, info = env.step(A_2_DOWN)
    np.testing.assert_allclose(observation[:7], [10, 10, 20, 25, 30, 15, 15], atol=1e-4)
    assert not info["refused"]
    observation, _, _, _, info = env.step(A_2_DOWN)
    np.testing.assert_allclose(observation[:7], [10, 10, 20, 25, 30, 15, 15], atol=1e-4)
    assert info["refused"] and info["action"] == "-A_2"
    free = make(prior=False)
    free.reset(options={"parameters": deg(10, 10, 20, 25, 30, 15, 15)})
    observation, _, _, _, info = free.step(A_2_DOWN)
    np.testing.assert_allclose(observation[:7], [10, 5, 20, 25, 30, 15, 15], atol=1e-4)
    assert not info["refused"]


def test_moves_gait_tells_an_action_clipped_away_or_refused(make):
    env = make()
    env.reset(options={"parameters": deg(10, 10, 20, 60, 30, 15, 15)})
    unwrapped = env.unwrapped
    assert not unwrapped.moves_gait(6)  # +A_4 at the bound
    assert not unwrapped.moves_gait(A_2_DOWN) and not unwrapped.moves_gait(A_1_UP)  # the rule
    assert unwrapped.moves_gait(A_1_DOWN) and not unwrapped.moves_gait(NOOP)


def test_fish_values_change_the_fish_and_its_reference(make):
    """A 20 % heavier head: the FMU has it, and the reference gait (measured on that fish) sways
    differently, so the paper scale is that fish's own."""
    default, heavy = make(), make(fish_values={"head.mass": 1.2 * 1.41})
    assert heavy.unwrapped.swim.value("head.mass") == pytest.approx(1.692)
    assert default.unwrapped.swim.value("head.mass") == pytest.approx(1.41)
    reference, heavy_reference = (e.unwrapped.reference_measurement for e in (default, heavy))
    assert heavy_reference.lateral_swing != pytest.approx(reference.lateral_swing, rel=1e-3)
    _, info = heavy.reset()
    assert info["reward_swing"] == pytest.approx(-24.0, rel=1e-9)


@pytest.mark.filterwarnings("default::DeprecationWarning")
def test_v0_is_the_literal_reading(fmu_dir):
    """World-frame V_range taken raw, no floor but 0, every action taken; making it says v1 is
    the current version."""
    with pytest.warns(DeprecationWarning, match="nacpg/FishSwim-v0 is out of date.*`v1`"):
        env = gym.make("nacpg/FishSwim-v0", fmu_dir=fmu_dir, **TINY_ENV)
    try:
        reward = env.unwrapped.reward_function
        assert (reward.swing_scale, reward.speed_floor) == (1.0, 0.0)
        assert env.unwrapped.reference_measurement is None  # nothing to measure for it
        env.reset(options={"parameters": deg(10, 10, 20, 25, 30, 15, 15)})
        observation, _, _, _, info = env.step(A_2_DOWN)
        np.testing.assert_allclose(observation[:7], [10, 5, 20, 25, 30, 15, 15], atol=1e-4)
        assert info["reward_swing"] == pytest.approx(-100.0 * info["lateral_swing"])
    finally:
        env.close()


def test_a_failing_cosimulation_ends_the_episode_with_the_error_in_info(make, tmp_path):
    env = make(scenario=diverging_scenario(tmp_path), max_episode_steps=30, **LITERAL_READING)
    for episode in (1, 2):
        env.reset()
        for _ in range(30):
            _, reward, terminated, truncated, info = env.step(NOOP)
            if terminated or truncated:
                break
        assert truncated and not terminated
        assert "fmi2DoStep" in info["cosim_error"] and "diverges" in info["cosim_error"]
        assert reward == 0.0
        assert env.unwrapped.cosim_failures == episode


def test_a_failure_during_the_warm_up_ends_the_next_step(make, tmp_path):
    env = make(scenario=diverging_scenario(tmp_path, change_at=0.5), **LITERAL_READING)  # warm-up: 1 s
    for episode in (1, 2):
        _, info = env.reset()
        assert "diverges" in info["cosim_error"] and info["reward"] == 0.0
        _, reward, terminated, truncated, info = env.step(A_1_UP)
        assert truncated and not terminated and reward == 0.0
        assert "diverges" in info["cosim_error"]
        assert env.unwrapped.cosim_failures == episode


def test_the_fishs_servo_clamping_is_logged_once_per_process(swim, caplog, monkeypatch):
    """The fish warns after every reset that a command was clamped; a swim resets it every
    episode, so it passes the first warning on, saying so, and no later one."""
    (once,) = [f for f in instance_logger(FISH).filters if isinstance(f, swim_module._FirstOnly)]
    monkeypatch.setattr(once, "seen", False)
    caplog.set_level(logging.WARNING)
    for _ in range(3):
        swim.restart(np.radians([60, 60, 60, 60, 10, 40, 60]))  # clamped by the summed-angle limit
        swim.swim(1.0)
    clamped = [r.getMessage() for r in caplog.records if swim_module.CLAMPING in r.getMessage()]
    assert len(clamped) == 1 and clamped[0].endswith("later clampings of this process are not logged")
    instance_logger(FISH).warning("theta_cmd = [2] rad is not finite")  # other messages pass
    assert caplog.records[-1].getMessage() == "theta_cmd = [2] rad is not finite"
