"""nacpg/FishHeading-v0 on the real co-simulation: gymnasium's env checker, commands drawn from
the env's random numbers, mirrored commands, bad arguments (any of them, hypothesis), and a DQN
training through cpg-rl."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim import rl
from nacpg_cosim.rl.cli import main
from nacpg_cosim.rl.heading import ACTIONS, MIRRORED_ACTIONS, FishHeadingEnv

pytestmark = pytest.mark.integration

MIRROR = np.array([-1.0, -1.0, 1.0, -1.0, -1.0])
"""An observation of the mirror image: the error, the yaw rate, b and h_a change sign."""


@pytest.fixture(scope="module", name="env")
def env_fixture(fmu_dir):
    env = gym.make(rl.HEADING_ENV_ID, fmu_dir=fmu_dir)
    yield env
    env.close()


def test_the_env_passes_gymnasiums_checker(env):
    check_env(env.unwrapped, skip_render_check=True)


def test_commands_are_drawn_from_the_seed_or_given(env):
    commands = [env.reset(seed=seed)[1]["command"] for seed in (3, 3, 4)]
    assert commands[0] == commands[1] != commands[2]
    assert all(-math.pi < c <= math.pi for c in commands)
    observation, info = env.reset(options={"heading": math.radians(270.0)})  # -90 deg the short way
    assert info["command"] == pytest.approx(-math.pi / 2)
    assert observation[0] == pytest.approx(-math.pi / 2)  # the error: the command, at the start
    assert info["heading"] == 0.0 and info["offset"] == info["asymmetry"] == 0.0


def test_an_action_steps_b_or_h_a_within_their_bounds_and_b_turns_the_fish_right(env):
    env.reset(options={"heading": 0.0})
    for _ in range(4):  # b = 0.3 at most
        observation, reward, terminated, truncated, info = env.step(ACTIONS.index("+b"))
    assert info["offset"] == pytest.approx(0.3) and observation[3] == pytest.approx(0.3)
    assert not (terminated or truncated)
    assert math.degrees(info["yaw_rate"]) == pytest.approx(-21.5, abs=1.5)  # docs/turning.md's map
    assert info["heading_error"] > 0  # turned right of a command of 0: the error is to the left
    assert reward == pytest.approx(info["speed"] / env.unwrapped.reference_speed
                                   - abs(info["heading_error"]) / math.radians(30.0))
    observation, *_ = env.step(ACTIONS.index("-h_a"))
    assert observation[4] == pytest.approx(-0.1)


@pytest.mark.parametrize("degrees", [30.0, 135.0])
def test_a_command_of_plus_and_minus_x_gives_mirrored_observations(env, degrees):
    """At the reset exactly (the error; the rest is one straight swim); after mirrored actions
    within 0.025 rad (1.4 deg), 0.025 rad/s and 0.025 m/s: the gait itself is not mirrored (the
    NA-CPG's -b and -h_a are the mirror of its +b and +h_a a part of a period later), so the
    fish's sway differs in phase."""
    actions = [1, 1, 3, 0, 0, 2, 4, 4, 0, 0]
    runs = []
    for sign in (1.0, -1.0):
        observation, _ = env.reset(options={"heading": sign * math.radians(degrees)})
        observations = [observation]
        for action in actions:
            observations.append(env.step(action if sign > 0 else MIRRORED_ACTIONS[action])[0])
        runs.append(np.array(observations, dtype=float))
    left, right = runs
    assert left[0, 0] == -right[0, 0] and np.array_equal(left[0, 1:], right[0, 1:])  # one straight swim
    assert np.abs(left - right * MIRROR).max(axis=0) == pytest.approx(np.zeros(5), abs=0.025)
    assert np.all(np.sign(left[3:, 1]) == -np.sign(right[3:, 1]))  # turning, the opposite ways


POSITIVE = ("offset_step", "asymmetry_step", "offset_bound", "asymmetry_bound", "step_periods", "warmup_time",
            "error_scale")


@settings(max_examples=40, deadline=None)
@given(bad=st.dictionaries(st.sampled_from(POSITIVE), st.sampled_from([0, -1.0, math.nan, math.inf, True, "1"]),
                           min_size=1))
def test_every_argument_that_is_not_a_positive_finite_number_is_named(bad):
    """Refused before anything is loaded: no FMU is needed."""
    with pytest.raises(ValueError) as refused:
        FishHeadingEnv(**bad)
    assert all(f"{name} = " in str(refused.value) for name in bad)


def test_bad_arguments_are_named_at_once(fmu_dir):
    with pytest.raises(ValueError, match=r"offset_step = -0.1 must be a finite number > 0; "
                                         r"step_periods = 1.5 must be a whole number.*; "
                                         r"asymmetry_bound = 1.0: the NA-CPG takes h_a in \(-1, 1\)"):
        FishHeadingEnv(offset_step=-0.1, step_periods=1.5, asymmetry_bound=1.0, fmu_dir=fmu_dir)


def test_dqn_trains_on_it_through_cpg_rl_and_gait_commands_refuse_its_run(fmu_dir, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["-q", "train", "--env-id", rl.HEADING_ENV_ID, "--episodes", "3", "--out", str(out),
                 "--env", f"fmu_dir={fmu_dir}", "--env", "warmup_time=1.0", "--env", "max_episode_steps=4"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("3 episodes, 12 steps") and "best reward" not in printed
    rows = (out / "episodes.csv").read_text().splitlines()
    assert len(rows) == 4 and not (out / "best_parameters.json").exists()
    assert (out / "checkpoint" / "model.zip").is_file() and (out / "training_curve.png").is_file()
    with pytest.raises(SystemExit) as exit_status:
        main(["evaluate", str(out)])
    assert exit_status.value.code == 2
    assert "a nacpg/FishHeading-v0 run has no best gait" in capsys.readouterr().err
