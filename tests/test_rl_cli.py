"""cpg-rl end to end on tiny budgets, and exit status 2 for every kind of bad input."""

from __future__ import annotations

import json

import pytest
from rl_fixtures import env_args, scratch_tmpdir  # noqa: F401

from nacpg_cosim.rl import cli

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def trained_run(fmu_dir, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run")
    assert cli.main(["train", "--episodes", "3", "--out", str(run_dir), *env_args(fmu_dir)]) == 0
    return run_dir


@pytest.mark.parametrize("argv, message", [
    (["train", "--episodes", "0"], "must be >= 1"),
    (["train", "--episodes", "many"], "not an integer"),
    (["train", "--env", "bogus=1"], "unknown env argument 'bogus'"),
    (["train", "--env", "settle_time=-1"], "settle_time = -1 must be > 0"),
    (["train", "--env", "settle_time"], "expected KEY=VALUE"),
    (["train", "--env", "scenario=missing.yaml"], "missing.yaml"),
    (["train", "--resume", "no-such-run"], "not a training configuration"),
    (["train", "--resume", "run", "--seed", "3"], "--seed cannot change"),
    (["train", "--resume", "run", "--env", "settle_time=1"], "--env cannot change"),
    (["evaluate", "no-such-run"], "not a training configuration"),
    (["optimize"], "--agent"),
    (["baseline", "--method", "bogus"], "invalid choice"),
    (["baseline", "--workers", "0"], "must be >= 1"),
    (["baseline", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with"),
    (["train", "--seeds", "4-0"], "expected seeds as 0-4, 0,2,5"),
    (["train", "--seeds", "a"], "expected seeds as 0-4, 0,2,5"),
    (["train", "--seeds", "-1"], "expected seeds as 0-4, 0,2,5"),
    (["train", "--seeds", "0,1,1"], "a seed is given twice"),
    (["train", "--seeds", "0-1", "--seed", "3"], "--seeds excludes --seed"),
    (["train", "--seeds", "0-1", "--n-envs", "2"], "n_envs must be 1"),
    (["train", "--seeds", "0-1", "--baseline", "missing.json"], "not a baseline report"),
    (["train", "--workers", "2"], "--workers: only with --seeds"),
    (["baseline", "--budget", "-5"], "must be > 0"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_input_exits_2_with_a_clear_message(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_resume_without_a_checkpoint_exits_2(trained_run, tmp_path, capsys):
    (tmp_path / "config.json").write_text((trained_run / "config.json").read_text())
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["train", "--resume", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "no checkpoint" in capsys.readouterr().err


def test_evaluate_writes_the_table_and_fig_9b(trained_run, capsys):
    assert cli.main(["evaluate", str(trained_run)]) == 0
    table = capsys.readouterr().out
    assert "| initial |" in table and "| DQN |" in table
    evaluation = json.loads((trained_run / "evaluation.json").read_text())
    initial = evaluation[0]
    assert initial["speed"] == pytest.approx(0.300, rel=0.02)  # 10 s from rest, 10 periods
    assert (trained_run / "speed_curves.png").stat().st_size > 0


def test_optimize_runs_the_greedy_agent_through_one_swim(trained_run, capsys):
    assert cli.main(["optimize", "--agent", str(trained_run), "--actions", "4"]) == 0
    lines = (trained_run / "optimize.csv").read_text().splitlines()
    assert len(lines) == 1 + 1 + 4  # header, start, 4 actions
    assert "best" in capsys.readouterr().out


def test_baseline_spends_its_budget_and_compares_with_the_run(trained_run, tmp_path, capsys):
    out = tmp_path / "baseline"
    assert cli.main(["baseline", "--run", str(trained_run), "--budget", "20",
                     "--out", str(out)]) == 0
    report = json.loads((out / "baseline.json").read_text())
    assert [s["method"] for s in report["searches"]] == ["random", "cma", "powell"]
    for search in report["searches"]:
        assert 20 <= search["simulated_time"] < 20 + 2.0  # one evaluation costs 2 s
        assert search["evaluations"] == 10
    assert [e["name"] for e in report["evaluations"]] == ["initial", "DQN", "random", "cma",
                                                          "powell"]
    assert "| powell |" in capsys.readouterr().out
