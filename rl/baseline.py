"""Black-box baselines over the same 7 parameters and reward: random search, CMA-ES and Powell.

Each evaluation swims a gait from rest, exactly as the env's reset does (``warmup_time``, then
``measure_periods`` periods), and scores it with the env's reward; the budget is simulated
seconds, counted by the co-simulation itself in the order the gaits were asked: a search stops
after the evaluation that spends it, as a sequential one would.

Random search and CMA-ES (pycma's ask/tell) evaluate batches of gaits in parallel on an
:class:`nacpg_cosim.orchestration.engine.Engine`: each worker keeps an env with its FMUs loaded
(:func:`nacpg_cosim.orchestration.engine.worker_cache`) and resets it per gait, and the scores are taken
in the order of the batch, so the same seed gives the same search on any number of workers.
Powell is sequential by nature and runs in this process. Under an env with the prior rule (v1's
default) every search swims its gaits moved into the rule's part of the box (amplitudes sorted
head to tail, lags >= 0), as the env's agent is kept there.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import cma
import gymnasium as gym
import numpy as np
from scipy.optimize import minimize

from nacpg_cosim.orchestration.engine import Engine, worker_cache
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.factory import episode_steps, make_env
from nacpg_cosim.rl.prior import project_to_prior
from nacpg_cosim.rl.progress import Progress

METHODS = ("random", "cma", "powell")
PARALLEL_METHODS = ("random", "cma")
"""The methods that evaluate on the engine."""
RANDOM_BATCH = 256
"""Gaits per batch of random search (the last batch is cut to what the budget pays for)."""
CMA_SIGMA = 0.3
"""CMA-ES's initial step size, as a fraction of the parameter range."""
CMA_OPTIONS = {"tolfun": 1e-4, "tolx": 1e-3, "verbose": -9}
"""A run converges, and restarts, when the rewards of a generation agree to 1e-4 or the gaits
to 1e-3 rad (as Powell's ``ftol`` and ``xtol``)."""


def nominal_training_budget(config: TrainConfig) -> float:
    """Simulated seconds of a training run whose episodes all last ``max_episode_steps`` actions [s]."""
    env = make_env(config.env_kwargs, env_id=config.env_id).unwrapped
    try:
        return config.episodes * (env.reset_duration
                                  + episode_steps(config.env_kwargs) * env.step_duration)
    finally:
        env.close()


class BudgetSpent(Exception):
    """The simulation budget ran out during a search."""


@dataclass(frozen=True)
class GaitScore:
    """One gait swum from rest."""

    parameters: np.ndarray
    """The gait as swum, clipped to the bounds [rad]."""
    reward: float
    """The env's reward of its first measurement."""
    simulated_time: float
    """Seconds the evaluation simulated [s]."""


def score_gaits(env: gym.Env, gaits: Sequence[np.ndarray]) -> list[GaitScore]:
    """Swim each gait from rest on ``env`` (reset between gaits)."""
    scores = []
    for gait in gaits:
        _, info = env.reset(options={"parameters": gait})
        scores.append(GaitScore(info["parameters"], info["reward"], info["simulated_time"]))
    return scores


def score_gaits_on_worker(env_key: str, gaits: Sequence[np.ndarray]) -> list[GaitScore]:
    """An engine task: :func:`score_gaits` on this worker's env of ``env_key`` (its id and
    arguments as JSON), made on the worker's first task and kept."""
    def make() -> gym.Env:
        env_id, env_kwargs = json.loads(env_key)
        return make_env(env_kwargs, env_id=env_id)

    env = worker_cache((__name__, env_key), make)
    return score_gaits(env, gaits)


def score_in_prior(evaluate: Callable[[Sequence[np.ndarray]], list[GaitScore]], low: float, high: float,
                   gaits: Sequence[np.ndarray]) -> list[GaitScore]:
    """``evaluate`` of ``gaits`` each moved into the prior rule's part of the box
    (:func:`nacpg_cosim.rl.prior.project_to_prior`): under an env with ``prior``, the searches
    swim only gaits its agent could reach."""
    return evaluate([project_to_prior(gait, low, high) for gait in gaits])


class EngineGaits:
    """Scores batches of gaits on the engine, a chunk of the batch per worker (one round trip
    each); returns them in the order of the batch."""

    def __init__(self, engine: Engine, config: TrainConfig) -> None:
        self._engine = engine
        self._task = partial(score_gaits_on_worker,
                             json.dumps([config.env_id, config.env_kwargs], sort_keys=True))
        self._chunks = engine.workers

    def __call__(self, gaits: Sequence[np.ndarray]) -> list[GaitScore]:
        edges = np.linspace(0, len(gaits), min(self._chunks, len(gaits)) + 1).astype(int)
        chunks = [gaits[start:end] for start, end in zip(edges[:-1], edges[1:])]
        by_index = dict(self._engine.map(self._task, chunks))
        return [score for index in range(len(chunks)) for score in by_index[index]]


