"""What a training run is: :class:`TrainConfig`, saved as ``config.json`` in the run folder.

Each field has its docstring right under it (CleanRL's ``Args``); ``cpg-rl train`` makes an
option of every field from them (read as the fish's parameter table is,
:func:`~nacpg_cosim.fish.parameters.field_docstrings`), so the two cannot drift apart.
"""

from __future__ import annotations

import inspect
import json
import typing
from dataclasses import dataclass, field
from pathlib import Path

from nacpg_cosim.rl import ENV_IDS, GAIT_ENV_IDS, LITERAL_READING

UNRECORDED_ENV_ID = "nacpg/FishSwim-v0"
"""The env of a config.json that does not name one: it was written before ``env_id`` was kept,
and the run folders of those days are v0's (a v1 one of then needs ``"env_id":
"nacpg/FishSwim-v1"`` added)."""


LIMITS = {"episodes": 10**6, "hidden_layers": 100, "hidden_width": 10_000, "buffer_size": 10**6,
          "batch_size": 10**5, "n_envs": 64, "max_episode_steps": 10**6}
"""The largest value of each size a training takes, checked before anything is allocated: a
replay buffer of 10^6 transitions holds about 90 MB; 64 envs are 64 processes."""
MAX_NETWORK_WEIGHTS = 10**7
"""The largest ``hidden_layers x hidden_width^2`` (about the Q-network's weights: 40 MB of them,
held four times with the target network and Adam's moments)."""
MAX_SEED = 2**32 - 1
"""numpy's and SB3's seeds are 32-bit unsigned."""


class RunError(ValueError):
    """A configuration or run folder that cannot be used; the message says why."""


def make_run_folder(folder: Path) -> None:
    """Create ``folder`` (and its parents) before a run's work, so that one which cannot be
    written is a RunError naming it, found before anything is computed."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunError(f"the folder {folder} cannot be written: {error.strerror or error}") from None


def env_arguments(env_id: str = GAIT_ENV_IDS[-1]) -> list[str]:
    """The keys of ``TrainConfig.env_kwargs`` for ``env_id``: the env's arguments, and
    ``gym.make``'s ``max_episode_steps``."""
    import gymnasium as gym  # the rl extra
    from gymnasium.envs.registration import load_env_creator

    env_class = load_env_creator(gym.spec(env_id).entry_point)
    return sorted((set(inspect.signature(env_class).parameters) - {"render_mode"})
                  | {"max_episode_steps"})


def require_gait_run(config: TrainConfig, what: str) -> None:
    """Raise RunError naming ``what`` unless ``config`` trains a gait env (a run with a best gait)."""
    if config.env_id not in GAIT_ENV_IDS:
        raise RunError(f"{what}: a {config.env_id} run has no best gait, which this command reads "
                       f"(of {', '.join(GAIT_ENV_IDS)} runs); benchmarks/heading_rl.py evaluates "
                       "its agents")


def swing_name(env_id: str, env_kwargs: dict) -> str:
    """How cpg-rl's output names the swing a run's reward reads, as gaits.gif's captions do:
    "head sway" across the head's axis (v1's default), "V_range" across the mean path (v0's,
    and ``orchestrate``'s V_range)."""
    from nacpg_cosim.fish.animation import SWING_CAPTIONS
    from nacpg_cosim.rl.env import NacpgFishEnv

    default = inspect.signature(NacpgFishEnv).parameters["swing_frame"].default
    reading = LITERAL_READING if env_id == "nacpg/FishSwim-v0" else {}
    return SWING_CAPTIONS[{**reading, **env_kwargs}.get("swing_frame", default)]


