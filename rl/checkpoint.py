"""What a run folder keeps between episodes: the episode log, the run state and its
checkpoints, and the best gait.

``episodes.csv`` has a row per episode (:data:`EPISODE_COLUMNS`), written as it ends;
``checkpoint/`` holds the model, the replay buffer and :class:`RunState`, swapped in whole;
``best_parameters.json`` the best gait with its reward. A killed run resumes from its checkpoint
and loses at most the episodes since it.

A run folder is data, never code: nothing in it is unpickled. ``model.zip`` is SB3's (``DQN.load``
reads it, for those who trust it), but :func:`load_agent` takes from it only the weights and the
optimizer state (``torch.load(weights_only=True)``) and four counters from its JSON, into an agent
rebuilt from the run's ``config.json``; the replay buffer is kept as plain arrays
(``replay_buffer.npz``, read with ``allow_pickle=False``).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import pickle
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.buffers import ReplayBuffer

from nacpg_cosim.rl.config import RunError
from nacpg_cosim.rl.swim import GAIT_VARIABLES

CHECKPOINT = "checkpoint"
REPLAY_BUFFER = "replay_buffer.npz"
LEGACY_REPLAY_BUFFER = "replay_buffer.pkl"
"""The replay buffer as cpg-rl kept it before run folders were data: a pickle, never loaded."""
AGENT_COUNTERS = ("num_timesteps", "_n_calls", "_n_updates", "_episode_num")
"""What of SB3's saved attributes a resume needs besides the weights: the steps taken, the calls
that time the target network's copies, the gradient steps and the episodes. The rest (schedules,
spaces) is rebuilt from the configuration."""
BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
"""The arrays of SB3's ReplayBuffer that ``replay_buffer.npz`` keeps, with ``pos`` and ``full``."""
MODEL_DATA_BYTES = 16 * 2**20
"""The largest ``data`` member of a model.zip read (SB3 writes some tens of kB)."""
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
    save_replay_buffer(model.replay_buffer, new / REPLAY_BUFFER)
    (new / "state.json").write_text(json.dumps(dataclasses.asdict(state), indent=1))
    shutil.rmtree(old, ignore_errors=True)
    if current.exists():
        current.rename(old)
    new.rename(current)
    shutil.rmtree(old, ignore_errors=True)
    if state.best_parameters_deg is not None:  # a heading run has no best gait
        write_best(run_dir, state)


def save_replay_buffer(buffer: ReplayBuffer, path: Path) -> None:
    """The buffer's arrays and position, as a plain ``.npz``."""
    with open(path, "wb") as handle:
        np.savez(handle, pos=np.int64(buffer.pos), full=np.bool_(buffer.full),
                 **{name: getattr(buffer, name) for name in BUFFER_ARRAYS})


def _read_member(archive: zipfile.ZipFile, name: str, limit: int) -> bytes:
    """A member of a zip, refused before it is read if it is larger than ``limit`` bytes."""
    size = archive.getinfo(name).file_size
    if size > limit:
        raise ValueError(f"{name} has {size} bytes, more than the {limit} an agent of this "
                         "configuration takes")
    return archive.read(name)


def _tensors(payload: bytes, what: str) -> dict:
    state = torch.load(io.BytesIO(payload), map_location="cpu", weights_only=True)
    if not isinstance(state, dict):
        raise ValueError(f"{what} is not a state dict")
    return state


def load_agent(model: DQN, path: Path) -> None:
    """Put into ``model`` (a new agent of the run's configuration) the weights, the optimizer
    state and :data:`AGENT_COUNTERS` of the SB3 ``model.zip`` at ``path``, unpickling nothing;
    RunError says what is wrong with a file that is not such an agent."""
    weights_bytes = sum(p.numel() * p.element_size() for p in model.policy.parameters())
    limit = 4 * weights_bytes + 2**20  # the policy holds the Q-network and its target; Adam twice
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(_read_member(archive, "data", MODEL_DATA_BYTES))
            policy = _tensors(_read_member(archive, "policy.pth", limit), "policy.pth")
            optimizer = _tensors(_read_member(archive, "policy.optimizer.pth", limit),
                                 "policy.optimizer.pth")
        counters = {name: data[name] for name in AGENT_COUNTERS}
        bad = [f"{name} = {value!r}" for name, value in counters.items()
               if type(value) is not int or value < 0]
        if bad:
            raise ValueError(f"{', '.join(bad)}: expected integers >= 0")
        model.policy.load_state_dict(policy)
        if not all(torch.isfinite(t).all() for t in model.policy.state_dict().values()):
            raise ValueError("a weight is not finite")
        model.policy.optimizer.load_state_dict(optimizer)
        for parameter in model.policy.parameters():
            moments = model.policy.optimizer.state.get(parameter, {})
            if any(moments[key].shape != parameter.shape
                   for key in ("exp_avg", "exp_avg_sq") if key in moments):
                raise ValueError("the optimizer state does not fit the network")
    except FileNotFoundError:
        raise RunError(f"{path}: no trained agent") from None
    except (OSError, EOFError, KeyError, ValueError, TypeError, AttributeError, RuntimeError,
            zipfile.BadZipFile, pickle.UnpicklingError) as error:
        raise RunError(f"{path}: not an agent of this run's configuration "
                       f"({type(error).__name__}: {error})") from None
    for name, value in counters.items():
        setattr(model, name, value)


