"""The final greedy polish of a training's best gait, with the agent's own actions.

The DQN's training (unchanged, the paper's) ends on the best gait it measured. On a few seeds
in a hundred that gait is slower than the initial one (docs/fig9.md): the search stopped on a
worse gait, whose reward is below what other seeds reach. The polish climbs from it: each round
swims every gait that one of the 14 moving actions makes of the current one (the same steps, the
same bounds, the prior rule refusing as in training), each from rest as a reset measures it, with
the run's own reward, and moves to the best of them if it scores more than the current gait. It
stops on a gait that none of its actions improves, or after ``rounds`` rounds. A swim from rest
depends on the gait alone, so the polish is deterministic: the same best gait gives the same
polished gait.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.env import NOOP
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.gait import gait_from_names, parameters_by_name


@dataclass(frozen=True, eq=False)
class MeasuredGait:
    """A gait swum from rest (a reset's measurement) and its reward; compare their
    :meth:`summary` (the gait is an array)."""

    parameters: np.ndarray
    """[rad]"""
    reward: float
    """The run's reward; -inf if the co-simulation failed."""
    speed: float
    """[m/s]"""
    lateral_swing: float
    """The swing the run's reward reads [m/s]."""

    def summary(self) -> dict:
        """For JSON: the gait in deg by name, the reward, speed and swing."""
        return {"parameters_deg": parameters_by_name(self.parameters), "reward": self.reward,
                "speed": self.speed, "lateral_swing": self.lateral_swing}


@dataclass(frozen=True, eq=False)
class Polish:
    """Where a polish started and ended, beside the initial gait, and what it cost."""

    initial: MeasuredGait
    """The env's initial gait (``initial_parameters``), for comparison."""
    start: MeasuredGait
    """The training's best gait."""
    best: MeasuredGait
    """The polished gait (``start`` if no action improved it)."""
    moves: int
    """Rounds that moved the gait."""
    swims: int
    """Gaits swum from rest, the initial and the start included."""
    simulated_time: float
    """[s]"""
    wall_time: float
    """[s]"""

    def summary(self) -> dict:
        return {"initial": self.initial.summary(), "start": self.start.summary(),
                "best": self.best.summary(), "moves": self.moves, "swims": self.swims,
                "simulated_time": self.simulated_time, "wall_time": self.wall_time}


def compare_with_initial(polish: Polish, swing: str) -> tuple[str, str | None]:
    """The line comparing the best gait with the initial one in speed and ``swing`` (the swing's
    name, :func:`~nacpg_cosim.rl.config.swing_name`), both swum from rest; and a warning, with
    what to try, unless the best gait is faster with less swing (else None)."""
    initial, best = polish.initial, polish.best
    speed = 100 * (best.speed / initial.speed - 1)
    sway = 100 * (best.lateral_swing / initial.lateral_swing - 1)
    faster, steadier = best.speed > initial.speed, best.lateral_swing < initial.lateral_swing
    line = (f"best gait against the initial one, from rest: speed {best.speed:.4f} m/s "
            f"({speed:+.1f} %), {swing} {best.lateral_swing:.4f} m/s ({sway:+.1f} %); polished "
            f"by {polish.moves} moves from reward {polish.start.reward:.3f} to {best.reward:.3f}")
    if faster and steadier:
        return line, None
    worse = " and ".join(what for what, bad in (("slower", not faster),
                                                 (f"with more {swing}", not steadier)) if bad)
    return line, (f"warning: the best gait is {worse} than the initial one: the training stopped "
                  "on a worse gait. Try another --seed, or more episodes (cpg-rl train --resume "
                  "RUN_DIR --episodes N continues this run), or a larger --polish-rounds")


def measure_from_rest(env: gym.Env, gait: np.ndarray | None) -> MeasuredGait:
    """Reset ``env`` on ``gait`` (None: its initial gait) and read the reset's measurement."""
    _, info = env.reset(options=None if gait is None else {"parameters": gait})
    reward = -math.inf if "cosim_error" in info else info["reward"]
    return MeasuredGait(info["parameters"], reward, info["speed"], info["lateral_swing"])


def gait_key(gait: np.ndarray) -> tuple[float, ...]:
    """Equal for gaits equal to 1e-9 rad: two actions that cancel (+A_1, -A_1) leave rounding
    in the last digits, and that gait is the one they started from."""
    return tuple(np.round(np.asarray(gait, dtype=float), 9) + 0.0)


def neighbours(fish, gait: np.ndarray, depth: int) -> list[np.ndarray]:
    """The distinct gaits, other than ``gait``, that ``depth`` moving actions of ``fish`` (the
    unwrapped env) in a row make of it, the prior rule refusing at each action as in training."""
    found: dict[tuple[float, ...], np.ndarray] = {}
    layer = [np.asarray(gait, dtype=float)]
    for _ in range(depth):
        layer = [fish.action_gait(action, g)[0] for g in layer for action in range(NOOP)]
        for g in layer:
            found.setdefault(gait_key(g), g)
    found.pop(gait_key(gait), None)
    return list(found.values())


def polish_gait(env: gym.Env, gait: np.ndarray, rounds: int, depth: int = 2) -> Polish:
    """Climb greedily from ``gait`` [rad] with the moving actions of ``env`` (a run's env, e.g.
    :func:`nacpg_cosim.rl.factory.make_env`), at most ``rounds`` moves (0: none): each round
    tries the gaits one action away, and only if none is better those up to ``depth`` away."""
    fish = env.unwrapped
    started, simulated = time.perf_counter(), fish.simulated_time
    initial = measure_from_rest(env, None)
    best = measure_from_rest(env, gait)
    start, swims, moves = best, 2, 0
    tried = {gait_key(best.parameters)}
    while moves < rounds:
        better = None
        for reach in range(1, depth + 1):
            candidates = [g for g in neighbours(fish, best.parameters, reach)
                          if gait_key(g) not in tried]
            measured = [measure_from_rest(env, g) for g in candidates]
            tried.update(gait_key(g) for g in candidates)
            swims += len(measured)
            better = max(measured, key=lambda m: m.reward, default=None)
            if better is not None and better.reward > best.reward:
                break
        if better is None or not better.reward > best.reward:
            break
        best, moves = better, moves + 1
    return Polish(initial, start, best, moves, swims, fish.simulated_time - simulated,
                  time.perf_counter() - started)


def polish_best(config: TrainConfig, best_parameters_deg: dict[str, float]) -> Polish:
    """:func:`polish_gait` of a run's best gait (``{"A_1": deg, ...}``) on a new env of the run,
    ``config.polish_rounds`` moves at most."""
    env = make_env(config.env_kwargs, env_id=config.env_id)
    try:
        return polish_gait(env, gait_from_names(best_parameters_deg), config.polish_rounds)
    finally:
        env.close()


def training_best_deg(run_dir: Path) -> dict[str, float]:
    """The training's own best gait of a run (``{"A_1": deg, ...}``): ``best_parameters.json``'s
    ``training`` gait, which the final polish keeps beside its own, or its gait if the run was not
    polished."""
    best = json.loads((run_dir / "best_parameters.json").read_text())
    return best.get("training", best)["parameters_deg"]


def polish_run(run_dir: Path) -> Polish:
    """The polish ``cpg-rl train`` makes of the run's training best (``best_parameters.json``'s
    ``training`` gait, or its gait if the run was not polished), with the run's configuration
    (a config.json of before the polish polishes as the default does); the folder is not
    changed. An engine task (``benchmarks/fig9_dqn.py --polish``)."""
    return polish_best(TrainConfig.load(run_dir / "config.json"), training_best_deg(run_dir))
