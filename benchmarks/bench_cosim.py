"""Benchmark of the co-simulation master: NACPG + RoboticFish against the FMI floor.

Prints, from one run of this script (interleaved repeats, medians):

* the real-time factor of NACPG.fmu + RoboticFish.fmu at 10 ms, recording the paper scenario's
  ten outputs (goal: at least 100);
* the same system's cost per step beside two empty pythonfmu FMUs wired the same way (four
  connections, ten recorded outputs): the FMI floor (goal: at most 2x);
* the recording overhead: the same runs without a recorder, and the one-off CSV write.

Not a timed test: ``python benchmarks/bench_cosim.py [--fmu-dir build/fmus] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from empty_fmu import build_empty_fmu  # noqa: E402

from orchestration.build import DEFAULT_OUT  # noqa: E402
from orchestration.config import parse_scenario  # noqa: E402
from orchestration.execution import Execution  # noqa: E402
from orchestration.observers import write_csv  # noqa: E402
from orchestration.system import resolve  # noqa: E402

STOP_TIME = 20.0

PAPER = """\
name: bench-paper
stop_time: {stop}
components:
  cpg: {{fmu: {nacpg}, start: {{omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg,
                                A_4: 25 deg, dphi_1: 30 deg, dphi_2: 15 deg, dphi_3: 15 deg}}}}
  fish: {{fmu: {fish}}}
connections: [cpg.theta_1 -> fish.theta_cmd_1, cpg.theta_2 -> fish.theta_cmd_2,
              cpg.theta_3 -> fish.theta_cmd_3, cpg.theta_4 -> fish.theta_cmd_4]
outputs: [cpg.theta_1, cpg.theta_2, cpg.theta_3, cpg.theta_4, fish.x, fish.y, fish.vx, fish.vy,
          fish.u, fish.v]
"""

EMPTY = """\
name: bench-empty
stop_time: {stop}
components:
  a: {{fmu: {empty}}}
  b: {{fmu: {empty}}}
connections: [a.y_1 -> b.u_1, a.y_2 -> b.u_2, a.y_3 -> b.u_3, a.y_4 -> b.u_4]
outputs: [a.y_1, a.y_2, a.y_3, a.y_4, b.y_1, b.y_2, b.y_3, b.y_4, b.y_5, b.y_6]
"""


def timed_runs(execution: Execution, repeats: int) -> list[float]:
    """Seconds per run from t = 0 to the stop time, restarting with reset() in between."""
    times = []
    for _ in range(repeats):
        execution.reset()
        started = time.perf_counter()
        execution.run()
        times.append(time.perf_counter() - started)
    return times


def bare_calls(execution: Execution) -> float:
    """Seconds for the same FMI calls made straight (Gauss-Seidel order, inputs refreshed),
    without the master's loop, events and observers."""
    slots, signals = execution.algorithm.slots, execution.algorithm.signals
    step = execution.system.step_size
    execution.reset()
    started = time.perf_counter()
    for n in range(execution.system.steps):
        for slot in slots:
            np.take(signals, slot.sources, out=slot.inputs.values)
            slot.instance.write(slot.inputs)
            slot.instance.do_step(n * step, step)
            slot.instance.read(slot.outputs)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    nacpg, fish = args.fmu_dir / "NACPG.fmu", args.fmu_dir / "RoboticFish.fmu"
    for path in (nacpg, fish):
        if not path.exists():
            sys.exit(f"{path} is missing: run `orchestrate build` first")
    with tempfile.TemporaryDirectory(prefix="bench_cosim_") as scratch:
        started = time.perf_counter()
        empty = build_empty_fmu(Path(scratch), [f"u_{k}" for k in range(1, 5)],
                                [f"y_{k}" for k in range(1, 11)])
        print(f"empty FMU built in {time.perf_counter() - started:.2f} s")
        texts = {"NACPG + RoboticFish": PAPER.format(stop=STOP_TIME, nacpg=nacpg, fish=fish),
                 "2 x empty pythonfmu": EMPTY.format(stop=STOP_TIME, empty=empty)}
        systems = {label: resolve(parse_scenario(text)) for label, text in texts.items()}
        executions = {(label, record): Execution(system, record=record)
                      for label, system in systems.items() for record in (True, False)}
        for execution in executions.values():
            execution.initialize()
        samples: dict[tuple[str, bool], list[float]] = {key: [] for key in executions}
        bare: dict[str, list[float]] = {label: [] for label in texts}
        for _ in range(args.repeats):
            for key, execution in executions.items():
                samples[key] += timed_runs(execution, 1)
            for label in texts:
                bare[label].append(bare_calls(executions[(label, False)]))
        steps = next(iter(systems.values())).steps
        per_step = {key: statistics.median(values) / steps * 1e6 for key, values in samples.items()}
        print(f"{steps} steps of 10 ms ({STOP_TIME:g} s simulated), median of {args.repeats} runs")
        print(f"{'system':<22}{'recording':>10}{'us/step':>10}{'RTF':>9}")
        for (label, record), micros in per_step.items():
            print(f"{label:<22}{'on' if record else 'off':>10}{micros:>10.1f}{1e4 / micros:>9.0f}")
        cosim, floor = per_step[("NACPG + RoboticFish", True)], per_step[("2 x empty pythonfmu", True)]
        print(f"real-time factor NACPG + RoboticFish: {1e4 / cosim:.0f} (goal >= 100)")
        print(f"cost vs two empty pythonfmu FMUs: {cosim / floor:.2f} x (goal <= 2)")
        for label, values in bare.items():
            calls = statistics.median(values) / steps * 1e6
            print(f"{label}: the FMI calls and input copies alone {calls:.1f} us/step; the "
                  f"master's loop, events and observers {per_step[(label, False)] - calls:+.1f}")
        overhead = cosim - per_step[("NACPG + RoboticFish", False)]
        recorder = executions[("NACPG + RoboticFish", True)].recorder
        started = time.perf_counter()
        write_csv(recorder, Path(scratch) / "timeseries.csv")
        written = time.perf_counter() - started
        print(f"recording: {overhead:.2f} us/step ({100 * overhead / cosim:.1f} % of the step); "
              f"CSV of {len(recorder)} rows written once in {written * 1e3:.0f} ms")
        for execution in executions.values():
            execution.close()
        for system in systems.values():
            system.close()


if __name__ == "__main__":
    main()
