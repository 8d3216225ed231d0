"""A run folder is data: a crafted one runs no code, a damaged one is named (exit 2), a new run
neither destroys nor mixes with what is in its folder, and sizes are checked before anything is
allocated."""

from __future__ import annotations

import base64
import io
import json
import pickle
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rl_fixtures import env_args

from nacpg_cosim.rl import cli
from nacpg_cosim.rl.checkpoint import CHECKPOINT, LEGACY_REPLAY_BUFFER, REPLAY_BUFFER, load_replay_buffer
from nacpg_cosim.rl.config import LIMITS, MAX_NETWORK_WEIGHTS, MAX_SEED, RunError, TrainConfig
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.train import make_agent

pytestmark = pytest.mark.integration


class Marker:
    """Unpickled, it creates the file at ``path``: what a crafted run folder would run."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def __reduce__(self):
        return open, (str(self.path), "w")


@pytest.fixture(scope="module")
def trained_run(fmu_dir, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("run") / "run"
    assert cli.main(["-q", "train", "--episodes", "2", "--checkpoint-every", "1", "--out",
                     str(run_dir), *env_args(fmu_dir)]) == 0
    return run_dir


@pytest.fixture(name="run_copy")
def run_copy_fixture(trained_run, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(trained_run, copy)
    return copy


def exit_message(argv: list[str], capsys) -> str:
    """cpg-rl's stderr, after checking it exits 2 (an exception other than SystemExit fails)."""
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    return capsys.readouterr().err


def rewrite_member(archive_path: Path, name: str, payload: bytes) -> None:
    with zipfile.ZipFile(archive_path) as archive:
        members = {info.filename: archive.read(info) for info in archive.infolist()}
    members[name] = payload
    with zipfile.ZipFile(archive_path, "w") as archive:
        for member, content in members.items():
            archive.writestr(member, content)


def test_the_marker_pickle_does_run_code_when_unpickled(tmp_path):
    """The payload of the tests below is live: unpickled, it creates its marker."""
    pickle.loads(pickle.dumps(Marker(tmp_path / "marker")))
    assert (tmp_path / "marker").exists()


def test_a_crafted_model_zip_and_replay_buffer_run_no_code(run_copy, tmp_path, capsys):
    """SB3's JSON holds its objects as base64 pickles (``:serialized:``), and the legacy replay
    buffer is one: none is unpickled. optimize without learning needs only the weights (exit 0);
    a resume, which needs the buffer, refuses the pickle by name."""
    marker = tmp_path / "marker"
    payload = base64.b64encode(pickle.dumps(Marker(marker))).decode()
    model = run_copy / CHECKPOINT / "model.zip"
    with zipfile.ZipFile(model) as archive:
        data = json.loads(archive.read("data"))
    for value in data.values():
        if isinstance(value, dict) and ":serialized:" in value:
            value[":serialized:"] = payload
    rewrite_member(model, "data", json.dumps(data).encode())
    (run_copy / CHECKPOINT / REPLAY_BUFFER).unlink()
    (run_copy / CHECKPOINT / LEGACY_REPLAY_BUFFER).write_bytes(pickle.dumps(Marker(marker)))
    assert cli.main(["optimize", "--agent", str(run_copy), "--actions", "1"]) == 0
    message = exit_message(["train", "--resume", str(run_copy)], capsys)
    assert f"{run_copy / CHECKPOINT / LEGACY_REPLAY_BUFFER}: a replay buffer of an older cpg-rl, " \
           "kept as a pickle, which could run code when loaded: it is not loaded" in message
    message = exit_message(["optimize", "--agent", str(run_copy), "--gradient-steps", "1"], capsys)
    assert "kept as a pickle" in message
    assert not marker.exists()


def test_crafted_weights_are_refused_unrun(run_copy, tmp_path, capsys):
    """A policy.pth that is a pickle of an object, not of tensors: torch's weights_only refuses it."""
    marker = tmp_path / "marker"
    buffer = io.BytesIO()
    torch.save({"q_net.q_net.0.weight": Marker(marker)}, buffer)
    rewrite_member(run_copy / CHECKPOINT / "model.zip", "policy.pth", buffer.getvalue())
    for argv in (["train", "--resume", str(run_copy)], ["optimize", "--agent", str(run_copy)]):
        message = exit_message(argv, capsys)
        assert f"{run_copy / CHECKPOINT / 'model.zip'}: not an agent of this run's configuration " \
               "(UnpicklingError" in message
    assert not marker.exists()


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _garbage(path: Path) -> None:
    path.write_bytes(b"\x00garbage" * 50)


