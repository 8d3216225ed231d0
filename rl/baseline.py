"""Black-box baselines over the same 7 parameters and reward: random search and scipy's Powell.

Each evaluation swims a gait from rest, exactly as the env's reset does (``warmup_time``, then
``measure_periods`` periods), and scores it with the env's reward; the budget is simulated
seconds, counted by the co-simulation itself.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from rl.train import TrainConfig, make_env

METHODS = ("random", "powell")


def nominal_training_budget(config: TrainConfig) -> float:
    """Simulated seconds of a training run whose episodes all last ``max_actions`` actions [s]."""
    env = make_env(config.env_kwargs).unwrapped
    try:
        return config.episodes * (env.reset_duration + env.max_actions * env.step_duration)
    finally:
        env.close()


class BudgetSpent(Exception):
    """The simulation budget ran out during a search."""


@dataclass
class SearchResult:
    """What one search found, and what it cost."""

    method: str
    """``"random"`` or ``"powell"``."""
    best_parameters: np.ndarray
    """The best gait evaluated [rad]."""
    best_reward: float
    """Its reward, as measured during the search."""
    evaluations: int
    """Gaits evaluated."""
    simulated_time: float
    """Seconds simulated [s]."""
    wall_time: float
    """Wall-clock seconds of the search [s]."""


class GaitObjective:
    """The env's reward of a gait swum from rest, with the best seen and the budget kept."""

    def __init__(self, env_kwargs: dict, budget: float) -> None:
        self._env = make_env(env_kwargs)
        self._budget = budget
        self.evaluations = 0
        self.best_reward, self.best_parameters = -math.inf, None

    @property
    def simulated_time(self) -> float:
        return self._env.unwrapped.swim.simulated_time

    @property
    def bounds(self) -> tuple[float, float]:
        return self._env.unwrapped.parameter_bounds

    @property
    def initial_parameters(self) -> np.ndarray:
        return self._env.unwrapped.initial_parameters

    def __call__(self, parameters: np.ndarray) -> float:
        if self.simulated_time >= self._budget:
            raise BudgetSpent
        _, info = self._env.reset(options={"parameters": parameters})
        self.evaluations += 1
        if info["reward"] > self.best_reward:
            self.best_reward, self.best_parameters = info["reward"], info["parameters"]
        return info["reward"]

    def close(self) -> None:
        self._env.close()


def random_search(objective: GaitObjective, rng: np.random.Generator, initial: np.ndarray) -> None:
    """Uniform gaits in the parameter box, until the budget is spent."""
    low, high = objective.bounds
    objective(initial)
    while True:
        objective(rng.uniform(low, high, size=len(initial)))


def powell_search(objective: GaitObjective, rng: np.random.Generator, initial: np.ndarray) -> None:
    """scipy's bounded Powell from the initial gait, restarted from uniform gaits until the
    budget is spent."""
    low, high = objective.bounds
    start = initial
    while True:
        minimize(lambda x: -objective(x), start, method="Powell",
                 bounds=[(low, high)] * len(initial), options={"xtol": 1e-3, "ftol": 1e-4})
        start = rng.uniform(low, high, size=len(initial))


SEARCHES = {"random": random_search, "powell": powell_search}


def run_baseline(method: str, budget: float, seed: int, config: TrainConfig) -> SearchResult:
    """Search with ``method`` for ``budget`` simulated seconds."""
    objective = GaitObjective(config.env_kwargs, budget)
    initial = objective.initial_parameters
    started = time.perf_counter()
    try:
        SEARCHES[method](objective, np.random.default_rng(seed), initial)
    except BudgetSpent:
        pass
    finally:
        objective.close()
    return SearchResult(method, objective.best_parameters, objective.best_reward,
                        objective.evaluations, objective.simulated_time,
                        time.perf_counter() - started)
