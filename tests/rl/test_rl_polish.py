"""The final greedy polish of the best gait (issue 25), and the end-of-training line that
compares the best gait with the initial one."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from rl_fixtures import deg, env_args

from nacpg_cosim.rl import cli
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.polish import (
    MeasuredGait,
    Polish,
    compare_with_initial,
    gait_key,
    neighbours,
    polish_gait,
    training_best_deg,
)
from nacpg_cosim.rl.prior import follows_prior

TRAPPED = deg(20, 20, 20, 55, 45, 60, 25)
"""A held-out seed's best gait of the 180-episode default (issue 25): 1.0 % slower than the
initial gait from rest, and no single action improves its reward."""

speeds = st.floats(0.01, 1.0)


def measured(speed: float, swing: float, reward: float = 1.0) -> MeasuredGait:
    return MeasuredGait(np.zeros(7), reward, speed, swing)


@given(speeds, speeds, speeds, speeds)
def test_the_line_warns_unless_the_best_gait_is_faster_with_less_swing(v0, s0, v, s):
    polish = Polish(measured(v0, s0), measured(v, s, 0.5), measured(v, s), 2, 30, 200.0, 0.5)
    line, warning = compare_with_initial(polish, "head sway")
    assert f"speed {v:.4f} m/s ({100 * (v / v0 - 1):+.1f} %)" in line
    assert f"head sway {s:.4f} m/s ({100 * (s / s0 - 1):+.1f} %)" in line
    assert "by 2 moves from reward 0.500 to 1.000" in line
    assert (warning is None) == (v > v0 and s < s0)
    if warning is not None:
        assert ("slower" in warning) == (v <= v0)
        assert ("with more head sway" in warning) == (s >= s0)
        assert "--seed" in warning and "--resume RUN_DIR --episodes N" in warning


@pytest.fixture(scope="module")
def env(fmu_dir):
    env = make_env({"fmu_dir": str(fmu_dir)})
    yield env
    env.close()


def test_neighbours_are_the_gaits_of_one_or_two_actions_under_the_prior_rule(env):
    fish = env.unwrapped
    one, two = neighbours(fish, TRAPPED, 1), neighbours(fish, TRAPPED, 2)
    assert all(follows_prior(g) for g in one + two)
    raised_a2 = np.array(TRAPPED)
    raised_a2[1] += math.radians(5)  # A_2 above A_3: refused alone
    raised_a2_a3 = raised_a2.copy()
    raised_a2_a3[2] += math.radians(5)  # +A_3 first, then +A_2 is allowed
    assert not any(np.allclose(g, raised_a2) for g in one + two)
    assert not any(np.allclose(g, raised_a2_a3) for g in one)
    assert any(np.allclose(g, raised_a2_a3) for g in two)
    # refused: +A_1, +/-A_2, -A_3; +dphi_2 is at the 60 deg bound: of 14 actions 9 move
    assert len(one) == 9 and {g.tobytes() for g in one} <= {g.tobytes() for g in two}
    # two actions that cancel come back to the start but for rounding: neither it nor a
    # gait twice
    assert not any(np.allclose(g, TRAPPED, rtol=0, atol=1e-9) for g in two)
    assert len({gait_key(g) for g in two}) == len(two)


def test_the_polish_climbs_out_of_a_gait_no_single_action_improves(env):
    alone = polish_gait(env, np.array(TRAPPED), rounds=50, depth=1)
    assert alone.moves == 0 and alone.swims == 2 + 9
    assert alone.best.speed < alone.initial.speed  # the failure of issue 25, from rest
    polished = polish_gait(env, np.array(TRAPPED), rounds=50)
    assert polished.start.summary() == alone.start.summary() and polished.best.reward > polished.start.reward + 1.0
    assert polished.best.speed > 1.03 * polished.initial.speed
    assert polished.best.lateral_swing < 0.2 * polished.initial.lateral_swing
    assert follows_prior(polished.best.parameters)
    assert polish_gait(env, np.array(TRAPPED), rounds=0).best.summary() == polished.start.summary()


def test_train_ends_with_the_comparison_and_warns_on_stderr(fmu_dir, tmp_path, capsys):
    """Tiny episodes from rest measure the start-up, so the polish there ends slower: warned."""
    assert cli.main(["train", "--episodes", "2", "--out", str(tmp_path / "run"),
                     *env_args(fmu_dir)]) == 0
    captured = capsys.readouterr()
    last = captured.out.splitlines()[-1]
    assert last.startswith("best gait against the initial one, from rest: speed ")
    assert "head sway" in last and "moves from reward" in last
    warned = "warning: the best gait is" in captured.err
    assert warned == ("slower" in captured.err or "more head sway" in captured.err)


def test_the_training_best_is_the_one_kept_beside_the_polished_gait(tmp_path):
    training, polished = {"A_1": 20.0}, {"A_1": 22.5}
    (tmp_path / "best_parameters.json").write_text(json.dumps({"parameters_deg": polished,
                                                               "training": {"parameters_deg": training}}))
    assert training_best_deg(tmp_path) == training
    (tmp_path / "best_parameters.json").write_text(json.dumps({"parameters_deg": training}))
    assert training_best_deg(tmp_path) == training