class GaitObjective:
    """The rewards of gaits swum from rest, with the best seen and the budget kept.

    :param evaluate: scores a batch of gaits, in order (here, or on the engine).
    :param budget: simulated seconds the search may spend [s].
    :param cost: simulated seconds of one evaluation, to size the last batch [s].
    :param bounds: of every parameter [rad].
    :param progress: gets a line after each batch.
    """

    def __init__(self, evaluate: Callable[[Sequence[np.ndarray]], list[GaitScore]],
                 budget: float, cost: float, bounds: tuple[float, float],
                 progress: Progress | None = None) -> None:
        self._evaluate, self._budget, self._cost = evaluate, budget, cost
        self._progress = progress or Progress(quiet=True)
        self.bounds = bounds
        self.evaluations = 0
        self.simulated_time = 0.0
        self.best_reward, self.best_parameters = -math.inf, None

    def affordable(self) -> int:
        """Evaluations the rest of the budget pays for."""
        return max(0, math.ceil((self._budget - self.simulated_time) / self._cost))

    def rewards(self, gaits: Sequence[np.ndarray]) -> list[float]:
        """The rewards of ``gaits``, evaluated together; BudgetSpent if the budget ends before
        the last of them (those it paid for are counted)."""
        affordable = self.affordable()
        scores = self._evaluate(gaits[:affordable]) if affordable else []
        rewards = []
        for score in scores:
            if self.simulated_time >= self._budget:
                break
            self.evaluations += 1
            self.simulated_time += score.simulated_time
            if score.reward > self.best_reward:
                self.best_reward, self.best_parameters = score.reward, score.parameters
            rewards.append(score.reward)
        self._progress(lambda: f"{self.evaluations} evaluated, {self.simulated_time:.0f} of "
                               f"{self._budget:.0f} s simulated: best reward {self.best_reward:.3f}")
        if len(rewards) < len(gaits):
            raise BudgetSpent
        return rewards

    def __call__(self, parameters: np.ndarray) -> float:
        return self.rewards([parameters])[0]


def random_search(objective: GaitObjective, rng: np.random.Generator, initial: np.ndarray) -> None:
    """Uniform gaits in the parameter box, in batches, until the budget is spent."""
    low, high = objective.bounds
    objective(initial)
    while True:
        count = min(RANDOM_BATCH, max(objective.affordable(), 1))
        objective.rewards([rng.uniform(low, high, size=len(initial)) for _ in range(count)])


def cma_search(objective: GaitObjective, rng: np.random.Generator, initial: np.ndarray) -> None:
    """pycma's CMA-ES from the initial gait, a generation per batch; when a run converges it
    restarts from a uniform gait with twice the population (IPOP), until the budget is spent."""
    low, high = objective.bounds
    start, popsize = initial, 4 + int(3 * math.log(len(initial)))  # pycma's default population
    while True:
        strategy = cma.CMAEvolutionStrategy(start, CMA_SIGMA * (high - low), {
            **CMA_OPTIONS, "bounds": [low, high], "popsize": popsize,
            "seed": int(rng.integers(1, 2**31))})  # pycma takes seed 0 for "from the clock"
        while not strategy.stop():
            gaits = strategy.ask()
            strategy.tell(gaits, [-reward for reward in objective.rewards(gaits)])
        start, popsize = rng.uniform(low, high, size=len(initial)), 2 * popsize


def powell_search(objective: GaitObjective, rng: np.random.Generator, initial: np.ndarray) -> None:
    """scipy's bounded Powell from the initial gait, restarted from uniform gaits until the
    budget is spent."""
    low, high = objective.bounds
    start = initial
    while True:
        minimize(lambda x: -objective(x), start, method="Powell",
                 bounds=[(low, high)] * len(initial), options={"xtol": 1e-3, "ftol": 1e-4})
        start = rng.uniform(low, high, size=len(initial))


SEARCHES = {"random": random_search, "cma": cma_search, "powell": powell_search}


@dataclass
class SearchResult:
    """What one search found, and what it cost."""

    method: str
    """``"random"``, ``"cma"`` or ``"powell"``."""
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
    workers: int
    """Processes that evaluated gaits."""


def run_baseline(method: str, budget: float, seed: int, config: TrainConfig,
                 engine: Engine | None = None, progress: Progress | None = None) -> SearchResult:
    """Search with ``method`` for ``budget`` simulated seconds: random search and CMA-ES on
    ``engine`` if given, Powell (and everything without an engine) in this process;
    ``progress`` gets a line after each batch of gaits."""
    env = make_env(config.env_kwargs, env_id=config.env_id)
    try:
        on_engine = engine is not None and method in PARALLEL_METHODS
        evaluate = EngineGaits(engine, config) if on_engine else partial(score_gaits, env)
        fish = env.unwrapped
        if fish.prior:
            evaluate = partial(score_in_prior, evaluate, *fish.parameter_bounds)
        objective = GaitObjective(evaluate, budget, fish.reset_duration, fish.parameter_bounds,
                                  progress)
        started = time.perf_counter()
        try:
            SEARCHES[method](objective, np.random.default_rng(seed), fish.initial_parameters)
        except BudgetSpent:
            pass
        wall_time = time.perf_counter() - started
    finally:
        env.close()
    return SearchResult(method, objective.best_parameters, objective.best_reward,
                        objective.evaluations, objective.simulated_time, wall_time,
                        engine.workers if on_engine else 1)