def _empty(path: Path) -> None:
    path.write_bytes(b"")


DAMAGES = {"truncated": _truncate, "garbage": _garbage, "empty": _empty}


@pytest.mark.parametrize("damage", DAMAGES)
@pytest.mark.parametrize("name, commands, message", [
    (f"{CHECKPOINT}/model.zip", ("resume", "optimize"), "model.zip: not an agent"),
    (f"{CHECKPOINT}/{REPLAY_BUFFER}", ("resume", "learn"), "replay_buffer.npz: not a replay buffer"),
    (f"{CHECKPOINT}/state.json", ("resume",), "state.json: not a run state"),
    ("best_parameters.json", ("evaluate", "optimize"), "best_parameters.json: cannot be read"),
    ("config.json", ("resume", "evaluate", "optimize"), "config.json: not a training configuration"),
])
def test_a_damaged_run_folder_file_is_named_with_exit_2(run_copy, name, commands, message, damage,
                                                        capsys):
    DAMAGES[damage](run_copy / name)
    argv = {"resume": ["train", "--resume", str(run_copy)], "evaluate": ["evaluate", str(run_copy)],
            "optimize": ["optimize", "--agent", str(run_copy), "--actions", "1"],
            "learn": ["optimize", "--agent", str(run_copy), "--actions", "1", "--gradient-steps", "1"]}
    for command in commands:
        assert message in exit_message(argv[command], capsys), command


@pytest.mark.parametrize("fields, message", [
    ({"episodes": "many"}, "episodes = 'many' must be an int"),
    ({"gamma": None, "seed": 1.5}, "seed = 1.5 must be an int; gamma = None must be a float"),
    ({"seed": -1}, f"seed = -1 must be in [0, {MAX_SEED}]"),
    ({"buffer_size": 10**12}, f"buffer_size = {10**12} is more than the limit, {LIMITS['buffer_size']}"),
])
def test_a_config_json_of_wrong_values_is_named(run_copy, fields, message, capsys):
    config = json.loads((run_copy / "config.json").read_text())
    (run_copy / "config.json").write_text(json.dumps({**config, **fields}))
    assert message in exit_message(["evaluate", str(run_copy)], capsys)


@pytest.mark.parametrize("state, message", [
    ({"episodes": -3}, "episodes = -3 must be an integer >= 0"),
    ({"best_reward": "high"}, "best_reward = 'high' must be a number"),
    ({"best_parameters_deg": {"A_1": 10}}, "the gait {'A_1': 10} is not one of finite degrees"),
    ({"bogus": 1}, "not a run state (TypeError"),
])
def test_a_state_json_of_wrong_values_is_named(run_copy, state, message, capsys):
    path = run_copy / CHECKPOINT / "state.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **state}))
    assert message in exit_message(["train", "--resume", str(run_copy)], capsys)


@pytest.fixture(scope="module")
def fresh_agent(trained_run):
    config = TrainConfig.load(trained_run / "config.json")
    env = make_env(config.env_kwargs, env_id=config.env_id)
    yield make_agent(config, env)
    env.close()


def test_the_replay_buffer_comes_back_as_it_was_saved(trained_run, fresh_agent):
    load_replay_buffer(fresh_agent, trained_run / CHECKPOINT / REPLAY_BUFFER, 1)
    buffer = fresh_agent.replay_buffer
    # 2 episodes of 3 steps; the last is not stored: training stops before SB3 stores it
    assert buffer.pos == 2 * 3 - 1 and not buffer.full
    assert buffer.observations.shape == (TrainConfig().buffer_size, 1, 8)
    with np.load(trained_run / CHECKPOINT / REPLAY_BUFFER, allow_pickle=False) as stored:
        for name in ("observations", "next_observations", "actions", "rewards", "dones"):
            np.testing.assert_array_equal(getattr(buffer, name), stored[name])
    assert (np.abs(buffer.observations[: buffer.pos]).sum(axis=(1, 2)) > 0).all()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(replacement=st.dictionaries(
    st.sampled_from(["observations", "actions", "rewards", "pos", "full", "extra"]),
    st.one_of(st.integers(-5, 10**5).map(np.int64), st.floats().map(np.float64),
              st.integers(0, 3).map(lambda n: np.full((n, 1), np.nan, np.float32)),
              st.integers(0, 3).map(lambda n: np.zeros((TrainConfig().buffer_size, 1, n), np.float32))),
    min_size=1))
