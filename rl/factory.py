"""The envs of a run, made from its ``env_kwargs``, as the agent sees them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import RescaleObservation
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from nacpg_cosim import rl  # registers the envs
from nacpg_cosim.orchestration.errors import ConfigError
from nacpg_cosim.rl.config import RunError, TrainConfig
from nacpg_cosim.rl.wrappers import ResetToBestGait

ENV_ID = "nacpg/FishSwim-v1"


def episode_steps(env_kwargs: dict) -> int:
    """Actions per episode: ``max_episode_steps``, else the registered 30."""
    return env_kwargs.get("max_episode_steps", gym.spec(ENV_ID).max_episode_steps)


def make_env(env_kwargs: dict, *, env_id: str = ENV_ID, reset_to_best: bool = False,
             **overrides) -> gym.Env:
    """``gym.make`` of ``env_id`` (``env_kwargs``, then ``overrides``), observations rescaled to
    [-1, 1]; with ``reset_to_best``, episodes start on the best gait so far (the paper's)."""
    env = gym.make(env_id, **{**env_kwargs, **overrides})
    if reset_to_best:
        env = ResetToBestGait(env)
    return RescaleObservation(env, np.float32(-1.0), np.float32(1.0))


def check_env(config: TrainConfig) -> None:
    """Raise RunError if the run's env refuses its arguments (it is built once, then closed)."""
    try:
        make_env(config.env_kwargs, env_id=config.env_id).close()
    except (ValueError, TypeError, ConfigError) as error:
        raise RunError(f"env arguments {config.env_kwargs}: {error}") from error


def make_vec_env(config: TrainConfig) -> VecEnv:
    """The training envs: ``n_envs`` of them, each resetting to its best gait (a gait env's)."""
    tunes_gait = config.env_id in rl.GAIT_ENV_IDS
    factories = [lambda: make_env(config.env_kwargs, env_id=config.env_id, reset_to_best=tunes_gait)] * config.n_envs
    return SubprocVecEnv(factories) if config.n_envs > 1 else DummyVecEnv(factories)
