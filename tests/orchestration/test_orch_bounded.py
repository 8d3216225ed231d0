"""`orchestrate run` is bounded by what the user asked for, with the default flags: a 2 h run's
peak memory is a 20 s run's (the animation shows the last minute, the metrics are computed as
the run goes, nothing keeps the run), and a Ctrl-C or a SIGTERM stops any phase (stepping,
metrics, animation) within a second, keeping whole files and a summary that says so.

The interrupt tests measure the time from the signal to the exit and assert a generous bound
(the machine may be busy); ``benchmarks/bench_run_memory.py`` prints the memory figures."""

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from orch_fixtures import require_fish
from PIL import Image

from nacpg_cosim.orchestration import cli, summaries

pytestmark = pytest.mark.integration

SCENARIO = Path(__file__).parents[2] / "scenarios" / "fish-initial-gait.yaml"
ORCHESTRATE = str(Path(sys.executable).parent / "orchestrate")
ANSWER_BOUND = 5.0
"""Seconds from a signal to the exit at most (the goal is 1 s; the bound leaves room for a busy machine)."""


def run_child(fmu_dir: Path, out: Path, stop_time: float, *options: str) -> subprocess.Popen:
    return subprocess.Popen([ORCHESTRATE, "run", str(SCENARIO), "--stop-time", f"{stop_time:g}",
                             "--results", str(out), "--fmu-dir", str(fmu_dir), *options],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


BENCHMARK = Path(__file__).parents[2] / "benchmarks" / "bench_run_memory.py"
PEAK = re.compile(r"--stop-time +(\S+) .*: peak +([\d.]+) MB, +[\d.]+ s, exit (\d+)")


def test_a_two_hour_run_peaks_within_50_mb_of_a_20_s_run(tmp_path, fmu_dir):
    """Default flags: the animation (its last minute, 1500 frames), the plots and the metrics.
    The runs are started by benchmarks/bench_run_memory.py, a small process: a child's ru_maxrss
    counts the memory of the process that started it, here pytest's."""
    require_fish()
    result = subprocess.run([sys.executable, str(BENCHMARK), "--stop-time", "20", "7200", "--out", str(tmp_path),
                             "--", "--fmu-dir", str(fmu_dir)], capture_output=True, text=True, check=True)
    print(result.stdout)
    peaks = {float(time): (float(peak), int(status)) for time, peak, status in PEAK.findall(result.stdout)}
    assert [status for _, status in peaks.values()] == [0, 0]
    assert peaks[7200.0][0] - peaks[20.0][0] < 50.0
    summary = json.loads((tmp_path / "run-7200" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["metrics"]["fish"][0]["to"] == 7200.0
    with Image.open(tmp_path / "run-7200" / "swim.gif") as gif:
        assert gif.n_frames == 60 * 25


def wait_for(condition, seconds: float = 120.0) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "the run never reached the phase"
        time.sleep(0.02)


def interrupt(child: subprocess.Popen, signum: int) -> float:
    """Send ``signum``; the seconds until the child exits."""
    sent = time.perf_counter()
    child.send_signal(signum)
    child.wait(timeout=60)
    return time.perf_counter() - sent


def assert_whole_results(out: Path, note: str) -> dict:
    """timeseries.csv in whole rows, every file listed there, and a summary saying interrupted."""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and any(note in line for line in summary["notes"])
    text = (out / "timeseries.csv").read_text()
    assert text.endswith("\n")
    rows = list(csv.reader(text.splitlines()))
    assert len(rows) > 1 and {len(row) for row in rows} == {len(rows[0])}
    assert all((out / name).is_file() for name in summary["files"])
    return summary


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupt_while_stepping_answers_at_once(tmp_path, fmu_dir, signum, status):
    require_fish()
    out = tmp_path / "out"
    child = run_child(fmu_dir, out, 7200.0)
    csv_path = out / "timeseries.csv"
    wait_for(lambda: csv_path.exists() and csv_path.stat().st_size > 200_000)
    answered = interrupt(child, signum)
    print(f"{signal.Signals(signum).name} while stepping: exit after {answered:.3f} s")
    assert child.returncode == status, child.stderr.read()
    assert answered < ANSWER_BOUND
    summary = assert_whole_results(out, "the plots and animations were not written")
    assert summary["metrics"]["fish"][0]["to"] == summary["end_time"]  # the metrics of the rows run
    assert not list(out.glob("swim*"))


def test_an_interrupt_while_animating_leaves_a_gif_of_the_frames_drawn(tmp_path, fmu_dir):
    require_fish()
    out = tmp_path / "out"
    child = run_child(fmu_dir, out, 120.0)
    wait_for(lambda: (out / "swim.gif").exists() and (out / "swim.gif").stat().st_size > 100_000)
    answered = interrupt(child, signal.SIGINT)
    print(f"SIGINT while animating: exit after {answered:.3f} s")
    assert child.returncode == 130, child.stderr.read()
    assert answered < ANSWER_BOUND
    summary = assert_whole_results(out, "interrupted while writing the animations")
    assert "swim.gif" in summary["files"] and not (out / "swim.mp4").exists()
    with Image.open(out / "swim.gif") as gif:
        assert 1 <= gif.n_frames < 60 * 25
        gif.seek(gif.n_frames - 1)
        gif.load()  # the last frame decodes whole
    assert summary["metrics"]["fish"][0]["to"] == 120.0


class SlowMetrics:
    """A plug-in whose metrics take long: it sends its own process a SIGINT, then works on."""

    entry_names = ("n",)
    objectives = None
    file_patterns = ()

    def requests(self, system):
        return {"fish": {"x": ("fish", "x")}}

    def start(self, request, run):
        return self

    def add(self, time, arrays):
        pass

    def entries(self):
        SlowMetrics.signalled = time.perf_counter()
        os.kill(os.getpid(), signal.SIGINT)
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            sum(range(1000))
        return [{"from": 0.0, "to": 1.0, "n": 0}], []

    def describe(self, entry):
        return ""

    def write_files(self, folder, alone):
        return []


def test_an_interrupt_while_computing_the_metrics_answers_at_once(tmp_path, fmu_dir, monkeypatch):
    require_fish()
    monkeypatch.setattr(summaries, "installed", lambda: (SlowMetrics(),))
    out = tmp_path / "out"
    status = cli.main(["run", str(SCENARIO), "--stop-time", "2", "--results", str(out), "--fmu-dir", str(fmu_dir)])
    answered = time.perf_counter() - SlowMetrics.signalled
    print(f"SIGINT while computing the metrics: returned after {answered:.3f} s")
    assert status == 130 and answered < ANSWER_BOUND
    summary = assert_whole_results(out, "interrupted while writing the metrics")
    assert summary["metrics"] == {} and summary["files"] == ["timeseries.csv"]
