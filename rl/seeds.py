"""Multi-seed training on the engine: one training per seed, each in a worker process.

``train_seeds(config, seeds, out, engine)`` writes, under ``out``:

* ``seed-S/``: the run folder of seed S, as ``cpg-rl train --seed S --out out/seed-S`` writes
  it, with ``evaluation.json`` and ``speed_curves.png`` as ``cpg-rl evaluate`` adds them;
* ``seeds.csv``: a row per seed (the best reward in training; its gait's reward, speed and
  V_range evaluated from rest as ``cpg-rl evaluate`` does; their ratio to the best baseline's
  evaluated reward, if one is given; simulated and wall seconds), then the rows ``mean``,
  ``std`` (sample standard deviation), ``min`` and ``max``;
* ``seeds.json``: the same, with the configuration, the baseline and the workers;
* ``training_curves.png``: every seed's Fig. 9(a) together, with the baseline's line.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.rl.config import RunError, TrainConfig, make_run_folder
from nacpg_cosim.rl.evaluate import evaluate_run
from nacpg_cosim.rl.factory import check_env
from nacpg_cosim.rl.plots import plot_training_curves
from nacpg_cosim.rl.train import train

SUMMARIES = ("mean", "std", "min", "max")


def seed_dir(out: Path, seed: int) -> Path:
    return out / f"seed-{seed}"


@dataclass
class SeedResult:
    """One seed's training, and its best gait evaluated."""

    seed: int
    best_reward: float
    """The highest reward measured in training."""
    reward: float
    """The reward of the best gait, evaluated from rest (10 s, then 10 periods)."""
    speed: float
    """Its speed, evaluated so [m/s]."""
    lateral_swing: float
    """Its V_range, evaluated so [m/s]."""
    ratio: float
    """``reward`` over the best baseline's evaluated reward (NaN without a baseline)."""
    simulated_time: float
    """Seconds simulated by the training [s]."""
    wall_time: float
    """Wall-clock seconds of the training [s]."""
    cosim_failures: int
    """Episodes ended by a co-simulation failure."""


def train_seed(out: Path, config: TrainConfig) -> SeedResult:
    """An engine task: train ``config`` into ``out/seed-S``, then evaluate its best gait."""
    run_dir = seed_dir(out, config.seed)
    state = train(config, run_dir).state
    evaluations, _ = evaluate_run(run_dir, animation=False)  # a study's figures, not one GIF per seed
    best = evaluations[-1]
    return SeedResult(config.seed, state.best_reward, best.reward, best.speed, best.lateral_swing,
                      math.nan, state.simulated_time, state.wall_time, state.cosim_failures)


