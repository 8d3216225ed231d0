"""cpg-rl end to end on tiny budgets, and exit status 2 for every kind of bad input."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
import typing
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from rl_fixtures import env_args

from nacpg_cosim.fish.parameters import field_docstrings
from nacpg_cosim.rl import ENV_IDS, cli
from nacpg_cosim.rl.config import TrainConfig, swing_name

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
    (["train", "--env", "settle_time=1e999"], "settle_time = inf is not a finite number"),
    (["train", "--env", "settle_time=true"], "settle_time = True is not a finite number"),
    (["train", "--env", 'amplitude_step="abc"'], "amplitude_step = 'abc' is not a finite number"),
    (["train", "--env", "parameter_high=[1]"], "parameter_high = [1] is not a finite number"),
    (["train", "--env", "settle_time"], "expected KEY=VALUE"),
    (["train", "--env", "settle_time=-1", "--env", 'swing_frame="heda"', "--env", "lag_step=0"],
     "settle_time = -1 must be > 0; lag_step = 0 must be > 0; swing_frame = 'heda': expected one of"),
    (["train", "--env", "scenario=missing.yaml"], "missing.yaml"),
    (["train", "--resume", "no-such-run"], "not a training configuration"),
    (["train", "--resume", "run", "--seed", "3"], "--seed cannot change"),
    (["train", "--resume", "run", "--env", "settle_time=1"], "--env cannot change"),
    (["train", "--resume", "run", "--gamma", "0.5", "--batch-size", "8"],
     "--gamma, --batch-size cannot change"),
    (["train", "--gamma", "high"], "'high' is not a number"),
    (["train", "--env-id", "CartPole-v1"], "env_id = 'CartPole-v1' is not an env of this package"),
    (["train", "--gamma", "1.5"], "gamma = 1.5 must be in [0, 1]"),
    (["train", "--learning-starts", "-1"], "learning_starts = -1 must be >= 0"),
    (["train", "--polish-rounds", "-1"], "polish_rounds = -1 must be >= 0"),
    (["train", "--env", "max_episode_steps=0"], "max_episode_steps = 0 must be an integer >= 1"),
    (["evaluate", "no-such-run"], "not a training configuration"),
    (["optimize"], "--agent"),
    (["optimize", "--agent", "run", "--fish", "head.mass"], "'head.mass': expected NAME=VALUE"),
    (["optimize", "--agent", "run", "--fish", "head.mass=heavy"], "expected NAME=VALUE with a number"),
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


@pytest.mark.parametrize("command", [["train", "--episodes", "1"], ["train", "--seeds", "0-1", "--episodes", "1"],
                                     ["baseline", "--method", "cma", "--budget", "20"]])
def test_an_out_folder_that_cannot_be_written_exits_2_before_any_work(command, fmu_dir, capsys, monkeypatch):
    """A path inside a file (/dev/null/run) is named at once, before a training or a search starts."""
    import nacpg_cosim.rl.baseline
    import nacpg_cosim.rl.seeds
    import nacpg_cosim.rl.train

    for module, name in ((nacpg_cosim.rl.train, "make_vec_env"), (nacpg_cosim.rl.seeds, "Engine"),
                         (nacpg_cosim.rl.baseline, "run_baseline")):
        monkeypatch.setattr(module, name, lambda *args, **kwargs: pytest.fail("work started"))
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*command, "--out", "/dev/null/run", *env_args(fmu_dir)])
    assert exit_info.value.code == 2
    assert "the folder /dev/null/run cannot be written: Not a directory" in capsys.readouterr().err


def test_a_baseline_prints_no_dask_info_log_unless_verbose(fmu_dir, tmp_path):
    """Dask's import resets its loggers' levels: its cluster's start and stop stay out of stderr."""
    command = [str(Path(sys.executable).with_name("cpg-rl")), "baseline", "--method", "cma", "--budget", "2",
               "--workers", "1", "--out", str(tmp_path / "baseline"), *env_args(fmu_dir)]
    quiet = subprocess.run(command, capture_output=True, text=True, check=True)
    assert "INFO distributed" not in quiet.stderr
    assert (tmp_path / "baseline" / "baseline.json").exists()
    verbose = subprocess.run([command[0], "-v", *command[1:]], capture_output=True, text=True, check=True)
    assert "INFO distributed.scheduler" in verbose.stderr


