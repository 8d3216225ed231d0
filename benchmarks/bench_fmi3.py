"""Benchmark of the master on FMI 3.0: fmi3/NACPG + fmi3/RoboticFish beside NACPG + RoboticFish (FMI 2.0).

Prints, from one run of this script (the pairs' runs interleaved, medians of the repeats), at
10 ms steps with the paper scenario's ten outputs recorded (bench_cosim.py's PAPER system), the
us per step and real-time factor of the native FMI 2.0 pair, the native FMI 3.0 pair and the two
mixed pairs, and each one's cost beside the FMI 2.0 pair.

Not a timed test; with the venv active (``. .venv/bin/activate``):
``python benchmarks/bench_fmi3.py [--fmu-dir build/fmus] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from bench_cosim import PAPER, STOP_TIME, timed_runs

from nacpg_cosim.components.build import build_all, fmu_folder
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.orchestration.scenario_file import parse_scenario
from nacpg_cosim.orchestration.system import resolve

PAIRS = {"NACPG + RoboticFish (FMI 2.0)": ("NACPG", "RoboticFish"),
         "fmi3/NACPG + fmi3/RoboticFish (FMI 3.0)": ("fmi3/NACPG", "fmi3/RoboticFish"),
         "fmi3/NACPG + RoboticFish (mixed)": ("fmi3/NACPG", "RoboticFish"),
         "NACPG + fmi3/RoboticFish (mixed)": ("NACPG", "fmi3/RoboticFish")}
REFERENCE = next(iter(PAIRS))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    args.fmu_dir = fmu_folder(args.fmu_dir)  # the per-user cache by default, as orchestrate run
    if not all((args.fmu_dir / f"{name}.fmu").exists() for pair in PAIRS.values() for name in pair):
        build_all(args.fmu_dir)  # the per-user cache by default, as orchestrate run
    executions = {}
    for label, (cpg, fish) in PAIRS.items():
        text = PAPER.format(stop=STOP_TIME, nacpg=args.fmu_dir / f"{cpg}.fmu", fish=args.fmu_dir / f"{fish}.fmu")
        executions[label] = Execution(resolve(parse_scenario(text)), owns_system=True)
        executions[label].initialize()
    samples: dict[str, list[float]] = {label: [] for label in executions}
    for _ in range(args.repeats):  # interleaved: every pair sees the same machine load
        for label, execution in executions.items():
            samples[label] += timed_runs(execution, 1)
    steps = executions[REFERENCE].system.steps
    per_step = {label: statistics.median(values) / steps * 1e6 for label, values in samples.items()}
    print(f"{steps} steps of 10 ms ({STOP_TIME:g} s simulated), 10 outputs recorded, median of "
          f"{args.repeats} runs")
    print(f"{'system':<42}{'us/step':>10}{'RTF':>9}{'vs FMI 2.0':>12}")
    for label, micros in per_step.items():
        print(f"{label:<42}{micros:>10.2f}{1e4 / micros:>9.0f}{micros / per_step[REFERENCE]:>11.2f}x")
    for execution in executions.values():
        execution.close()


if __name__ == "__main__":
    main()
    end_process(0)  # pythonfmu's FMUs can crash an exiting interpreter