def best_baseline(path: Path) -> tuple[str, float]:
    """The best search of a ``cpg-rl baseline`` report: its name and evaluated reward."""
    try:
        evaluations = json.loads(path.read_text())["evaluations"]
        searches = [e for e in evaluations if e["name"] not in ("initial", "DQN")]
        best = max(searches, key=lambda e: e["reward"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise RunError(f"{path}: not a baseline report of cpg-rl baseline ({error})") from error
    return best["name"], best["reward"]


def summarize(results: list[SeedResult]) -> dict[str, dict[str, float]]:
    """``{"mean": {column: value}, "std": ..., "min": ..., "max": ...}`` over the seeds."""
    columns = [f.name for f in dataclasses.fields(SeedResult) if f.name != "seed"]
    values = np.array([[getattr(r, c) for c in columns] for r in results], dtype=float)
    statistics = {"mean": np.mean(values, axis=0),
                  "std": (np.std(values, axis=0, ddof=1) if len(results) > 1
                          else np.full(len(columns), math.nan)),
                  "min": np.min(values, axis=0), "max": np.max(values, axis=0)}
    return {name: dict(zip(columns, map(float, row))) for name, row in statistics.items()}


def _percent(ratio: float) -> str:
    return "-" if math.isnan(ratio) else f"{100 * ratio:.1f} %"


def format_seed_table(results: list[SeedResult], summary: dict[str, dict[str, float]],
                      swing: str) -> str:
    """A Markdown table: a row per seed, then the summaries."""
    lines = [f"| seed | best reward (training) | reward | speed [m/s] | {swing} [m/s] | "
             "of the best baseline | simulated [s] | wall [s] |", "|---|---|---|---|---|---|---|---|"]
    rows = [(str(r.seed), dataclasses.asdict(r)) for r in results] + list(summary.items())
    for name, row in rows:
        lines.append(f"| {name} | {row['best_reward']:.2f} | {row['reward']:.2f} | "
                     f"{row['speed']:.4f} | {row['lateral_swing']:.4f} | "
                     f"{_percent(row['ratio'])} | {row['simulated_time']:.0f} | "
                     f"{row['wall_time']:.1f} |")
    return "\n".join(lines)


@dataclass
class SeedsResult:
    out: Path
    results: list[SeedResult]
    """By seed, in the order given."""
    summary: dict[str, dict[str, float]]
    wall_time: float
    """Wall-clock seconds of all the trainings, on the engine [s]."""
    workers: int


def train_seeds(config: TrainConfig, seeds: list[int], out: Path, workers: int | None = None,
                scheduler: str | None = None, baseline: Path | None = None,
                progress: Callable[[str], object] = print) -> SeedsResult:
    """Train ``config`` once per seed, a task per seed on an :class:`Engine` of ``workers`` (or
    on ``scheduler``'s cluster) started once the input is checked, and write the table and the
    curves; ``progress`` is told of each seed as it ends."""
    config.validate()
    check_env(config)
    if len(set(seeds)) != len(seeds):
        raise RunError(f"seeds {seeds}: each seed once")
    if config.n_envs != 1:
        raise RunError("with several seeds each training is one worker process: n_envs must be 1")
    reference = best_baseline(baseline) if baseline is not None else None
    make_run_folder(out)
    configs = [dataclasses.replace(config, seed=seed, env_kwargs=dict(config.env_kwargs))
               for seed in seeds]
    by_index = {}
    with Engine(workers=workers, scheduler=scheduler) as engine:
        started = time.perf_counter()
        for index, result in engine.map(partial(train_seed, out), configs):
            by_index[index] = result
            progress(f"seed {result.seed}: best reward {result.best_reward:.3f}, evaluated "
                     f"{result.reward:.3f} ({len(by_index)}/{len(seeds)})")
        wall_time = time.perf_counter() - started
        workers = engine.workers
    results = [by_index[index] for index in range(len(seeds))]
    if reference is not None:
        for result in results:
            result.ratio = result.reward / reference[1]
    summary = summarize(results)
    write_seeds(out, results, summary)
    (out / "seeds.json").write_text(json.dumps({
        "config": dataclasses.asdict(config) | {"seed": None}, "seeds": seeds,
        "baseline": None if reference is None else {"path": str(baseline), "name": reference[0],
                                                    "reward": reference[1]},
        "workers": workers, "wall_time": wall_time,
        "results": [dataclasses.asdict(r) for r in results], "summary": summary}, indent=1))
    plot_training_curves({f"seed {r.seed}: ": seed_dir(out, r.seed) for r in results},
                         out / "training_curves.png",
                         None if reference is None else (f"best baseline ({reference[0]}, "
                                                         f"evaluated)", reference[1]),
                         title=f"DQN training, seeds {', '.join(map(str, seeds))} (Fig. 9(a))")
    return SeedsResult(out, results, summary, wall_time, workers)


def write_seeds(out: Path, results: list[SeedResult], summary: dict[str, dict[str, float]]) -> None:
    """``seeds.csv``: a row per seed, then a row per summary, named in the ``seed`` column."""
    columns = [f.name for f in dataclasses.fields(SeedResult)]
    with open(out / "seeds.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        writer.writerows(dataclasses.asdict(r) for r in results)
        writer.writerows({"seed": name, **row} for name, row in summary.items())
