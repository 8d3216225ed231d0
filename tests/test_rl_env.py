"""nacpg/FishSwim-v0 on the real co-simulation: spaces, clipping, reward, episode end, reset,
faults and both env checkers."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from rl_fixtures import TINY_ENV, deg, diverging_scenario, scratch_tmpdir  # noqa: F401
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from nacpg_cosim import rl  # noqa: F401  (registers the env)
from nacpg_cosim.rl.env import NOOP, NacpgFishEnv, action_meaning

pytestmark = pytest.mark.integration

A_1_UP, A_1_DOWN, DPHI_1_UP, DPHI_1_DOWN = 0, 1, 8, 9


@pytest.fixture
def make(fmu_dir):
    envs = []

    def factory(**kwargs):
        env = NacpgFishEnv(fmu_dir=fmu_dir, **{**TINY_ENV, **kwargs})
        envs.append(env)
        return env

    yield factory
    for env in envs:
        env.close()


def test_both_env_checkers_pass(fmu_dir):
    env = gym.make("nacpg/FishSwim-v0", fmu_dir=fmu_dir, report_wall_time=False,
                   render_mode="rgb_array", **TINY_ENV)
    try:
        gymnasium_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped)
    finally:
        env.close()


def test_registered_id_builds_the_env(fmu_dir):
    env = gym.make("nacpg/FishSwim-v0", fmu_dir=fmu_dir, **TINY_ENV)
    try:
        assert isinstance(env.unwrapped, NacpgFishEnv)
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
    env = make(amplitude_step=math.radians(5), lag_step=math.radians(4))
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
    """From rest, measured late: the model specification's 0.300 m/s and 0.127 m/s swing, and eq. 18."""
    env = make(warmup_time=8.0, measure_periods=2, speed_weight=200.0, swing_weight=100.0)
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
    assert info["cosim_wall_time"] > 0.0
    assert info["simulated_time"] == pytest.approx(0.5 + 2 * 1.0)


def test_a_speed_below_min_speed_terminates_with_the_penalty(make):
    env = make(min_speed=0.5, negative_speed_penalty=123.0)
    env.reset()
    _, reward, terminated, truncated, info = env.step(NOOP)
    assert terminated and not truncated
    assert reward == -123.0
    assert 0.0 < info["speed"] < 0.5
    assert env.best_parameters is None  # a too slow gait is never the best


def test_max_actions_truncates(make):
    env = make(max_actions=3)
    env.reset()
    ends = [env.step(NOOP)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]


def test_reset_starts_on_the_best_gait_so_far_or_on_the_initial_one(make):
    for reset_to in ("best", "initial"):
        env = make(reset_to=reset_to, amplitude_step=math.radians(10))
        _, first = env.reset(seed=1)
        rewards = [env.step(A_1_UP)[1] for _ in range(2)]
        best_reward = max(first["reward"], *rewards)
        assert env.best_reward == pytest.approx(best_reward)
        observation, _ = env.reset()
        expected = env.best_parameters if reset_to == "best" else env.initial_parameters
        np.testing.assert_allclose(observation[:7], np.degrees(expected), atol=1e-4)
    assert rewards[0] > first["reward"]  # +10 deg on A_1 swims faster: the best moved
    env.reset(seed=1)
    np.testing.assert_allclose(env.best_parameters, env.initial_parameters)


def test_render_returns_an_rgb_frame(make):
    env = make(render_mode="rgb_array")
    env.reset()
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something was drawn


def test_bad_arguments_are_refused(make):
    with pytest.raises(ValueError, match="reset_to"):
        make(reset_to="start")
    with pytest.raises(ValueError, match="settle_time"):
        make(settle_time=0.0)
    with pytest.raises(ValueError, match="initial_parameters"):
        make(initial_parameters=(0.1, 0.2))


def test_a_failing_cosimulation_ends_the_episode_with_the_error_in_info(make, tmp_path):
    env = make(scenario=diverging_scenario(tmp_path), max_actions=30)
    for episode in (1, 2):
        env.reset()
        for _ in range(30):
            _, reward, terminated, truncated, info = env.step(NOOP)
            if terminated or truncated:
                break
        assert truncated and not terminated
        assert "fmi2DoStep" in info["cosim_error"] and "diverges" in info["cosim_error"]
        assert reward == 0.0
        assert env.cosim_failures == episode


def test_a_failure_during_the_warm_up_ends_the_next_step(make, tmp_path):
    env = make(scenario=diverging_scenario(tmp_path, change_at=0.5))  # warm-up: 1 s
    for episode in (1, 2):
        _, info = env.reset()
        assert "diverges" in info["cosim_error"] and info["reward"] == 0.0
        _, reward, terminated, truncated, info = env.step(A_1_UP)
        assert truncated and not terminated and reward == 0.0
        assert "diverges" in info["cosim_error"]
        assert env.cosim_failures == episode