def test_any_changed_replay_buffer_array_loads_whole_or_is_refused(replacement, trained_run,
                                                                    fresh_agent, tmp_path):
    """A buffer of the right arrays loads; any other is a RunError, never another exception."""
    with np.load(trained_run / CHECKPOINT / REPLAY_BUFFER, allow_pickle=False) as stored:
        arrays = {**{name: stored[name] for name in stored.files}, **replacement}
    path = tmp_path / REPLAY_BUFFER
    np.savez(path, **arrays)
    try:
        load_replay_buffer(fresh_agent, path, 1)
    except RunError as error:
        assert str(error).startswith(f"{path}: ")
    else:
        buffer = fresh_agent.replay_buffer
        assert 0 <= buffer.pos < buffer.buffer_size and np.isfinite(buffer.rewards).all()


def test_a_new_run_refuses_a_folder_with_files_and_keeps_them(fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    (out / CHECKPOINT).mkdir(parents=True)
    (out / CHECKPOINT / "thesis.tex").write_text("mine")
    (out / "notes.txt").write_text("mine too")
    argv = ["train", "--episodes", "1", "--out", str(out), *env_args(fmu_dir)]
    assert f"--out {out} is not empty (checkpoint, notes.txt): a new run would mix with what is " \
           "there; --resume continues that run, --force replaces it" in exit_message(argv, capsys)
    assert f"--out {out} holds what a run does not write (checkpoint, notes.txt): --force " \
           "replaces a run's files only" in exit_message([*argv, "--force"], capsys)
    assert (out / CHECKPOINT / "thesis.tex").read_text() == "mine"
    assert (out / "notes.txt").read_text() == "mine too"


def test_force_replaces_a_run_and_leaves_nothing_of_it(trained_run, fmu_dir, tmp_path, capsys):
    out = tmp_path / "out"
    shutil.copytree(trained_run, out)
    (out / "evaluation.json").write_text("[]")
    (out / "gaits.gif").write_bytes(b"GIF89a")
    argv = ["-q", "train", "--episodes", "1", "--checkpoint-every", "1", "--out", str(out),
            *env_args(fmu_dir)]
    message = exit_message(argv, capsys)
    assert f"--out {out} is not empty (best_parameters.json, checkpoint, config.json, " \
           "episodes.csv, evaluation.json, gaits.gif, tensorboard, training_curve.png): a new run " \
           "would mix with what is there; --resume continues that run, --force replaces it" in message
    (out / "tensorboard" / "mine.txt").write_text("a user's file")
    assert "holds what a run does not write (tensorboard)" in exit_message([*argv, "--force"], capsys)
    (out / "tensorboard" / "mine.txt").unlink()
    assert cli.main([*argv, "--force"]) == 0
    assert not (out / "evaluation.json").exists() and not (out / "gaits.gif").exists()
    assert len((out / "episodes.csv").read_text().splitlines()) == 1 + 1
    assert len(list((out / "tensorboard").rglob("events.out.tfevents.*"))) == 1
    assert "--force cannot change" in exit_message(["train", "--resume", str(out), "--force"], capsys)


def test_a_resume_removes_the_evaluation_of_the_agent_it_trains_on(run_copy):
    for name in ("evaluation.json", "gaits.gif", "optimize.csv"):
        (run_copy / name).write_text("of the agent after 2 episodes")
    assert cli.main(["-q", "train", "--resume", str(run_copy), "--episodes", "3"]) == 0
    assert not any((run_copy / name).exists() for name in ("evaluation.json", "gaits.gif", "optimize.csv"))
    assert len((run_copy / "episodes.csv").read_text().splitlines()) == 1 + 3


@pytest.mark.parametrize("argv, message", [
    (["--seed", "-1"], f"seed = -1 must be in [0, {MAX_SEED}]"),
    (["--seed", str(MAX_SEED + 1)], "must be in [0, "),
    (["--episodes", "1000000000000"], f"episodes = 1000000000000 is more than the limit, {LIMITS['episodes']}"),
    (["--episodes", "1e12"], "'1e12' is not an integer"),
    (["--buffer-size", "1000000000"], f"buffer_size = 1000000000 is more than the limit, {LIMITS['buffer_size']}"),
    (["--hidden-width", "4096", "--hidden-layers", "64"],
     f"hidden_layers x hidden_width^2 = 64 x 4096^2 is more than the limit, {MAX_NETWORK_WEIGHTS}"),
    (["--n-envs", "1000"], f"n_envs = 1000 is more than the limit, {LIMITS['n_envs']}"),
    (["--env", "max_episode_steps=100000000000"], "max_episode_steps = 100000000000 is more than the limit"),
])
def test_oversized_or_negative_training_options_exit_2_before_anything_is_allocated(
        argv, message, fmu_dir, tmp_path, capsys, monkeypatch):
    import nacpg_cosim.rl.train

    monkeypatch.setattr(nacpg_cosim.rl.train, "make_vec_env", lambda *a, **k: pytest.fail("allocated"))
    assert message in exit_message(["train", "--out", str(tmp_path / "run"), *env_args(fmu_dir), *argv],
                                   capsys)
    assert not (tmp_path / "run").exists()


@given(seed=st.integers(-2**40, 2**40))
def test_a_seed_option_takes_exactly_the_32_bit_unsigned_integers(seed):
    config = TrainConfig(seed=seed)
    if 0 <= seed <= MAX_SEED:
        config.validate()
        assert cli.build_parser().parse_args(["baseline", "--seed", str(seed)]).seed == seed
    else:
        with pytest.raises(RunError, match=rf"seed = {seed} must be in \[0, {MAX_SEED}\]"):
            config.validate()
        with pytest.raises(SystemExit):
            cli.build_parser().parse_args(["baseline", "--seed", str(seed)])


def test_training_prints_progress_unless_quiet(fmu_dir, tmp_path, capsys):
    argv = ["train", "--episodes", "2", "--out", str(tmp_path / "run"), *env_args(fmu_dir)]
    assert cli.main(argv) == 0
    err = capsys.readouterr().err
    assert "episode 1/2, " in err and ": best reward " in err  # the first at once
    assert cli.main(["-q", *argv, "--force"]) == 0
    assert "episode" not in capsys.readouterr().err


def test_baseline_prints_progress(fmu_dir, tmp_path, capsys):
    assert cli.main(["baseline", "--method", "powell", "--budget", "4", "--out", str(tmp_path),
                     *env_args(fmu_dir)]) == 0
    assert "powell: 1 evaluated, 2 of 4 s simulated: best reward " in capsys.readouterr().err


WITHOUT_THE_EXTRA = """
import sys
for name in ("gymnasium", "torch", "stable_baselines3"):
    sys.modules[name] = None  # import fails and find_spec answers None: not installed
from nacpg_cosim.rl.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("argv", [["--help"], ["train", "--help"], ["baseline", "--help"]])
def test_the_help_works_without_the_rl_extra(argv):
    result = subprocess.run([sys.executable, "-c", WITHOUT_THE_EXTRA, *argv], capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("usage: cpg-rl") and not result.stderr


@pytest.mark.parametrize("argv", [["train"], ["evaluate", "run"], ["baseline"]])
def test_a_command_without_the_rl_extra_says_how_to_install_it(argv):
    result = subprocess.run([sys.executable, "-c", WITHOUT_THE_EXTRA, *argv], capture_output=True,
                            text=True)
    assert result.returncode == 2
    assert (f"cpg-rl {argv[0]} needs the rl extra, which is not installed (no gymnasium, torch, "
            'stable_baselines3): pip install "nacpg-cosim[rl]"') in result.stderr
    assert "Traceback" not in result.stderr


@given(name=st.sampled_from(sorted(set(LIMITS) - {"max_episode_steps"})),
       value=st.integers(-10, 10**13))
def test_a_size_is_taken_exactly_from_1_to_its_limit(name, value):
    config = TrainConfig(**{name: value})
    if 1 <= value <= LIMITS[name] and config.hidden_layers * config.hidden_width**2 <= MAX_NETWORK_WEIGHTS:
        config.validate()
    else:
        with pytest.raises(RunError, match=rf"{name} = {value} (must be >= 1|is more than the limit, "
                                           rf"{LIMITS[name]})|hidden_layers x hidden_width\^2"):
            config.validate()
