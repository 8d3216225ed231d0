"""Benchmark of the co-simulation master: NACPG + RoboticFish, in both flavours, against the FMI floor.

Prints, from one run of this script (the systems' runs interleaved, medians of the repeats), at
10 ms steps with the paper scenario's ten outputs recorded:

* us per step and real-time factor of four systems wired the same way (four connections, ten
  recorded outputs): the native NACPG.fmu + RoboticFish.fmu, their pythonfmu flavour
  (python/NACPG.fmu + python/RoboticFish.fmu), and two empty FMUs of each flavour (the FMI floor
  of that flavour; benchmarks/empty_fmu.py), each also without a recorder;
* the native pair's real-time factor (goal: at least 1,000) and its cost beside two empty native
  FMUs (goal: at most 2.5x); the pythonfmu pair's cost beside two empty pythonfmu FMUs (the old
  goal: at most 2x); the native pair's speed-up over the pythonfmu one;
* for the native pair and its floor, the FMI calls and input copies alone against the master's
  loop, events and observers; for the native pair, the recording overhead and the one-off CSV
  write (each cost the median of per-repeat differences of runs made back to back, or "within this
  machine's noise" when some difference is not positive);
* reads of the native pair's variables by name (``execution.get``), through handles and through
  one group of the ten outputs;
* with ``--against DIR``, the native pair built into DIR (an older build, say) interleaved with
  the others, and the ratio of the two pairs' steps.

Not a timed test; with the venv active (``. .venv/bin/activate``):
``python benchmarks/bench_cosim.py [--fmu-dir build/fmus] [--repeats 5] [--against DIR]``.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from empty_fmu import build_native_empty_fmu

from nacpg_cosim.components.build import build_all, fmu_folder
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.observers import write_csv
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.orchestration.scenario_file import parse_scenario
from nacpg_cosim.orchestration.system import resolve

STOP_TIME = 20.0
NATIVE, PYTHON = "NACPG + RoboticFish", "python/NACPG + python/RoboticFish"
EMPTY_NATIVE, EMPTY_PYTHON = "2 x empty native", "2 x empty pythonfmu"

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
    """Seconds for the FMI calls and input copies the master makes, made straight (Gauss-Seidel
    order), without its loop, events and observers. An FMU with no connected input gets no write,
    as in the master: an empty fmi2SetReal for the source FMU each step made this 'floor' cost
    more than the master's whole step, so the loop's cost printed negative."""
    slots, signals = execution.algorithm.slots, execution.algorithm.signals
    step = execution.system.step_size
    fed = [slot.inputs.size > 0 for slot in slots]
    execution.reset()
    started = time.perf_counter()
    for n in range(execution.system.steps):
        for slot, has_inputs in zip(slots, fed):
            if has_inputs:
                signals.take(slot.sources, out=slot.inputs.values)
                slot.instance.write(slot.inputs)
            slot.instance.do_step(n * step, step)
            slot.instance.read(slot.outputs)
    return time.perf_counter() - started


def paired_cost(totals: list[float], parts: list[float], steps: int) -> str:
    """What ``totals`` cost beyond ``parts`` per step, from the difference of each repeat's pair
    (measured back to back) rather than of two medians; pairs that reach zero are said to be within
    the noise: on this shared machine the noise is then larger than the cost."""
    differences = sorted((total - part) / steps * 1e6 for total, part in zip(totals, parts))
    median = statistics.median(differences)
    spread = f"{differences[0]:.2f} to {differences[-1]:.2f} over {len(differences)} repeats"
    if differences[0] <= 0.0:
        return f"within this machine's noise (median {median:.2f} us/step; pairs from {spread})"
    return f"{median:.2f} us/step ({spread})"


def bench_reads(execution: Execution, calls: int = 20000) -> None:
    """Microseconds per read of a recorded output and of a parameter (read from its FMU): by
    name with ``execution.get``, through a handle, and of the ten outputs through one group."""
    outputs = [f"{c}.{v.name}" for c, v in execution.system.outputs]

    def per_call(read: Callable[[], object]) -> float:
        started = time.perf_counter()
        for _ in range(calls):
            read()
        return (time.perf_counter() - started) / calls * 1e6

    group, out = execution.handles(outputs), np.empty(len(outputs))
    for name in (outputs[0], "cpg.omega"):
        handle = execution.variable(name)
        print(f"read {name}: execution.get {per_call(lambda: execution.get(name)):.2f} us, "
              f"handle {per_call(handle.get):.2f} us")
    print(f"read the {len(outputs)} outputs: {len(outputs)} handles "
          f"{per_call(lambda: [h.get() for h in group.handles]):.2f} us, "
          f"one group {per_call(lambda: group.get(out)):.2f} us")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--against", type=Path, help="a folder with another build's NACPG.fmu and RoboticFish.fmu")
    args = parser.parse_args()
    args.fmu_dir = fmu_folder(args.fmu_dir)  # the per-user cache by default, as orchestrate run
    pairs = {NATIVE: args.fmu_dir, PYTHON: args.fmu_dir / "python"}
    against = f"{NATIVE} from {args.against}" if args.against else None
    if not all((folder / f"{name}.fmu").exists() for folder in pairs.values() for name in ("NACPG", "RoboticFish")):
        build_all(args.fmu_dir)  # the per-user cache by default, as orchestrate run
    with tempfile.TemporaryDirectory(prefix="bench_cosim_") as scratch:
        started = time.perf_counter()
        empty = build_native_empty_fmu(Path(scratch), [f"u_{k}" for k in range(1, 5)],
                                       [f"y_{k}" for k in range(1, 11)])
        print(f"empty FMUs (pythonfmu, then native) built in {time.perf_counter() - started:.2f} s")
        texts = {label: PAPER.format(stop=STOP_TIME, nacpg=folder / "NACPG.fmu", fish=folder / "RoboticFish.fmu")
                 for label, folder in {**pairs, **({against: args.against} if against else {})}.items()}
        texts[EMPTY_NATIVE] = EMPTY.format(stop=STOP_TIME, empty=empty)
        texts[EMPTY_PYTHON] = EMPTY.format(stop=STOP_TIME, empty=empty.parent / "python" / empty.name)
        systems = {label: resolve(parse_scenario(text)) for label, text in texts.items()}
        executions = {(label, record): Execution(system, record=record)
                      for label, system in systems.items() for record in (True, False)}
        for execution in executions.values():
            execution.initialize()
        samples: dict[tuple[str, bool], list[float]] = {key: [] for key in executions}
        bare: dict[str, list[float]] = {label: [] for label in (NATIVE, EMPTY_NATIVE)}
        for _ in range(args.repeats):  # interleaved: every system sees the same machine load
            for (label, record), execution in executions.items():
                samples[(label, record)] += timed_runs(execution, 1)
                if label in bare and not record:  # its pair, right after it
                    bare[label].append(bare_calls(execution))
        steps = next(iter(systems.values())).steps
        per_step = {key: statistics.median(values) / steps * 1e6 for key, values in samples.items()}
        print(f"{steps} steps of 10 ms ({STOP_TIME:g} s simulated), median of {args.repeats} runs")
        width = 2 + max(len(label) for label, _ in per_step)
        print(f"{'system':<{width}}{'recording':>10}{'us/step':>10}{'RTF':>9}")
        for (label, record), micros in per_step.items():
            print(f"{label:<{width}}{'on' if record else 'off':>10}{micros:>10.2f}{1e4 / micros:>9.0f}")
        native, python = per_step[(NATIVE, True)], per_step[(PYTHON, True)]
        native_floor, python_floor = per_step[(EMPTY_NATIVE, True)], per_step[(EMPTY_PYTHON, True)]
        print(f"real-time factor {NATIVE}: {1e4 / native:.0f} (goal >= 1000)")
        print(f"{NATIVE} vs two empty native FMUs: {native / native_floor:.2f} x (goal <= 2.5)")
        print(f"{PYTHON} vs two empty pythonfmu FMUs: {python / python_floor:.2f} x (old goal <= 2)")
        if against:
            print(f"{NATIVE} against {against}: {native / per_step[(against, True)]:.3f} x the step "
                  f"(recording off: {per_step[(NATIVE, False)] / per_step[(against, False)]:.3f} x)")
        print(f"native vs pythonfmu: {NATIVE} {python / native:.1f} x faster than {PYTHON}; "
              f"the empty native pair {python_floor / native_floor:.1f} x faster than the pythonfmu one")
        for label, values in bare.items():
            calls = statistics.median(values) / steps * 1e6
            print(f"{label}: the FMI calls and input copies alone {calls:.2f} us/step; the "
                  f"master's loop, events and observers {paired_cost(samples[(label, False)], values, steps)}")
        recorder = executions[(NATIVE, True)].recorder
        started = time.perf_counter()
        write_csv(recorder, Path(scratch) / "timeseries.csv")
        written = time.perf_counter() - started
        print(f"recording ({NATIVE}): {paired_cost(samples[(NATIVE, True)], samples[(NATIVE, False)], steps)}, "
              f"against a step of {native:.2f} us; CSV of {len(recorder)} rows written once in {written * 1e3:.0f} ms")
        bench_reads(executions[(NATIVE, True)])
        for execution in executions.values():
            execution.close()
        for system in systems.values():
            system.close()


if __name__ == "__main__":
    main()
    end_process(0)  # pythonfmu's FMUs can crash an exiting interpreter