@dataclass
class TrainConfig:
    """The paper's DQN (section 3.2) on ``nacpg/FishSwim-v1``, and how the run is kept."""

    env_id: str = "nacpg/FishSwim-v1"
    """The registered env: nacpg/FishSwim-v1 (the paper reading), v0 (the literal one), nacpg/FishHeading-v0."""
    episodes: int = 180
    """Episodes to train: three times the paper's 60, which this fish's training has not converged by."""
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
    polish_rounds: int = 50
    """Moves of the final greedy polish of the best gait by the agent's actions, swum from rest; 0: none."""
    env_kwargs: dict = field(default_factory=dict, metadata={"option": "--env"})
    """Arguments of the env (step sizes [rad], times [s], reward weights, max_episode_steps, ...)."""

    def validate(self) -> None:
        """Raise RunError listing every value that cannot be used."""
        wrong_types = self._wrong_types()
        if wrong_types:
            raise RunError("; ".join(wrong_types))
        problems = [f"{name} = {getattr(self, name)!r} must be >= 1"
                    for name in ("episodes", "hidden_layers", "hidden_width", "buffer_size",
                                 "batch_size", "train_freq", "target_update_interval",
                                 "checkpoint_every", "n_envs")
                    if getattr(self, name) < 1]
        sizes = {name: getattr(self, name) for name in LIMITS if hasattr(self, name)}
        sizes["max_episode_steps"] = self.env_kwargs.get("max_episode_steps", 1)
        problems += [f"{name} = {value!r} is more than the limit, {LIMITS[name]}"
                     for name, value in sizes.items()
                     if isinstance(value, int) and value > LIMITS[name]]
        if self.hidden_layers * self.hidden_width**2 > MAX_NETWORK_WEIGHTS:
            problems.append(f"hidden_layers x hidden_width^2 = {self.hidden_layers} x "
                            f"{self.hidden_width}^2 is more than the limit, {MAX_NETWORK_WEIGHTS}")
        if not 0 <= self.seed <= MAX_SEED:
            problems.append(f"seed = {self.seed!r} must be in [0, {MAX_SEED}]")
        if not 0.0 <= self.epsilon <= 1.0:
            problems.append(f"epsilon = {self.epsilon!r} must be in [0, 1]")
        if not 0.0 <= self.gamma <= 1.0:
            problems.append(f"gamma = {self.gamma!r} must be in [0, 1]")
        if not self.learning_rate > 0:
            problems.append(f"learning_rate = {self.learning_rate!r} must be > 0")
        if self.polish_rounds < 0:
            problems.append(f"polish_rounds = {self.polish_rounds!r} must be >= 0")
        if self.learning_starts < 0:
            problems.append(f"learning_starts = {self.learning_starts!r} must be >= 0")
        if self.env_id not in ENV_IDS:
            problems.append(f"env_id = {self.env_id!r} is not an env of this package; known: "
                            f"{', '.join(ENV_IDS)}")
        if self.env_id in ENV_IDS:
            known = env_arguments(self.env_id)
            problems += [f"unknown env argument {name!r}; known: {', '.join(known)}"
                         for name in self.env_kwargs if name not in known]
        steps = self.env_kwargs.get("max_episode_steps", 1)
        if not (isinstance(steps, int) and steps >= 1):
            problems.append(f"max_episode_steps = {steps!r} must be an integer >= 1")
        if problems:
            raise RunError("; ".join(problems))

    def _wrong_types(self) -> list[str]:
        """A problem per field whose value is not of its type (a float field takes an int)."""
        accepted = {int: (int,), float: (int, float), str: (str,), dict: (dict,)}
        problems = []
        for name, kind in typing.get_type_hints(type(self)).items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, accepted[kind]):
                problems.append(f"{name} = {value!r} must be a{'n' if kind is int else ''} "
                                f"{kind.__name__}")
        return problems

    @classmethod
    def load(cls, path: Path) -> TrainConfig:
        """A run folder's ``config.json``, checked (RunError says what is wrong with it)."""
        try:
            fields = json.loads(path.read_text())
            env_kwargs = fields.get("env_kwargs", {})
            if "max_actions" in env_kwargs:  # its name until the TimeLimit wrapper counted them
                env_kwargs["max_episode_steps"] = env_kwargs.pop("max_actions")
            fields.setdefault("env_id", UNRECORDED_ENV_ID)
            config = cls(**fields)
        except (OSError, TypeError, AttributeError, json.JSONDecodeError) as error:
            raise RunError(f"{path}: not a training configuration ({error})") from error
        try:
            config.validate()
        except RunError as error:
            raise RunError(f"{path}: {error}") from error
        return config
