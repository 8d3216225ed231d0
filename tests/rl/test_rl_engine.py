"""The baselines and multi-seed training on the engine: CMA-ES improves on the initial gait, a
search does not depend on the number of workers, and ``--seeds`` writes each seed's run as a
single-seed training would, with the table and the curves."""

from __future__ import annotations

import csv
import dataclasses
import json

import numpy as np
import pytest
from rl_fixtures import TINY_ENV, env_args

from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.rl import LITERAL_READING, baseline, cli
from nacpg_cosim.rl.baseline import METHODS, PARALLEL_METHODS, run_baseline, score_gaits
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.prior import follows_prior
from nacpg_cosim.rl.train import train

pytestmark = pytest.mark.integration

BUDGET = 60.0
"""Simulated seconds: 30 gaits of the tiny env."""


@pytest.fixture
def config(fmu_dir) -> TrainConfig:
    return TrainConfig(episodes=3, env_kwargs={**TINY_ENV, "fmu_dir": str(fmu_dir)})


def test_cma_es_finds_a_better_gait_than_the_initial_one(config):
    env = make_env(config.env_kwargs)
    try:
        initial = score_gaits(env, [env.unwrapped.initial_parameters])[0].reward
    finally:
        env.close()
    result = run_baseline("cma", BUDGET, 0, config)
    assert result.evaluations == 30 and result.simulated_time == pytest.approx(BUDGET)
    assert result.best_reward > initial


@pytest.mark.parametrize("method", METHODS)
def test_every_search_swims_only_gaits_of_the_prior_rule_under_v1_and_any_under_v0(method, config, monkeypatch):
    swum = []

    def recording(env, gaits):
        swum.extend(np.asarray(gait) for gait in gaits)
        return score_gaits(env, gaits)

    monkeypatch.setattr(baseline, "score_gaits", recording)
    run_baseline(method, BUDGET, 0, config)
    assert len(swum) == 30 and all(follows_prior(gait) for gait in swum)
    swum.clear()
    config.env_kwargs.update(LITERAL_READING)
    result = run_baseline(method, BUDGET, 0, config)
    assert sum(not follows_prior(gait) for gait in swum) >= 10  # 23 in 24 uniform gaits break it
    assert result.evaluations == 30


def test_same_seed_same_search_here_and_on_1_and_2_workers(config):
    def searches(engine):
        return [run_baseline(method, BUDGET, 3, config, engine) for method in PARALLEL_METHODS]

    def outcome(result):
        return (result.method, result.best_reward, list(result.best_parameters),
                result.evaluations, result.simulated_time)

    here = [outcome(r) for r in searches(None)]
    for workers in (1, 2):
        with Engine(workers=workers) as engine:
            on_engine = searches(engine)
        assert [r.workers for r in on_engine] == [workers] * len(PARALLEL_METHODS)
        assert [outcome(r) for r in on_engine] == here


def curve(run_dir) -> list[list[str]]:
    """``episodes.csv`` without its wall time."""
    with open(run_dir / "episodes.csv", newline="") as handle:
        return [[v for k, v in row.items() if k != "wall_time"] for row in csv.DictReader(handle)]


def test_seeds_write_each_run_the_table_and_the_curves(config, fmu_dir, tmp_path, capsys):
    baseline = tmp_path / "baseline.json"
    baseline.write_text(json.dumps({"evaluations": [{"name": "initial", "reward": 50.0},
                                                    {"name": "cma", "reward": 10.0}]}))
    out = tmp_path / "seeds"
    assert cli.main(["train", "--seeds", "0-1", "--episodes", "3", "--out", str(out),
                     "--workers", "2", "--baseline", str(baseline), *env_args(fmu_dir)]) == 0
    for seed in (0, 1):
        single = train(dataclasses.replace(config, seed=seed), tmp_path / f"single-{seed}")
        assert curve(out / f"seed-{seed}") == curve(single.run_dir)
        assert (out / f"seed-{seed}" / "evaluation.json").exists()
    with open(out / "seeds.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["seed"] for row in rows] == ["0", "1", "mean", "std", "min", "max"]
    rewards = np.array([float(row["reward"]) for row in rows[:2]])
    assert float(rows[2]["reward"]) == pytest.approx(rewards.mean())
    assert [float(row["ratio"]) for row in rows[:2]] == pytest.approx(rewards / 10.0)
    report = json.loads((out / "seeds.json").read_text())
    assert report["workers"] == 2 and report["baseline"]["name"] == "cma"
    assert (out / "training_curves.png").stat().st_size > 0
    assert "| mean |" in capsys.readouterr().out
