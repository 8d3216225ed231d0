"""The paper's DQN (section 3.2) on ``nacpg/FishSwim-v0`` with Stable-Baselines3.

A run folder holds ``config.json``, ``episodes.csv`` (one row per episode, written as it ends),
``tensorboard/`` (``charts/*``, ``train/*``, the configuration as a Markdown table),
``checkpoint/`` (model, replay buffer and run state, every ``checkpoint_every`` episodes),
``best_parameters.json`` and ``training_curve.png`` (Fig. 9(a)). A killed run resumes from its
checkpoint and loses at most the episodes since it.
"""

from __future__ import annotations

import csv
import dataclasses
import inspect
import json
import logging
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from gymnasium.wrappers import RescaleObservation
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import TensorBoardOutputFormat, configure
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from nacpg_cosim import rl  # noqa: F401  (registers nacpg/FishSwim-v0)
from nacpg_cosim.orchestration.errors import ConfigError
from nacpg_cosim.rl.env import NacpgFishEnv
from nacpg_cosim.rl.swim import GAIT_VARIABLES, GaitMeasurement

logger = logging.getLogger(__name__)

ENV_ID = "nacpg/FishSwim-v0"
CHECKPOINT = "checkpoint"
EPISODE_COLUMNS = ("episode", "timesteps", "episodic_return", "mean_reward", "final_speed",
                   "final_lateral_swing", "best_reward", "cosim_failures", "wall_time")


class RunError(ValueError):
    """A configuration or run folder that cannot be used; the message says why."""


@dataclass
class TrainConfig:
    """What a training run is; saved as ``config.json`` in the run folder."""

    episodes: int = 60
    """Episodes to train (the paper's 60)."""
    seed: int = 0
    """Seeds python, numpy, torch and the env: the same seed gives the same curve."""
    hidden_layers: int = 5
    """Hidden layers of the Q-network: the paper's six-layer network has five."""
    hidden_width: int = 64
    """Units per hidden layer."""
    epsilon: float = 0.1
    """The exploration rate, fixed throughout (the paper's 0.1)."""
    learning_rate: float = 1e-3
    """Adam's step size."""
    gamma: float = 0.9
    """The discount factor: a 30-action episode looks about 10 actions ahead."""
    buffer_size: int = 10_000
    """Replay buffer capacity (transitions): the whole default run fits."""
    batch_size: int = 32
    """Transitions per gradient step."""
    learning_starts: int = 60
    """Env steps before the first gradient step (two episodes)."""
    train_freq: int = 1
    """Env steps per gradient step."""
    target_update_interval: int = 60
    """Env steps between copies of the Q-network into the target network."""
    checkpoint_every: int = 5
    """Episodes between checkpoints of the model, the replay buffer and the run state."""
    n_envs: int = 1
    """Envs stepped in parallel; above 1 they run in SB3 SubprocVecEnv worker processes."""
    env_kwargs: dict = field(default_factory=dict)
    """Arguments of :class:`nacpg_cosim.rl.env.NacpgFishEnv` (step sizes, times, reward weights, ...)."""

    def validate(self) -> None:
        """Raise RunError listing every value that cannot be used."""
        problems = [f"{name} = {getattr(self, name)!r} must be >= 1"
                    for name in ("episodes", "hidden_layers", "hidden_width", "buffer_size",
                                 "batch_size", "train_freq", "target_update_interval",
                                 "checkpoint_every", "n_envs")
                    if getattr(self, name) < 1]
        if not 0.0 <= self.epsilon <= 1.0:
            problems.append(f"epsilon = {self.epsilon!r} must be in [0, 1]")
        if not 0.0 <= self.gamma <= 1.0:
            problems.append(f"gamma = {self.gamma!r} must be in [0, 1]")
        if not self.learning_rate > 0:
            problems.append(f"learning_rate = {self.learning_rate!r} must be > 0")
        known = set(inspect.signature(NacpgFishEnv).parameters) - {"render_mode"}
        problems += [f"unknown env argument {name!r}; known: {', '.join(sorted(known))}"
                     for name in self.env_kwargs if name not in known]
        if problems:
            raise RunError("; ".join(problems))

    @classmethod
    def load(cls, path: Path) -> TrainConfig:
        try:
            return cls(**json.loads(path.read_text()))
        except (OSError, TypeError, json.JSONDecodeError) as error:
            raise RunError(f"{path}: not a training configuration ({error})") from error


