"""Benchmark what ``orchestrate run`` holds as the run gets longer: peak memory and wall time.

Runs scenarios/fish-initial-gait.yaml (the fish at the paper's initial gait) with the default
flags, or those given after ``--``, in a child process for each ``--stop-time`` and prints its
peak resident memory (``os.wait4``'s ru_maxrss: the child's, or its own child's, ffmpeg's, if
larger), its wall time and its exit status. Linux counts in a child's ru_maxrss the memory of
the process that started it (the parent's pages it ran on until its exec), so the figure is
right only from a small parent such as this script: a test runs it, rather than starting the
runs from its own large process. The goal: a 2 h run peaks within 50 MB of a 20 s run
(``tests/orchestration/test_orch_bounded.py`` asserts it). A benchmark, not a test; with the
venv active (``. .venv/bin/activate``):
``python benchmarks/bench_run_memory.py [--stop-time S ...] [--out DIR] [-- --no-animation]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "fish-initial-gait.yaml"
ORCHESTRATE = Path(sys.executable).parent / "orchestrate"


def peak_of_run(stop_time: float, folder: Path, options: list[str]) -> tuple[float, float, int]:
    """(peak RSS [MB], wall time [s], exit status) of one ``orchestrate run``."""
    command = [str(ORCHESTRATE), "run", str(SCENARIO), "--stop-time", f"{stop_time:g}",
               "--results", str(folder), *options]
    start = time.perf_counter()
    child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    child.returncode = os.waitstatus_to_exitcode(status)
    child.stderr.close()
    return usage.ru_maxrss / 1024, wall, child.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, nargs="+", default=[20.0, 7200.0], metavar="S")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="the runs' results folders go in DIR/run-<stop time> (default: a temporary folder)")
    parser.add_argument("options", nargs="*", help="orchestrate run's options, after --")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as temporary:
        folder = args.out or Path(temporary)
        for stop_time in args.stop_time:
            peak, wall, status = peak_of_run(stop_time, folder / f"run-{stop_time:g}", args.options)
            print(f"--stop-time {stop_time:>6g} {' '.join(args.options) or '(default flags)'}: "
                  f"peak {peak:6.1f} MB, {wall:6.1f} s, exit {status}")


if __name__ == "__main__":
    main()