def load_replay_buffer(model: DQN, path: Path, n_envs: int) -> None:
    """Give ``model`` the replay buffer kept at ``path`` by a training of ``n_envs`` envs, read
    as plain arrays; every array must have the shape and type this configuration's has."""
    if not path.exists() and (path.parent / LEGACY_REPLAY_BUFFER).exists():
        raise RunError(f"{path.parent / LEGACY_REPLAY_BUFFER}: a replay buffer of an older cpg-rl, "
                       "kept as a pickle, which could run code when loaded: it is not loaded "
                       "(a new training, or optimize without --gradient-steps, needs none)")
    buffer = ReplayBuffer(model.buffer_size, model.observation_space, model.action_space,
                          device=model.device, n_envs=n_envs, **model.replay_buffer_kwargs)
    expected = {name: getattr(buffer, name) for name in BUFFER_ARRAYS}
    expected.update(pos=np.zeros((), np.int64), full=np.zeros((), np.bool_))
    try:
        with np.load(path, allow_pickle=False) as stored:
            for name, like in expected.items():
                size = stored.zip.getinfo(f"{name}.npy").file_size
                if size > like.nbytes + 4096:  # refused before it is read, if larger than it can be
                    raise ValueError(f"{name} has {size} bytes, more than this buffer's {like.nbytes}")
                array = stored[name]
                if array.shape != like.shape or array.dtype != like.dtype:
                    raise ValueError(f"{name} is {array.dtype}{list(array.shape)}, expected "
                                     f"{like.dtype}{list(like.shape)}")
                if not np.isfinite(array).all():
                    raise ValueError(f"{name} has a value that is not finite")
                expected[name] = array
    except FileNotFoundError:
        raise RunError(f"{path}: no replay buffer") from None
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as error:
        raise RunError(f"{path}: not a replay buffer of this run's configuration "
                       f"({type(error).__name__}: {error})") from None
    position, full = int(expected.pop("pos")), bool(expected.pop("full"))
    if not 0 <= position < buffer.buffer_size:
        raise RunError(f"{path}: pos = {position} is outside the buffer's {buffer.buffer_size} rows")
    for name, array in expected.items():
        setattr(buffer, name, array)
    buffer.pos, buffer.full = position, full
    model.replay_buffer = buffer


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
    """The run state of the run's latest checkpoint, checked (RunError says what is wrong)."""
    path = latest_checkpoint(run_dir) / "state.json"
    try:
        state = RunState(**json.loads(path.read_text()))
    except (OSError, ValueError, TypeError) as error:
        raise RunError(f"{path}: not a run state ({type(error).__name__}: {error})") from None
    counts = [f"{name} = {getattr(state, name)!r}" for name in ("episodes", "timesteps", "cosim_failures")
              if type(getattr(state, name)) is not int or getattr(state, name) < 0]
    figures = [f"{f.name} = {getattr(state, f.name)!r}" for f in dataclasses.fields(RunState)
               if f.type == "float" and not isinstance(getattr(state, f.name), (int, float))]
    if counts or figures:
        raise RunError(f"{path}: " + "; ".join([*(f"{c} must be an integer >= 0" for c in counts),
                                                 *(f"{f} must be a number" for f in figures)]))
    if state.best_parameters_deg is not None:
        check_gait(state.best_parameters_deg, path)
    return state


def check_gait(by_name: object, path: Path) -> dict[str, float]:
    """``by_name``, if it is a gait ``{"A_1": deg, ...}`` of finite numbers; else RunError
    naming ``path``, the file it was read from."""
    if not (isinstance(by_name, dict) and set(by_name) == set(GAIT_VARIABLES)
            and all(type(v) in (int, float) and math.isfinite(v) for v in by_name.values())):
        raise RunError(f"{path}: the gait {by_name!r} is not one of finite degrees of "
                       f"{', '.join(GAIT_VARIABLES)}")
    return by_name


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