def make_env(env_kwargs: dict, **overrides) -> gym.Env:
    """The env as the agent sees it: observations rescaled to [-1, 1]."""
    env = gym.make(ENV_ID, **{**env_kwargs, **overrides})
    return RescaleObservation(env, np.float32(-1.0), np.float32(1.0))


def check_env_kwargs(env_kwargs: dict) -> None:
    """Raise RunError if the env refuses these arguments (it is built once, then closed)."""
    try:
        make_env(env_kwargs).close()
    except (ValueError, TypeError, ConfigError) as error:
        raise RunError(f"env arguments {env_kwargs}: {error}") from error


def make_vec_env(config: TrainConfig) -> VecEnv:
    factories = [lambda: make_env(config.env_kwargs)] * config.n_envs
    return SubprocVecEnv(factories) if config.n_envs > 1 else DummyVecEnv(factories)


def make_agent(config: TrainConfig, env: VecEnv) -> DQN:
    """SB3's DQN as the paper has it: a six-layer Q-network, epsilon fixed at 0.1."""
    return DQN(
        "MlpPolicy", env, learning_rate=config.learning_rate, buffer_size=config.buffer_size,
        learning_starts=config.learning_starts, batch_size=config.batch_size, gamma=config.gamma,
        train_freq=config.train_freq, gradient_steps=1,
        target_update_interval=config.target_update_interval,
        exploration_initial_eps=config.epsilon, exploration_final_eps=config.epsilon,
        policy_kwargs={"net_arch": [config.hidden_width] * config.hidden_layers},
        seed=config.seed, device="cpu", verbose=0)


def parameters_by_name(parameters: np.ndarray) -> dict[str, float]:
    """``{"A_1": deg, ...}`` of a gait in rad."""
    return {name: round(math.degrees(v), 9) for name, v in zip(GAIT_VARIABLES, parameters)}


def gait_from_names(by_name: dict[str, float]) -> np.ndarray:
    """The gait [rad] of a ``{"A_1": deg, ...}`` mapping."""
    return np.radians([by_name[name] for name in GAIT_VARIABLES])


@dataclass
class RunState:
    """Where a run is, saved with each checkpoint."""

    episodes: int = 0
    """Episodes completed."""
    timesteps: int = 0
    """Env steps taken, over all envs."""
    best_reward: float = -math.inf
    """The highest reward measured, over all envs."""
    best_parameters_deg: dict | None = None
    """Its gait, ``{"A_1": deg, ...}``."""
    best_speed: float = math.nan
    """Its speed [m/s]."""
    best_lateral_swing: float = math.nan
    """Its V_range [m/s]."""
    cosim_failures: int = 0
    """Episodes ended by a co-simulation failure."""
    wall_time: float = 0.0
    """Seconds of training, over every resumption."""
    simulated_time: float = 0.0
    """Seconds simulated, resets included, over every resumption."""
    cosim_wall_time: float = 0.0
    """Wall-clock seconds spent in the co-simulation, over every resumption."""


