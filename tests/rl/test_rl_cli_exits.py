"""cpg-rl's exit statuses and signals are orchestrate's (nacpg_cosim.orchestration.commands): 0
done, 1 failed, 2 bad input, 130 Ctrl-C, 143 SIGTERM handled as Ctrl-C, what was written kept."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rl_fixtures import env_args

from nacpg_cosim.orchestration import cli as orchestrate_cli
from nacpg_cosim.orchestration import commands
from nacpg_cosim.orchestration.errors import CosimError
from nacpg_cosim.rl import cli, evaluate
from nacpg_cosim.rl.config import RunError


def evaluating(monkeypatch, action) -> None:
    """``cpg-rl evaluate`` does ``action(run_dir)`` instead of evaluating."""
    def evaluate_run(run_dir):
        action()
        return None, "the table"

    monkeypatch.setattr(evaluate, "evaluate_run", evaluate_run)


def terminate() -> None:
    os.kill(os.getpid(), signal.SIGTERM)
    for _ in range(1000):  # the handler runs between two bytecodes
        time.sleep(0.001)
    raise AssertionError("SIGTERM did not interrupt the command")


def interrupt() -> None:
    raise KeyboardInterrupt


def fail() -> None:
    raise CosimError("the fish refused the step")


def refuse() -> None:
    raise RunError("no checkpoint in the run folder")


def test_both_command_lines_use_the_one_set_of_exit_statuses():
    for name, status in (("EXIT_FAILED", 1), ("EXIT_INTERRUPTED", 130)):
        assert getattr(cli, name) == getattr(orchestrate_cli, name) == getattr(commands, name) == status
    assert cli.run_command is orchestrate_cli.run_command is commands.run_command


@pytest.mark.parametrize("action, status, message", [
    (lambda: None, 0, None),
    (fail, 1, "cpg-rl: co-simulation failed: the fish refused the step"),
    (interrupt, 130, "cpg-rl: interrupted"),
    (terminate, 143, "cpg-rl: interrupted"),
])
def test_a_command_ends_with_the_status_of_how_it_ended(action, status, message, monkeypatch, tmp_path, capsys):
    evaluating(monkeypatch, action)
    handler = signal.getsignal(signal.SIGTERM)
    assert cli.main(["evaluate", str(tmp_path)]) == status
    assert signal.getsignal(signal.SIGTERM) is handler  # restored
    err = capsys.readouterr().err
    assert (message in err) if message else err == ""
    assert "Traceback" not in err


def test_bad_input_found_by_a_command_exits_2_with_its_message(monkeypatch, tmp_path, capsys):
    evaluating(monkeypatch, refuse)
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["evaluate", str(tmp_path)])
    assert exit_info.value.code == commands.EXIT_INVALID == 2
    assert "cpg-rl: error: no checkpoint in the run folder" in capsys.readouterr().err


def test_sigterm_is_handled_as_ctrl_c_whatever_sigint_s_disposition(monkeypatch, tmp_path, sigint):
    evaluating(monkeypatch, terminate)
    assert cli.main(["evaluate", str(tmp_path)]) == 143
    assert signal.getsignal(signal.SIGINT) is sigint


def episode_rows(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.integration
def test_a_sigterm_while_training_exits_143_and_keeps_the_episodes_written(fmu_dir, tmp_path):
    run_dir = tmp_path / "run"
    command = [str(Path(sys.executable).parent / "cpg-rl"), "-q", "train", "--episodes", "100000",
               "--out", str(run_dir), *env_args(fmu_dir)]
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "TMPDIR": str(tmp_path)})
    waited = time.monotonic()
    while len(episode_rows(run_dir / "episodes.csv")) < 2:
        assert process.poll() is None and time.monotonic() - waited < 300, "the training never ended an episode"
        time.sleep(0.1)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 143, stderr
    assert "cpg-rl: interrupted" in stderr and "Traceback" not in stderr
    rows = episode_rows(run_dir / "episodes.csv")
    assert len(rows) >= 2 and all(None not in row.values() for row in rows)  # whole rows only
    assert [int(row["episode"]) for row in rows] == list(range(1, len(rows) + 1))
