"""Training: the paper's DQN (section 3.2) on ``nacpg/FishSwim-v1`` with Stable-Baselines3.

``train(config, run_dir)`` fills a run folder with ``config.json``, ``episodes.csv`` (a row per
episode, written as it ends), ``tensorboard/`` (``charts/*``, ``train/*``, the configuration as a
Markdown table), ``checkpoint/`` (model, replay buffer and run state, every
``checkpoint_every`` episodes), ``best_parameters.json`` and ``training_curve.png``
(Fig. 9(a)); ``train(config, run_dir, resume=True)`` continues it from its checkpoint.

Reading order: :mod:`nacpg_cosim.rl.config` (the configuration), :mod:`nacpg_cosim.rl.factory` (the envs),
:mod:`nacpg_cosim.rl.wrappers` (the reset to the best gait), :mod:`nacpg_cosim.rl.gait`, then this module (the agent,
the callbacks of each step, the loop), :mod:`nacpg_cosim.rl.checkpoint` and :mod:`nacpg_cosim.rl.plots`.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import logging
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, StopTrainingOnMaxEpisodes
from stable_baselines3.common.logger import TensorBoardOutputFormat, configure
from stable_baselines3.common.vec_env import VecEnv

from nacpg_cosim.rl import GAIT_ENV_IDS
from nacpg_cosim.rl.checkpoint import (
    CHECKPOINT,
    EPISODE_COLUMNS,
    LEGACY_REPLAY_BUFFER,
    REPLAY_BUFFER,
    RunState,
    latest_checkpoint,
    load_agent,
    load_replay_buffer,
    load_state,
    save_checkpoint,
    truncate_episodes_csv,
)
from nacpg_cosim.rl.config import RunError, TrainConfig, make_run_folder
from nacpg_cosim.rl.factory import check_env, episode_steps, make_vec_env
from nacpg_cosim.rl.gait import gait_from_names, parameters_by_name
from nacpg_cosim.rl.plots import plot_training_curve
from nacpg_cosim.rl.polish import Polish, polish_best
from nacpg_cosim.rl.progress import Progress
from nacpg_cosim.rl.swim import GaitMeasurement

logger = logging.getLogger(__name__)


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


class ShareBest(BaseCallback):
    """At each step where an episode ended: adopt the best of every env's best gait into the
    run state, and give it to every env (their resets start on it)."""

    def __init__(self, state: RunState) -> None:
        super().__init__()
        self.state = state

    def _on_step(self) -> bool:
        if not np.any(self.locals["dones"]):
            return True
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
        return True


class EpisodeLog(BaseCallback):
    """Per episode, up to ``config.episodes``: the run state's counters, a row of
    ``episodes.csv``, the TensorBoard charts and a progress line; the configuration as a
    Markdown table in TensorBoard at the start."""

    def __init__(self, config: TrainConfig, run_dir: Path, state: RunState,
                 progress: Progress) -> None:
        super().__init__()
        self._config, self.state, self._progress = config, state, progress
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
            if self.state.episodes >= self._config.episodes:  # ended with the last one counted
                break
            self._episode_done(index, infos[index])
        return True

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
        best = (f"best reward {state.best_reward:.3f} at {state.best_parameters_deg} deg"
                if state.best_parameters_deg is not None else f"mean reward {episodic_return / length:.3f}")
        self._progress(lambda: f"episode {state.episodes}/{self._config.episodes}, {state.wall_time:.0f} s: {best}")

    def _on_training_end(self) -> None:
        self._csv.close()


class EpisodeCheckpoint(BaseCallback):
    """The checkpoint (:func:`save_checkpoint`: model, replay buffer, run state, swapped in
    whole) each time the episodes counted pass a multiple of ``every``.

    SB3's ``CheckpointCallback`` counts env steps, and episodes end early (too slow, a failed
    co-simulation); it also writes each checkpoint beside the last as pickles, where a resume
    needs one checkpoint, replaced atomically, of data only (:mod:`nacpg_cosim.rl.checkpoint`).
    """

    def __init__(self, run_dir: Path, state: RunState, every: int) -> None:
        super().__init__()
        self._run_dir, self._state, self._every = run_dir, state, every
        self._saved = state.episodes // every

    def _on_step(self) -> bool:
        if self._state.episodes // self._every > self._saved:
            self._saved = self._state.episodes // self._every
            save_checkpoint(self.model, self._run_dir, self._state)
        return True


class StopAfterEpisodes(StopTrainingOnMaxEpisodes):
    """SB3's stop after ``max_episodes`` episodes, counted over all the envs together, as
    ``--episodes`` counts them (SB3 counts ``max_episodes`` per env)."""

    def _init_callback(self) -> None:
        self._total_max_episodes = self.max_episodes


def training_callbacks(config: TrainConfig, run_dir: Path, state: RunState, remaining: int,
                       progress: Progress) -> CallbackList:
    """What runs after each env step, in this order: the best gait shared (a gait env's), the
    episode's log (which reads it), the checkpoint (of the episodes logged), and the stop after
    ``remaining`` episodes."""
    shared = [ShareBest(state)] if config.env_id in GAIT_ENV_IDS else []
    return CallbackList([*shared, EpisodeLog(config, run_dir, state, progress),
                         EpisodeCheckpoint(run_dir, state, config.checkpoint_every),
                         StopAfterEpisodes(remaining)])


OF_THE_AGENT = ("evaluation.json", "speed_curves.png", "gaits.gif", "optimize.csv",
                "optimize_model.zip")
"""What ``evaluate`` and ``optimize`` write of a trained agent: stale once it trains on."""
RUN_FILES = ("config.json", "episodes.csv", "best_parameters.json", "training_curve.png",
             *OF_THE_AGENT)
"""The files a run, its evaluation and its online tuning write into a run folder, besides
its checkpoints (:data:`CHECKPOINT_FILES`) and ``tensorboard/``."""
CHECKPOINT_FILES = ("model.zip", REPLAY_BUFFER, LEGACY_REPLAY_BUFFER, "state.json")
"""What a checkpoint folder (``checkpoint``, ``.new``, ``.old``) holds."""


def is_run_file(path: Path) -> bool:
    """Whether ``path``, in a run folder, is one a run writes (a folder: with only those)."""
    if path.is_symlink():
        return False
    if path.name in (CHECKPOINT, f"{CHECKPOINT}.new", f"{CHECKPOINT}.old"):
        return path.is_dir() and all(p.name in CHECKPOINT_FILES and p.is_file() and not p.is_symlink()
                                     for p in path.iterdir())
    if path.name == "tensorboard":
        return path.is_dir() and all(p.is_dir() or p.name.startswith("events.out.tfevents.")
                                     for p in path.rglob("*") if not p.is_symlink())
    return path.name in RUN_FILES and path.is_file()


def _listed(names: list[str]) -> str:
    return ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")


def claim_run_folder(run_dir: Path, force: bool) -> None:
    """Make ``run_dir`` ready for a new run: refuse one that holds anything (RunError naming
    what), unless ``force``, which removes a run's files there, and still refuses if there is
    anything else (a user's files are never removed)."""
    held = sorted(run_dir.iterdir()) if run_dir.is_dir() else []
    if not held:
        return
    if not force:
        raise RunError(f"--out {run_dir} is not empty ({_listed([p.name for p in held])}): a new "
                       "run would mix with what is there; --resume continues that run, --force "
                       "replaces it")
    foreign = [p.name for p in held if not is_run_file(p)]
    if foreign:
        raise RunError(f"--out {run_dir} holds what a run does not write ({_listed(foreign)}): "
                       "--force replaces a run's files only; move those away or choose another "
                       "folder")
    for path in held:
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()


@dataclass
class TrainResult:
    run_dir: Path
    state: RunState
    """The training's, as its last checkpoint keeps it."""
    polish: Polish | None
    """The final polish of the training's best gait, and the initial gait, from rest (None if
    the training measured no gait)."""


def train(config: TrainConfig, run_dir: Path, resume: bool = False, force: bool = False,
          progress: Progress | None = None) -> TrainResult:
    """Train (or resume) a run in ``run_dir``; returns where it ended. A new run needs an empty
    or absent folder, or ``force`` to replace a run's files there (:func:`claim_run_folder`).
    ``progress`` gets a line per episode (none by default)."""
    config.validate()
    check_env(config)
    torch.set_num_threads(1)
    if resume:
        checkpoint = latest_checkpoint(run_dir)
        state = load_state(run_dir)
    else:
        claim_run_folder(run_dir, force)
    make_run_folder(run_dir)
    env = make_vec_env(config)
    try:
        if resume:
            # the agent as new, then the checkpoint's weights and counters: what DQN.load did,
            # unpickling nothing; learn() starts with a reset of the envs, on the run's best gait
            model = make_agent(config, env)
            load_agent(model, checkpoint / "model.zip")
            load_replay_buffer(model, checkpoint / REPLAY_BUFFER, config.n_envs)
            truncate_episodes_csv(run_dir / "episodes.csv", state.episodes)
            for name in OF_THE_AGENT:  # of the agent before this resume
                (run_dir / name).unlink(missing_ok=True)
            if state.best_parameters_deg is not None:
                env.env_method("remember_best", gait_from_names(state.best_parameters_deg),
                               state.best_reward,
                               GaitMeasurement(state.best_speed, state.best_lateral_swing))
        else:
            (run_dir / "config.json").write_text(json.dumps(dataclasses.asdict(config), indent=1))
            state = RunState()
            model = make_agent(config, env)
        model.set_logger(configure(str(run_dir / "tensorboard"), ["tensorboard"]))
        remaining = config.episodes - state.episodes
        if remaining > 0:
            callbacks = training_callbacks(config, run_dir, state, remaining,
                                           progress or Progress(quiet=True))
            max_steps = remaining * episode_steps(config.env_kwargs) + 1
            model.learn(max_steps, callback=callbacks, reset_num_timesteps=not resume,
                        log_interval=None)
        save_checkpoint(model, run_dir, state)
    finally:
        env.close()
    polish = None
    if state.best_parameters_deg is not None:
        polish = polish_best(config, state.best_parameters_deg)
        write_polished(run_dir, state, polish)
    plot_training_curve(run_dir)
    return TrainResult(run_dir, state, polish)


def write_polished(run_dir: Path, state: RunState, polish: Polish) -> None:
    """``best_parameters.json`` of a run that ended: the polished gait, its reward, speed and
    swing from rest, with the training's best gait and the polish beside them."""
    (run_dir / "best_parameters.json").write_text(json.dumps({
        **polish.best.summary(), "episodes": state.episodes,
        "training": {"parameters_deg": state.best_parameters_deg, "reward": state.best_reward,
                     "speed": state.best_speed, "lateral_swing": state.best_lateral_swing},
        "polish": polish.summary()}, indent=1))