class TrainingLog(BaseCallback):
    """Per episode: a CSV row, TensorBoard charts, the best gait shared by every env, and
    checkpoints; stops training after ``config.episodes`` episodes."""

    def __init__(self, config: TrainConfig, run_dir: Path, state: RunState) -> None:
        super().__init__()
        self._config, self._run_dir, self.state = config, run_dir, state
        self._returns: np.ndarray | None = None
        self._lengths: np.ndarray | None = None
        self._started = time.perf_counter()
        self._before = dataclasses.replace(state)
        self._csv = open(run_dir / "episodes.csv", "a", newline="")
        self._writer = csv.writer(self._csv)
        if self._csv.tell() == 0:
            self._writer.writerow(EPISODE_COLUMNS)

    def _on_training_start(self) -> None:
        self._returns = np.zeros(self.training_env.num_envs)
        self._lengths = np.zeros(self.training_env.num_envs, dtype=int)
        for output in self.logger.output_formats:
            if isinstance(output, TensorBoardOutputFormat):
                table = "\n".join(f"|{k}|{v}|" for k, v in dataclasses.asdict(self._config).items())
                output.writer.add_text("hyperparameters", f"|param|value|\n|-|-|\n{table}")

    def _on_step(self) -> bool:
        rewards, dones, infos = self.locals["rewards"], self.locals["dones"], self.locals["infos"]
        self._returns += rewards
        self._lengths += 1
        for index in np.flatnonzero(dones):
            self._episode_done(index, infos[index])
            if self.state.episodes >= self._config.episodes:
                return False
        return True

    def _share_best(self) -> None:
        """Adopt the best of every env's best, and give it to every env (their resets use it)."""
        env = self.training_env
        rewards = env.get_attr("best_reward")
        best = int(np.argmax(rewards))
        if rewards[best] > self.state.best_reward:
            parameters = env.get_attr("best_parameters", [best])[0]
            measurement = env.get_attr("best_measurement", [best])[0]
            self.state.best_reward = float(rewards[best])
            self.state.best_parameters_deg = parameters_by_name(parameters)
            self.state.best_speed = measurement.speed
            self.state.best_lateral_swing = measurement.lateral_swing
            if env.num_envs > 1:
                env.env_method("remember_best", parameters, rewards[best], measurement)

    def _episode_done(self, index: int, info: dict) -> None:
        state = self.state
        state.episodes += 1
        state.timesteps = self.num_timesteps
        state.wall_time = self._before.wall_time + time.perf_counter() - self._started
        for name in ("simulated_time", "cosim_wall_time"):
            setattr(state, name, getattr(self._before, name)
                    + sum(self.training_env.get_attr(name)))
        if "cosim_error" in info:
            state.cosim_failures += 1
            logger.warning("episode %d: co-simulation failure (%d so far): %s", state.episodes,
                           state.cosim_failures, info["cosim_error"])
        self._share_best()
        episodic_return, length = float(self._returns[index]), int(self._lengths[index])
        self._returns[index], self._lengths[index] = 0.0, 0
        self._writer.writerow((state.episodes, state.timesteps, episodic_return,
                               episodic_return / length, info["speed"], info["lateral_swing"],
                               state.best_reward, state.cosim_failures, state.wall_time))
        self._csv.flush()
        for tag, value in (("charts/episodic_return", episodic_return),
                           ("charts/episodic_length", length),
                           ("charts/mean_reward", episodic_return / length),
                           ("charts/best_reward", state.best_reward),
                           ("charts/speed", info["speed"]),
                           ("charts/lateral_swing", info["lateral_swing"]),
                           ("charts/cosim_failures", state.cosim_failures),
                           ("charts/SPS", state.timesteps / max(state.wall_time, 1e-9))):
            self.logger.record(tag, value)
        self.logger.dump(step=state.episodes)
        if state.episodes % self._config.checkpoint_every == 0:
            save_checkpoint(self.model, self._run_dir, state)

    def _on_training_end(self) -> None:
        self._csv.close()


def save_checkpoint(model: DQN, run_dir: Path, state: RunState) -> None:
    """Write model, replay buffer and state to ``checkpoint.new``, then swap it in."""
    new, current, old = (run_dir / f"{CHECKPOINT}{s}" for s in (".new", "", ".old"))
    shutil.rmtree(new, ignore_errors=True)
    new.mkdir()
    model.save(new / "model.zip")
    model.save_replay_buffer(new / "replay_buffer.pkl")
    (new / "state.json").write_text(json.dumps(dataclasses.asdict(state), indent=1))
    shutil.rmtree(old, ignore_errors=True)
    if current.exists():
        current.rename(old)
    new.rename(current)
    shutil.rmtree(old, ignore_errors=True)
    write_best(run_dir, state)


def write_best(run_dir: Path, state: RunState) -> None:
    (run_dir / "best_parameters.json").write_text(json.dumps({
        "parameters_deg": state.best_parameters_deg, "reward": state.best_reward,
        "speed": state.best_speed, "lateral_swing": state.best_lateral_swing,
        "episodes": state.episodes}, indent=1))