def test_every_train_config_field_has_an_option_with_its_docstring_and_a_readme_row(
        capsys, monkeypatch):
    """The help is the field's docstring; rl/README.md has a row with the option's default."""
    monkeypatch.setenv("COLUMNS", "1000")  # argparse then wraps no help line
    with pytest.raises(SystemExit):
        cli.main(["train", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    docs = field_docstrings(TrainConfig)
    readme = (Path(cli.__file__).parent / "README.md").read_text()
    defaults = TrainConfig()
    assert len(docs) == len(dataclasses.fields(TrainConfig))
    for field in dataclasses.fields(TrainConfig):
        option = cli.config_option(field)
        metavar = "KEY=VALUE" if field.name == "env_kwargs" else field.name.upper()
        assert f"{option} {metavar} {docs[field.name]}" in help_text, field.name
        default = "-" if field.name == "env_kwargs" else str(getattr(defaults, field.name))
        row = rf"^\| `{option}( KEY=VALUE)?` \| {re.escape(default)} \|"
        assert re.search(row, readme, re.MULTILINE), f"{option} ({default}) not in rl/README.md"


_VALUES = {int: st.integers(1, 10**6), float: st.floats(0.0, 1.0).filter(lambda v: v > 0),
           str: st.sampled_from(ENV_IDS)}


@given(st.fixed_dictionaries({}, optional={
    field.name: _VALUES[typing.get_type_hints(TrainConfig)[field.name]]
    for field in dataclasses.fields(TrainConfig) if field.name != "env_kwargs"}),
    st.dictionaries(st.sampled_from(["settle_time", "warmup_time", "max_episode_steps"]),
                    st.integers(1, 100)))
def test_the_options_given_make_the_configuration_the_others_keep_their_defaults(values, env):
    argv = [arg for name, value in values.items()
            for arg in (f"--{name.replace('_', '-')}", value if isinstance(value, str) else repr(value))]
    argv += [arg for key, value in env.items() for arg in ("--env", f"{key}={value}")]
    args = cli.build_parser().parse_args(["train", *argv])
    assert TrainConfig(**cli.given_config(args)) == TrainConfig(**values, env_kwargs=env)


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
    assert "| head sway [m/s] |" in table and "V_range" not in table  # v1 reads the head frame
    evaluation = json.loads((trained_run / "evaluation.json").read_text())
    initial = evaluation[0]
    assert initial["speed"] == pytest.approx(0.300, rel=0.02)  # 10 s from rest, 10 periods
    assert (trained_run / "speed_curves.png").stat().st_size > 0


@pytest.mark.parametrize("env_id, env_kwargs, name", [
    ("nacpg/FishSwim-v1", {}, "head sway"), ("nacpg/FishSwim-v0", {}, "V_range"),
    ("nacpg/FishSwim-v1", {"swing_frame": "world"}, "V_range"),
    ("nacpg/FishSwim-v0", {"swing_frame": "head"}, "head sway")])
def test_the_swing_is_named_by_its_frame_as_orchestrate_and_gaits_gif_name_it(env_id, env_kwargs, name):
    """One name, one quantity: "V_range" is orchestrate's world-frame swing, and only that."""
    assert swing_name(env_id, env_kwargs) == name


def test_optimize_runs_the_greedy_agent_through_one_swim(trained_run, capsys):
    assert cli.main(["optimize", "--agent", str(trained_run), "--actions", "4"]) == 0
    lines = (trained_run / "optimize.csv").read_text().splitlines()
    assert len(lines) == 1 + 1 + 4  # header, start, 4 actions
    assert "best" in capsys.readouterr().out


@given(name=st.from_regex(r"[a-z_]{1,8}(\.[a-z_]{1,8})?", fullmatch=True),
       value=st.floats(allow_nan=False, allow_infinity=False))
def test_a_fish_option_reads_any_name_and_number(name, value):
    args = cli.build_parser().parse_args(["optimize", "--agent", "run", "--fish", f"{name}={value!r}",
                                          "--fish", f"{name}={value}"])
    assert args.fish == [(name, value), (name, value)]


def test_optimize_on_a_changed_fish_starts_from_the_trained_gait_on_that_fish(trained_run, capsys):
    """A 20 % heavier head: the same start gait swims at another speed than on the run's fish."""
    assert cli.main(["optimize", "--agent", str(trained_run), "--actions", "2"]) == 0
    default = (trained_run / "optimize.csv").read_text().splitlines()[1]
    assert cli.main(["optimize", "--agent", str(trained_run), "--actions", "2",
                     "--fish", "head.mass=1.692"]) == 0
    heavy = (trained_run / "optimize.csv").read_text().splitlines()[1]
    assert default.split(",")[0] == heavy.split(",")[0] == "start"
    assert default.split(",")[7:] == heavy.split(",")[7:]  # the same gait ...
    assert float(default.split(",")[2]) != float(heavy.split(",")[2])  # ... another speed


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
