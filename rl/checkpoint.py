"""What a run folder keeps between episodes: the episode log, the run state and its
checkpoints, and the best gait.

``episodes.csv`` has a row per episode (:data:`EPISODE_COLUMNS`), written as it ends;
``checkpoint/`` holds the model, the replay buffer and :class:`RunState`, swapped in whole;
``best_parameters.json`` the best gait with its reward. A killed run resumes from its checkpoint
and loses at most the episodes since it.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from stable_baselines3 import DQN

from nacpg_cosim.rl.config import RunError

CHECKPOINT = "checkpoint"
EPISODE_COLUMNS = ("episode", "timesteps", "episodic_return", "mean_reward", "final_speed",
                   "final_lateral_swing", "best_reward", "cosim_failures", "wall_time")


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


def latest_checkpoint(run_dir: Path) -> Path:
    """The checkpoint folder to resume from (the previous one if a swap was cut short)."""
    for name in (CHECKPOINT, f"{CHECKPOINT}.old"):
        if (run_dir / name / "state.json").exists():
            return run_dir / name
    raise RunError(f"{run_dir}: no checkpoint to resume from")


def load_state(run_dir: Path) -> RunState:
    """The run state of the run's latest checkpoint."""
    return RunState(**json.loads((latest_checkpoint(run_dir) / "state.json").read_text()))


def truncate_episodes_csv(path: Path, episodes: int) -> None:
    """Keep the header and the first ``episodes`` rows (those the checkpoint knows)."""
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))[:episodes + 1]
    with open(path, "w", newline="") as handle:
        csv.writer(handle).writerows(rows)


def read_episodes(run_dir: Path) -> dict[str, np.ndarray]:
    """The columns of the run's ``episodes.csv``."""
    with open(run_dir / "episodes.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {name: np.array([float(row[name]) for row in rows]) for name in EPISODE_COLUMNS}
