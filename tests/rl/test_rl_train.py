"""The paper's DQN on tiny episodes: its shape, same seed same curve, the curves of the code
before the env lost its memory, and resuming after a kill."""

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
from rl_fixtures import TINY_ENV, diverging_scenario

from nacpg_cosim.rl import LITERAL_READING
from nacpg_cosim.rl.config import RunError, TrainConfig
from nacpg_cosim.rl.evaluate import evaluate_run
from nacpg_cosim.rl.factory import make_vec_env
from nacpg_cosim.rl.train import make_agent, train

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
    assert best["training"]["reward"] == pytest.approx(runs[0].state.best_reward)
    assert best["reward"] == runs[0].polish.best.reward >= runs[0].polish.start.reward
    assert set(best["parameters_deg"]) == {"A_1", "A_2", "A_3", "A_4", "dphi_1", "dphi_2",
                                           "dphi_3"}
    assert (run_dir / "training_curve.png").stat().st_size > 0
    assert any((run_dir / "tensorboard").iterdir())
    assert {p.name for p in (run_dir / "checkpoint").iterdir()} == {
        "model.zip", "replay_buffer.npz", "state.json"}
    # 4 episodes of 3 steps, and 5 resets: the vec env resets after the last episode too; and
    # the env's one swim of the reference gait (the paper's scale), as long as a reset
    assert runs[0].state.simulated_time == pytest.approx(4 * 3 * 1.5 + 5 * 2.0 + 2.0)


# Produced by the unchanged code (main at 8efba0c: the env itself kept the best gait and counted
# its actions, and a resume set SB3's private model._last_obs), with train() and these settings
# on the native FMUs.
BEFORE_THE_SPLIT = {
    "tiny, seed 0": dict(
        config={"seed": 0},
        returns=[11.350966215133667, 9.070281952619553, 7.676745057106018, 7.676745057106018],
        best=[5.361819647553114] * 4,
        final_speed=[0.2916992582386171, 0.2995992740287405, 0.2738008472708362,
                     0.2738008472708362],
        gait=[10.0, 15.0, 20.0, 20.0, 25.0, 15.0, 20.0], speed=0.2916992582386171,
        lateral_swing=0.11655871803838769,
        polished=dict(gait=[0.0, 0.0, 0.0, 0.0, 25.0, 15.0, 20.0],
                      reward=0.0, speed=0.0,
                      lateral_swing=0.0),
        simulated_time=28.0),
    "tiny, seed 7, two SubprocVecEnv envs": dict(
        config={"seed": 7, "n_envs": 2},
        returns=[10.717337526551644, 9.877471210431262, 7.8233178471064875, 6.314916045074792],
        best=[5.138451544905184] * 4,
        final_speed=[0.29112863158980923, 0.29851004020051614, 0.24991933282752182,
                     0.24831185603174732],
        gait=[10.0, 15.0, 20.0, 25.0, 35.0, 20.0, 15.0], speed=0.29112863158980923,
        lateral_swing=0.11812724481365787,
        polished=dict(gait=[60.0, 60.0, 60.0, 60.0, 10.0, 45.0, 45.0],
                      reward=25.75815101792461, speed=0.48248656086821606,
                      lateral_swing=0.20800505265763142),
        simulated_time=30.0),
    "tiny, seed 5, 4 episodes then resumed to 7": dict(
        config={"seed": 5}, resume_to=7,
        returns=[11.593822121620178, 15.956153154373169, 13.693074226379395, 14.49167537689209,
                 14.49167537689209, 14.656415462493896, 14.49167537689209],
        best=[5.653216146145585] + [6.544074241342248] * 6,
        final_speed=[0.30866497558322603, 0.30750804325561737, 0.2846326810163138,
                     0.29162170827526335, 0.29162170827526335, 0.29237645302323617,
                     0.29162170827526335],
        gait=[15.0, 15.0, 20.0, 25.0, 40.0, 20.0, 25.0], speed=0.30750804325561737,
        lateral_swing=0.12368165092037484,
        polished=dict(gait=[60.0, 60.0, 60.0, 60.0, 10.0, 45.0, 45.0],
                      reward=25.75815101792461, speed=0.48248656086821606,
                      lateral_swing=0.20800505265763142),
        # 51.5 before: the resume spent a reset (2 s here) that SB3 then threw away
        simulated_time=49.5),
    "default env and DQN, seed 0, 8 episodes": dict(
        config={"episodes": 8, "checkpoint_every": 4, "learning_starts": 60,
                "target_update_interval": 60, "env_kwargs": {}},
        returns=[232.90940523147583, 356.5716600418091, 373.4919319152832, 388.5251121520996,
                 350.26680850982666, 374.74087047576904, 308.34518599510193, 306.5969715118408],
        best=[10.433581844820445, 13.525556191931155] + [14.218875351477685] * 5
             + [14.646534392513903],
        final_speed=[0.40219201633605733, 0.4130241454089709, 0.369378517055819,
                     0.4117843063587777, 0.37647901506950465, 0.4178231112243664,
                     0.4867144251482604, 0.40561163190092997],
        gait=[30.0, 25.0, 35.0, 20.0, 40.0, 25.0, 60.0], speed=0.4349018037858806,
        lateral_swing=0.2318138139472862,
        polished=dict(gait=[60.0, 60.0, 60.0, 60.0, 40.0, 25.0, 60.0],
                      reward=30.75030438036204, speed=0.49743052481178607,
                      lateral_swing=0.18737121022543746),
        simulated_time=1023.0),
}