def _latest_checkpoint(run_dir: Path) -> Path:
    for name in (CHECKPOINT, f"{CHECKPOINT}.old"):
        if (run_dir / name / "state.json").exists():
            return run_dir / name
    raise RunError(f"{run_dir}: no checkpoint to resume from")


def load_state(run_dir: Path) -> RunState:
    """The run state of the run's latest checkpoint."""
    return RunState(**json.loads((_latest_checkpoint(run_dir) / "state.json").read_text()))


def _truncate_episodes_csv(path: Path, episodes: int) -> None:
    """Keep the header and the first ``episodes`` rows (those the checkpoint knows)."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))[:episodes + 1]
    with open(path, "w", newline="") as handle:
        csv.writer(handle).writerows(rows)


@dataclass
class TrainResult:
    run_dir: Path
    state: RunState


def train(config: TrainConfig, run_dir: Path, resume: bool = False) -> TrainResult:
    """Train (or resume) a run in ``run_dir``; returns where it ended."""
    config.validate()
    check_env_kwargs(config.env_kwargs)
    torch.set_num_threads(1)
    if resume:
        checkpoint = _latest_checkpoint(run_dir)
        state = load_state(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    env = make_vec_env(config)
    try:
        if resume:
            model = DQN.load(checkpoint / "model.zip", env=env, device="cpu")
            model.load_replay_buffer(checkpoint / "replay_buffer.pkl")
            _truncate_episodes_csv(run_dir / "episodes.csv", state.episodes)
            env.reset()  # the seeded first reset forgets any best; then restore the run's
            if state.best_parameters_deg is not None:
                env.env_method("remember_best", gait_from_names(state.best_parameters_deg),
                               state.best_reward,
                               GaitMeasurement(state.best_speed, state.best_lateral_swing))
            model._last_obs = env.reset()
        else:
            (run_dir / "config.json").write_text(json.dumps(dataclasses.asdict(config), indent=1))
            (run_dir / "episodes.csv").unlink(missing_ok=True)
            state = RunState()
            model = make_agent(config, env)
        model.set_logger(configure(str(run_dir / "tensorboard"), ["tensorboard"]))
        log = TrainingLog(config, run_dir, state)
        remaining = config.episodes - state.episodes
        if remaining > 0:
            max_steps = remaining * env.get_attr("max_actions", [0])[0] + 1
            model.learn(max_steps, callback=log, reset_num_timesteps=not resume,
                        log_interval=None)
        save_checkpoint(model, run_dir, log.state)
    finally:
        env.close()
    plot_training_curve(run_dir)
    return TrainResult(run_dir, log.state)


def read_episodes(run_dir: Path) -> dict[str, np.ndarray]:
    with open(run_dir / "episodes.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {name: np.array([float(row[name]) for row in rows]) for name in EPISODE_COLUMNS}


def plot_training_curves(runs: dict[str, Path], path: Path, reference: tuple[str, float] | None = None,
                         title: str = "DQN training on nacpg/FishSwim-v0 (Fig. 9(a))") -> Path:
    """Fig. 9(a) of each run, labelled by its key: the mean reward per action of each episode
    (solid), the best reward so far (dashed), and a ``(label, reward)`` reference line."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6, 3.5))
    axes = figure.subplots()
    for (label, run_dir), colour in zip(runs.items(), (f"C{i}" for i in range(len(runs)))):
        episodes = read_episodes(run_dir)
        axes.plot(episodes["episode"], episodes["mean_reward"], color=colour, lw=1,
                  label=f"{label}mean reward per action")
        axes.plot(episodes["episode"], episodes["best_reward"], color=colour, ls="--",
                  label=f"{label}best reward so far")
    if reference is not None:
        axes.axhline(reference[1], color="black", lw=0.8, ls=":", label=reference[0])
    axes.set_xlabel("episode")
    axes.set_ylabel("reward")
    axes.set_title(title)
    axes.legend(fontsize=7 if len(runs) > 1 else None)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    return path


def plot_training_curve(run_dir: Path) -> Path:
    """Fig. 9(a) of one run: ``training_curve.png`` in its folder."""
    return plot_training_curves({"": run_dir}, run_dir / "training_curve.png")
