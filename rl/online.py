"""Online tuning (section 4.2): the trained agent, greedy, tunes the gait during one long swim,
on the fish it was trained on or a changed one, and with ``gradient_steps`` learns as it swims
(``cpg-rl optimize``)."""

from __future__ import annotations

import csv
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.logger import configure

from nacpg_cosim.rl.checkpoint import CHECKPOINT, REPLAY_BUFFER, load_agent, load_replay_buffer
from nacpg_cosim.rl.config import RunError, TrainConfig
from nacpg_cosim.rl.env import NOOP, NacpgFishEnv
from nacpg_cosim.rl.evaluate import load_run
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.gait import gait_from_names, parameters_by_name
from nacpg_cosim.rl.train import make_agent

ONLINE_MODEL = "optimize_model.zip"
"""The agent as ``optimize_online`` left it, learning, in the run folder."""


def greedy_moving_action(model: DQN, observation: np.ndarray, env: NacpgFishEnv) -> int:
    """The agent's highest-valued action that changes the gait, or the no-op if it values
    staying more (epsilon = 0). An action that changes nothing (at a bound, or refused by the
    prior rule) would be chosen again and again in the same state: the swim would stall."""
    with torch.no_grad():
        values = model.q_net(model.policy.obs_to_tensor(observation)[0])[0].numpy()
    return next(int(a) for a in np.argsort(-values, kind="stable")
                if a == NOOP or env.moves_gait(a))


def learn_online(model: DQN, observation: np.ndarray, action: int, reward: float,
                 next_observation: np.ndarray, terminated: bool, gradient_steps: int) -> None:
    """One transition of the swim into the replay buffer (in every env's column of a buffer
    filled by several envs), then ``gradient_steps`` of DQN on the buffer, the target network
    copied every ``target_update_interval`` transitions as in training."""
    columns = model.replay_buffer.n_envs
    model.replay_buffer.add(np.repeat(observation[None], columns, axis=0),
                            np.repeat(next_observation[None], columns, axis=0),
                            np.full((columns, 1), action), np.full(columns, reward),
                            np.full(columns, terminated), [{}] * columns)
    model.num_timesteps += 1
    model.train(gradient_steps, model.batch_size)
    if model.num_timesteps % model.target_update_interval == 0:
        model.q_net_target.load_state_dict(model.q_net.state_dict())


def trained_agent(config: TrainConfig, checkpoint: Path, env: gym.Env,
                  replay_buffer: bool = False) -> DQN:
    """The agent of a run's checkpoint on ``env``, rebuilt from its configuration and given the
    checkpoint's weights (and, with ``replay_buffer``, the training's replay buffer)."""
    model = make_agent(config, env)
    load_agent(model, checkpoint / "model.zip")
    if replay_buffer:
        load_replay_buffer(model, checkpoint / REPLAY_BUFFER, config.n_envs)
    return model


def optimize_online(run_dir: Path, actions: int, fish_values: dict[str, float] | None = None,
                    gradient_steps: int = 0) -> list[dict]:
    """The trained agent tunes the gait during one swim of ``actions`` actions that starts on
    the run's best gait; rows go to optimize.csv. It acts greedily (epsilon = 0,
    :func:`greedy_moving_action`) and, with ``gradient_steps`` >= 1, learns as it swims (the
    paper's section 4.2): each transition joins the training's replay buffer and is followed
    by that many gradient steps (:func:`learn_online`), and the agent so learned is saved as
    ``optimize_model.zip`` beside optimize.csv; 0 keeps the network fixed. The run's checkpoint
    is left as it was. ``fish_values`` change the fish (over the run's own), e.g.
    ``{"head.mass": 1.69}``: the agent tunes a fish it was not trained on, with that fish's
    reward (its own paper scale)."""
    if gradient_steps < 0:
        raise RunError(f"gradient_steps = {gradient_steps!r} must be >= 0")
    config, best = load_run(run_dir)
    checkpoint = run_dir / CHECKPOINT
    torch.set_num_threads(1)
    fish = {**config.env_kwargs.get("fish_values", {}), **(fish_values or {})}
    env = make_env(config.env_kwargs, env_id=config.env_id, max_episode_steps=actions, fish_values=fish,
                   initial_parameters=tuple(gait_from_names(best["parameters_deg"])))
    rows = []
    try:
        model = trained_agent(config, checkpoint, env, replay_buffer=gradient_steps > 0)
        if gradient_steps:
            model.set_logger(configure(None, []))
            model.set_random_seed(config.seed)
        observation, info = env.reset(seed=config.seed)
        rows.append({"action": "start", "reward": info["reward"], "speed": info["speed"],
                     "lateral_swing": info["lateral_swing"], **parameters_by_name(info["parameters"])})
        done = False
        while not done:
            action = greedy_moving_action(model, observation, env.unwrapped)
            next_observation, reward, terminated, truncated, info = env.step(action)
            if gradient_steps:
                learn_online(model, observation, action, reward, next_observation, terminated,
                             gradient_steps)
            observation, done = next_observation, terminated or truncated
            rows.append({"action": info["action"], "reward": reward, "speed": info["speed"],
                         "lateral_swing": info["lateral_swing"],
                         **parameters_by_name(info["parameters"])})
    finally:
        env.close()
    if gradient_steps:
        model.save(run_dir / ONLINE_MODEL)
    else:  # the one there learned on another swim than this optimize.csv's
        (run_dir / ONLINE_MODEL).unlink(missing_ok=True)
    with open(run_dir / "optimize.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return rows


def summarize_rows(rows: list[dict], swing: str) -> str:
    best = max(rows, key=lambda row: row["reward"])
    degrees = [round(v, 1) for k, v in best.items() if k.startswith(("A_", "dphi_"))]
    return (f"start reward {rows[0]['reward']:.3f}, last {rows[-1]['reward']:.3f}, best "
            f"{best['reward']:.3f} at {degrees} deg ({best['speed']:.4f} m/s, {swing} "
            f"{best['lateral_swing']:.4f} m/s); {len(rows) - 1} actions, "
            f"{sum(1 for r in rows if r['action'] == 'no-op')} of them no-ops")
