"""`orchestrate` given what a hostile or careless user gives it: signals whatever SIGINT's
disposition, locks that are links, two sweeps into one folder, and input that must exit 2 with a
message, never a traceback or a hang."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from orch_fixtures import write_scenario

from nacpg_cosim.orchestration import cli
from nacpg_cosim.orchestration.execution import Execution

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
FISH = str(ROOT / "scenarios" / "fish-initial-gait.yaml")
ORCHESTRATE = str(Path(sys.executable).parent / "orchestrate")
SCENARIO = textwrap.dedent("""\
    name: sine-gain
    stop_time: 1.0
    components:
      src:
        fmu: $OrchSine
        start: {amplitude: 0.5, omega: 1 Hz}
      g:
        fmu: $OrchGain
        start: {k: 3}
    connections:
      - src.y -> g.u
    outputs: [src.y, g.y]
    """)


def rows(path: Path) -> list[list[str]]:
    with path.open(newline="") as table:
        return list(csv.reader(table))


@pytest.fixture
def sigint_ignored():
    """SIGINT ignored, as in a background job of a shell script (``orchestrate run ... &``)."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    yield
    signal.signal(signal.SIGINT, previous)


def test_sigterm_stops_a_run_with_143_when_sigint_is_ignored(tmp_path, fixture_fmus, monkeypatch, sigint_ignored):
    original = Execution.step

    def terminated(self, count=1):
        if self.step_count >= 30:
            os.kill(os.getpid(), signal.SIGTERM)
        original(self, count)

    monkeypatch.setattr(Execution, "step", terminated)
    out = tmp_path / "out"
    assert cli.main(["run", str(write_scenario(tmp_path, SCENARIO, fixture_fmus)), "--results", str(out)]) == 143
    table = rows(out / "timeseries.csv")
    assert len(table) == 1 + 31 and float(table[-1][0]) == 0.3  # stopped after the step in progress
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def test_sigterm_stops_a_background_sweep_with_143(fmu_dir, tmp_path):
    out = tmp_path / "sweep"
    command = [ORCHESTRATE, "sweep", FISH, "--fmu-dir", str(fmu_dir), "--out", str(out), "--workers", "1",
               "--stop-time", "30", "--random", "400", "--vary", "cpg.A_1=5..30 deg"]
    result = subprocess.run(["timeout", "--preserve-status", "-s", "TERM", "12", *command],
                            capture_output=True, text=True, timeout=120,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert result.returncode == 143, result.stderr
    assert "Traceback" not in result.stderr and "interrupted" in result.stderr
    table = rows(out / "sweep.csv")
    assert [int(row[0]) for row in table[1:]] == sorted({int(row[0]) for row in table[1:]})


@pytest.mark.parametrize("kind", ["symlink", "dangling symlink", "hard link", "fifo"])
def test_a_lock_file_that_is_a_link_or_not_a_file_is_refused_and_left_alone(tmp_path, fixture_fmus, capsys, kind):
    out, victim = tmp_path / "out", tmp_path / "victim.txt"
    out.mkdir()
    lock = out / ".orchestrate-run.lock"
    if kind == "fifo":
        os.mkfifo(lock)
    else:
        if kind != "dangling symlink":
            victim.write_text("the user's file\n")
        (os.link if kind == "hard link" else os.symlink)(victim, lock)
    assert cli.main(["run", str(write_scenario(tmp_path, SCENARIO, fixture_fmus)), "--results", str(out)]) == 2
    err = capsys.readouterr().err
    what = {"symlink": "a symbolic link", "dangling symlink": "a symbolic link", "hard link": "a hard link to "
            "another file", "fifo": "not a regular file"}[kind]
    assert f"the results folder {out} cannot be written: its lock file .orchestrate-run.lock is {what}: " \
           "remove it" in err and "Traceback" not in err
    assert not (out / "timeseries.csv").exists()
    assert victim.read_text() == "the user's file\n" if kind != "dangling symlink" and kind != "fifo" \
        else not victim.exists()


def test_the_build_lock_is_never_followed(tmp_path, capsys):
    out, victim = tmp_path / "fmus", tmp_path / "victim.txt"
    out.mkdir()
    os.symlink(victim, out / ".build.lock")
    assert cli.main(["build", "--out", str(out)]) == 2
    assert f"cannot write {out}: its lock file .build.lock is a symbolic link: remove it" in capsys.readouterr().err
    assert not victim.exists() and list(out.iterdir()) == [out / ".build.lock"]


SMALL_SWEEP = ["--stop-time", "2", "--workers", "1", "--vary", "cpg.A_1=5..30 deg:4"]


def sweep(fmu_dir: Path, out: Path, *options: str) -> int:
    return cli.main(["sweep", FISH, "--fmu-dir", str(fmu_dir), "--out", str(out), *options])


def test_a_sweep_into_a_folder_in_use_is_refused_naming_the_first(fmu_dir, tmp_path, capsys):
    from nacpg_cosim.orchestration.results import lock_folder

    out = tmp_path / "sweep"
    with lock_folder(out, "`orchestrate sweep first.yaml`", "--out"):
        assert sweep(fmu_dir, out, *SMALL_SWEEP) == 2
        err = capsys.readouterr().err
        assert f"the results folder {out} is in use by `orchestrate sweep first.yaml` (pid {os.getpid()}, " \
               "started " in err and "give another folder (--out)" in err
        assert not (out / "sweep.csv").exists()
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0  # released on exit


def test_a_doubled_table_is_repaired_by_a_rerun(fmu_dir, tmp_path, capsys):
    out = tmp_path / "sweep"
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0
    whole, front = (out / "sweep.csv").read_text(), (out / "pareto.csv").read_text()
    header, *body = whole.splitlines(keepends=True)
    (out / "sweep.csv").write_text(header + "".join(body[::-1]) + "".join(body))  # two sweeps' rows, unsorted
    capsys.readouterr()
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0
    assert "4 points (0 run now, 4 done before; 0 failed)" in capsys.readouterr().out
    assert (out / "sweep.csv").read_text() == whole and (out / "pareto.csv").read_text() == front


@pytest.mark.parametrize("damage, problem", [
    ("7,0.1,completed,,2.0\n", "line 6: not a row of this sweep (5 of 13 cells, index '7' of 0..3)"),
    ("x" * 30 + "\n", "line 6: not a row of this sweep (1 of 13 cells, index 'xxxxxxxxxxxxxxxxxxxx' of 0..3)"),
    ('"unclosed\n', "line 6: not a row of this sweep"),
    ("\x00\n", "line 6: not a row of this sweep (1 of 13 cells, index '\\x00' of"),
])
def test_a_damaged_table_exits_2_naming_the_line(fmu_dir, tmp_path, capsys, damage, problem):
    out = tmp_path / "sweep"
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 0
    before = (out / "sweep.csv").read_text() + damage
    (out / "sweep.csv").write_text(before)
    capsys.readouterr()
    assert sweep(fmu_dir, out, *SMALL_SWEEP) == 2
    err = capsys.readouterr().err
    assert problem in err and "Traceback" not in err
    assert (out / "sweep.csv").read_text() == before
