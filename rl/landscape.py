"""Gaits measured under every swing definition at once, and scored for the black-box searches.

One swim from rest per gait (the env's reset: ``warmup`` seconds, then ``periods`` whole
periods) gives the speed and the V_range of each :class:`~nacpg_cosim.rl.swim.SwingDefinition`: the
definitions differ only in how the same recording is read. Batches run on an
:class:`nacpg_cosim.orchestration.engine.Engine`, a chunk per worker, each worker keeping a
:class:`~nacpg_cosim.rl.swim.FishSwim` per fish (its start values) with its FMUs loaded.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np

from nacpg_cosim.orchestration.engine import Engine, worker_cache
from nacpg_cosim.orchestration.errors import CosimError
from nacpg_cosim.rl.baseline import GaitScore
from nacpg_cosim.rl.reward import GaitReward
from nacpg_cosim.rl.swim import FishSwim, SwingDefinition, measure_gait

WARMUP_TIME, MEASURE_PERIODS = 5.0, 2
"""As the env's reset measures a gait (its defaults)."""


@dataclass(frozen=True)
class Fish:
    """Which fish and how a gait is measured on it: keys a worker's swim."""

    fish_values: tuple[tuple[str, float], ...] = ()
    """Start values of the fish, SI (``(("head.width", 0.081),)``); empty: the default fish."""
    definitions: tuple[SwingDefinition, ...] = (SwingDefinition(),)
    warmup: float = WARMUP_TIME
    periods: int = MEASURE_PERIODS

    def swim(self) -> FishSwim:
        return FishSwim(fish_values=dict(self.fish_values))


def measure_gaits(swim: FishSwim, fish: Fish, gaits: Sequence[np.ndarray]) -> np.ndarray:
    """Rows of [speed, V_range of each definition] [m/s] for ``gaits`` [rad] swum from rest;
    a co-simulation failure gives a row of NaN."""
    head = swim.head_geometry()
    offsets = [definition.offset(*head) for definition in fish.definitions]
    rows = np.full((len(gaits), 1 + len(fish.definitions)), np.nan)
    for row, gait in zip(rows, gaits):
        try:
            swim.restart(np.asarray(gait, dtype=float))
            recorded = swim.settle_and_record(fish.warmup, fish.periods)
        except CosimError:
            continue
        time = recorded.pop("time")
        readings = [measure_gait(time, recorded, swim.period, offset, definition.frame)
                    for definition, offset in zip(fish.definitions, offsets)]
        row[0] = readings[0].speed if readings else measure_gait(time, recorded, swim.period).speed
        row[1:] = [reading.lateral_swing for reading in readings]
    return rows


def measure_on_worker(fish: Fish, gaits: Sequence[np.ndarray]) -> np.ndarray:
    """An engine task: :func:`measure_gaits` on this worker's swim of ``fish``."""
    swim = worker_cache((__name__, fish), fish.swim)
    return measure_gaits(swim, fish, gaits)


def measure_on_engine(engine: Engine, fish: Fish, gaits: Sequence[np.ndarray]) -> np.ndarray:
    """:func:`measure_gaits` of a batch, a chunk per worker, rows in the batch's order."""
    gaits = list(gaits)
    if not gaits:
        return np.empty((0, 1 + len(fish.definitions)))
    edges = np.linspace(0, len(gaits), min(engine.workers, len(gaits)) + 1).astype(int)
    chunks = [gaits[start:end] for start, end in zip(edges[:-1], edges[1:])]
    by_index = dict(engine.map(partial(measure_on_worker, fish), chunks))
    return np.concatenate([by_index[index] for index in range(len(chunks))])


def fish_values(values: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
    """:attr:`Fish.fish_values` from a mapping (sorted, so equal fish key equal swims)."""
    return tuple(sorted((name, float(value)) for name, value in values.items()))


class ScoredGaits:
    """Scores batches of gaits with ``reward`` of the speed and the V_range of definition
    ``definition`` (an index into ``Fish.definitions``): an ``evaluate`` for
    :class:`nacpg_cosim.rl.baseline.GaitObjective`. ``project`` maps a searched gait to the one swum (e.g.
    amplitudes sorted into the paper's search space); ``measure`` runs a batch (on the engine,
    or in this process) and gives the rows of :func:`measure_gaits`."""

    def __init__(self, measure: Callable[[Sequence[np.ndarray]], np.ndarray], reward: GaitReward,
                 cost: float, project: Callable[[np.ndarray], np.ndarray], definition: int = 0) -> None:
        self._measure, self._reward, self._cost, self._project = measure, reward, cost, project
        self._column = 1 + definition
        self.measured: list[tuple[np.ndarray, np.ndarray]] = []
        """Every (gait swum, its row) in the order evaluated."""

    def __call__(self, gaits: Sequence[np.ndarray]) -> list[GaitScore]:
        swum = [self._project(np.asarray(gait, dtype=float)) for gait in gaits]
        rows = self._measure(swum)
        self.measured.extend(zip(swum, rows))
        rewards = [self._reward(row[0], row[self._column]) if np.isfinite(row[[0, self._column]]).all()
                   else -self._reward.penalty for row in rows]
        return [GaitScore(gait, float(reward), self._cost) for gait, reward in zip(swum, rewards)]

