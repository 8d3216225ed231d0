"""The paper's DQN on tiny episodes: its shape, same seed same curve, and resuming after a kill."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from rl_fixtures import TINY_ENV, diverging_scenario, scratch_tmpdir  # noqa: F401

from nacpg_cosim.rl.train import TrainConfig, make_agent, make_vec_env, train

pytestmark = pytest.mark.integration


def tiny_config(fmu_dir, **kwargs) -> TrainConfig:
    defaults = {"episodes": 4, "learning_starts": 4, "target_update_interval": 4,
                "checkpoint_every": 2, "env_kwargs": {**TINY_ENV, "fmu_dir": str(fmu_dir)}}
    return TrainConfig(**{**defaults, **kwargs})


def episode_rows(run_dir) -> list[dict]:
    with open(run_dir / "episodes.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_q_network_has_six_layers_and_epsilon_is_fixed(fmu_dir):
    config = tiny_config(fmu_dir)
    env = make_vec_env(config)
    try:
        agent = make_agent(config, env)
        linear = [m for m in agent.q_net.q_net if isinstance(m, torch.nn.Linear)]
        assert len(linear) == 6
        assert agent.exploration_schedule(1.0) == agent.exploration_schedule(0.0) == 0.1
    finally:
        env.close()


def test_same_seed_same_curve_and_the_run_folder(fmu_dir, tmp_path):
    runs = [train(tiny_config(fmu_dir, seed=seed), tmp_path / f"run{i}")
            for i, seed in enumerate((7, 7))]
    first, second = (episode_rows(r.run_dir) for r in runs)
    columns = ("episodic_return", "best_reward", "final_speed")
    assert [[row[c] for c in columns] for row in first] == [[row[c] for c in columns]
                                                             for row in second]
    assert [row["episode"] for row in first] == ["1", "2", "3", "4"]
    run_dir = runs[0].run_dir
    best = json.loads((run_dir / "best_parameters.json").read_text())
    assert best["reward"] == pytest.approx(runs[0].state.best_reward)
    assert set(best["parameters_deg"]) == {"A_1", "A_2", "A_3", "A_4", "dphi_1", "dphi_2",
                                           "dphi_3"}
    assert (run_dir / "training_curve.png").stat().st_size > 0
    assert any((run_dir / "tensorboard").iterdir())
    assert {p.name for p in (run_dir / "checkpoint").iterdir()} == {
        "model.zip", "replay_buffer.pkl", "state.json"}
    # 4 episodes of 3 steps, and 5 resets: the vec env resets after the last episode too
    assert runs[0].state.simulated_time == pytest.approx(4 * 3 * 1.5 + 5 * 2.0)


def test_training_goes_on_through_cosimulation_failures(fmu_dir, tmp_path):
    config = tiny_config(fmu_dir, episodes=3)
    config.env_kwargs.update(scenario=str(diverging_scenario(tmp_path)), max_actions=30)
    result = train(config, tmp_path / "run")
    assert result.state.episodes == 3 and result.state.cosim_failures == 3
    assert [row["cosim_failures"] for row in episode_rows(result.run_dir)] == ["1", "2", "3"]


def test_training_over_two_subprocess_envs_counts_episodes_of_both(fmu_dir, tmp_path):
    result = train(tiny_config(fmu_dir, n_envs=2), tmp_path / "run")
    rows = episode_rows(result.run_dir)
    assert len(rows) == 4 and result.state.episodes == 4
    best = [float(row["best_reward"]) for row in rows]
    assert best == sorted(best) and best[-1] == pytest.approx(result.state.best_reward)


def _checkpointed_episodes(run_dir) -> int:
    try:
        return json.loads((run_dir / "checkpoint" / "state.json").read_text())["episodes"]
    except (OSError, json.JSONDecodeError, KeyError):
        return 0


def test_a_killed_run_resumes_from_its_checkpoint(fmu_dir, tmp_path):
    run_dir = tmp_path / "run"
    command = [sys.executable, "-m", "nacpg_cosim.rl.cli", "train", "--out", str(run_dir), "--episodes",
               "1000", "--checkpoint-every", "2", "--env", f"fmu_dir={fmu_dir}",
               *(arg for k, v in TINY_ENV.items() for arg in ("--env", f"{k}={v}"))]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while _checkpointed_episodes(run_dir) < 4 and time.monotonic() < deadline:
            assert process.poll() is None, "the run ended before it could be killed"
            time.sleep(0.01)
        os.kill(process.pid, signal.SIGKILL)
    finally:
        process.wait()
    before_kill = episode_rows(run_dir)
    checkpointed = _checkpointed_episodes(run_dir)
    assert checkpointed >= 4
    target = checkpointed + 3
    resumed = subprocess.run([sys.executable, "-m", "nacpg_cosim.rl.cli", "train", "--resume", str(run_dir),
                              "--episodes", str(target)], capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    after = episode_rows(run_dir)
    assert [row["episode"] for row in after] == [str(n) for n in range(1, target + 1)]
    assert after[:checkpointed] == before_kill[:checkpointed]  # at most the interval is lost
    assert len(before_kill) - checkpointed <= 2 + 1
    timesteps = [int(row["timesteps"]) for row in after]
    assert timesteps == sorted(timesteps) and timesteps[-1] == 3 * target
    assert _checkpointed_episodes(run_dir) == target