@pytest.mark.parametrize("case", BEFORE_THE_SPLIT.values(), ids=BEFORE_THE_SPLIT.keys())
def test_training_curves_and_gaits_are_those_of_the_code_before_the_change(case, fmu_dir,
                                                                           tmp_path):
    """Moving the best-gait memory into a wrapper, the time limit into TimeLimit, splitting
    rl/train.py, and the paper reading of v1 (run here with the literal reading's arguments)
    changed no result: every episode's return, best reward and speed, and the training's best
    gait, to the last digit (the numbers of the unchanged code, above). The final polish
    (``polish_rounds``, issue 25) changed the best gait on purpose: ``polished`` pins what it
    makes of the training's best, measured from rest (in the tiny env, 1 s from rest is still
    the start-up, so the polish climbs towards other gaits than in the default env)."""
    overrides = dict(case["config"])
    env_kwargs = overrides.pop("env_kwargs", None)
    config = tiny_config(fmu_dir, **overrides)
    if env_kwargs is not None:
        config.env_kwargs = {**env_kwargs, "fmu_dir": str(fmu_dir)}
    config.env_kwargs.update(LITERAL_READING)
    result = train(config, tmp_path / "run")
    if "resume_to" in case:
        config.episodes = case["resume_to"]
        result = train(config, tmp_path / "run", resume=True)
    rows = episode_rows(result.run_dir)
    assert [float(row["episodic_return"]) for row in rows] == case["returns"]
    assert [float(row["best_reward"]) for row in rows] == case["best"]
    assert [float(row["final_speed"]) for row in rows] == case["final_speed"]
    best = json.loads((result.run_dir / "best_parameters.json").read_text())
    training = best["training"]
    assert list(training["parameters_deg"].values()) == case["gait"]
    assert (training["reward"], training["speed"], training["lateral_swing"]) == (
        case["best"][-1], case["speed"], case["lateral_swing"])
    assert result.state.simulated_time == case["simulated_time"]
    polished = case["polished"]
    assert list(best["parameters_deg"].values()) == polished["gait"]
    assert (best["reward"], best["speed"], best["lateral_swing"]) == (
        polished["reward"], polished["speed"], polished["lateral_swing"])


def test_a_config_json_of_before_the_time_limit_wrapper_loads_and_a_bad_one_is_named(tmp_path):
    path = tmp_path / "config.json"
    path.write_text(json.dumps({"episodes": 3, "env_kwargs": {"max_actions": 7}}))
    assert TrainConfig.load(path) == TrainConfig(episodes=3, env_kwargs={"max_episode_steps": 7},
                                                 env_id="nacpg/FishSwim-v0")
    path.write_text(json.dumps({"env_kwargs": {"reset_to": "best"}, "gamma": 2.0}))
    with pytest.raises(RunError, match="config.json: gamma = 2.0 must be in .0, 1.; unknown env "
                                       "argument 'reset_to'"):
        TrainConfig.load(path)


def test_a_run_folder_keeps_its_env_and_one_of_before_env_id_loads_as_v0(fmu_dir, tmp_path):
    """v0 and v1 reward the same gait differently: a run's evaluation uses its own env's reward."""
    config = tiny_config(fmu_dir, episodes=1, checkpoint_every=1, env_id="nacpg/FishSwim-v0")
    run_dir = train(config, tmp_path / "run").run_dir
    assert TrainConfig.load(run_dir / "config.json").env_id == "nacpg/FishSwim-v0"
    v0_reward = evaluate_run(run_dir, animation=False)[0][0].reward
    fields = json.loads((run_dir / "config.json").read_text())
    (run_dir / "config.json").write_text(json.dumps({**fields, "env_id": "nacpg/FishSwim-v1"}))
    v1_reward = evaluate_run(run_dir, animation=False)[0][0].reward
    del fields["env_id"]
    (run_dir / "config.json").write_text(json.dumps(fields))
    assert evaluate_run(run_dir, animation=False)[0][0].reward == v0_reward
    assert v0_reward == pytest.approx(200 * 0.300**2 - 100 * 0.125, abs=1.0)  # raw, world frame
    assert v1_reward < v0_reward - 5  # the paper scale: the initial gait's sway costs 24
    (run_dir / "config.json").write_text(json.dumps({**fields, "env_id": "CartPole-v1"}))
    with pytest.raises(RunError, match="env_id = 'CartPole-v1' is not an env of this package; "
                                       "known: nacpg/FishSwim-v0, nacpg/FishSwim-v1"):
        TrainConfig.load(run_dir / "config.json")


def test_training_goes_on_through_cosimulation_failures(fmu_dir, tmp_path):
    config = tiny_config(fmu_dir, episodes=3)
    config.env_kwargs.update(scenario=str(diverging_scenario(tmp_path)), max_episode_steps=30)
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
