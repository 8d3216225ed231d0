"""Benchmark of the co-simulation master: NACPG + RoboticFish, in both flavours, against the FMI floor.

Prints, from one run of this script (the systems' runs interleaved, medians of the repeats), at
10 ms steps with the paper scenario's ten outputs recorded:

* us per step and real-time factor of four systems wired the same way (four connections, ten
  recorded outputs): the native NACPG.fmu + RoboticFish.fmu, their pythonfmu flavour
  (python/NACPG.fmu + python/RoboticFish.fmu), and two empty FMUs of each flavour (the FMI floor
  of that flavour; benchmarks/empty_fmu.py), each stepped in the master's loop in C, also without
  a recorder, and in its Python loop (``native_loop=False``);
* the floor of the master's step: a plain C loop (benchmarks/cosim_floor.c) over the same native
  FMUs, instantiated by the master, making the same calls (get, set, doStep, get, into a row
  buffer) and nothing else; the master's step against it (goal: at most 1.2x);
* the native pair's real-time factor (goal: at least 1,500), the two empty native FMUs' step
  (goal: at most 1 us) and the pythonfmu pair in the Python loop and in the loop in C;
* for the native pair, the recording overhead and the one-off CSV write (each cost the median of
  per-repeat differences of runs made back to back, or "within this machine's noise" when some
  difference is not positive);
* reads of the native pair's variables by name (``execution.get``), through handles and through
  one group of the ten outputs;
* with ``--against DIR``, the native pair built into DIR (an older build, say) interleaved with
  the others, and the ratio of the two pairs' steps.

Not a timed test; with the venv active (``. .venv/bin/activate``):
``python benchmarks/bench_cosim.py [--fmu-dir build/fmus] [--repeats 5] [--against DIR]``.
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from empty_fmu import build_native_empty_fmu

from nacpg_cosim.components.build import build_all, fmu_folder
from nacpg_cosim.orchestration import stepper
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


FLOOR_SOURCE = Path(__file__).resolve().with_name("cosim_floor.c")
LOOPS = {"C": True, "Python": False}
"""The master's loops, by name: the ``native_loop`` argument of each."""


class FloorFmu(ctypes.Structure):
    """cosim_floor.c's ``fmu``."""

    _fields_ = [(name, ctypes.c_void_p) for name in ("instance", "do_step", "get", "set", "input_references",
                                                     "output_references")] + [
        ("input_count", ctypes.c_size_t), ("output_count", ctypes.c_size_t), ("inputs", ctypes.c_void_p),
        ("outputs", ctypes.c_void_p), ("sources", ctypes.c_void_p)]


def compile_floor(folder: Path) -> ctypes.CDLL:
    """cosim_floor.c, compiled with the master's loop's flags into ``folder``."""
    library = folder / "cosim_floor.so"
    subprocess.run(["cc", *stepper.FLAGS, "-o", str(library), str(FLOOR_SOURCE)], check=True)
    floor = ctypes.CDLL(str(library))
    floor.floor_run.restype = ctypes.c_int64
    floor.floor_run.argtypes = (ctypes.POINTER(FloorFmu), ctypes.c_int, ctypes.c_int64, ctypes.c_double,
                                *(ctypes.c_void_p,) * 2, ctypes.c_int, ctypes.c_void_p)
    return floor


def floor_run(floor: ctypes.CDLL, execution: Execution) -> tuple[float, np.ndarray]:
    """Seconds for a run of ``execution``'s FMUs (FMI 2.0, no decimation) from a reset to the stop
    time in the plain C loop, and the rows it recorded of the recorder's signals."""
    algorithm, steps = execution.algorithm, execution.system.steps
    fmus = (FloorFmu * len(algorithm.slots))()
    for place, slot in zip(fmus, algorithm.slots):
        place.instance, place.do_step, place.get, place.set = slot.instance.hot_functions()
        for prefix, port in (("input", slot.inputs), ("output", slot.outputs)):
            setattr(place, f"{prefix}_references", ctypes.addressof(port.value_references))
            setattr(place, f"{prefix}_count", port.size)
            setattr(place, f"{prefix}s", port.values.ctypes.data)
        place.sources = slot.sources.ctypes.data
    recorded = execution.recorder.buffers()[2]
    rows = np.empty((steps, len(recorded)))
    execution.reset()
    started = time.perf_counter()
    done = floor.floor_run(fmus, len(fmus), steps, execution.system.step_size, algorithm.signals.ctypes.data,
                           recorded.ctypes.data, len(recorded), rows.ctypes.data)
    elapsed = time.perf_counter() - started
    if done != steps:
        raise RuntimeError(f"the plain C loop stopped at step {done} of {steps}: an FMI call failed")
    return elapsed, rows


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
        floor = compile_floor(Path(scratch))
        texts = {label: PAPER.format(stop=STOP_TIME, nacpg=folder / "NACPG.fmu", fish=folder / "RoboticFish.fmu")
                 for label, folder in {**pairs, **({against: args.against} if against else {})}.items()}
        texts[EMPTY_NATIVE] = EMPTY.format(stop=STOP_TIME, empty=empty)
        texts[EMPTY_PYTHON] = EMPTY.format(stop=STOP_TIME, empty=empty.parent / "python" / empty.name)
        systems = {label: resolve(parse_scenario(text)) for label, text in texts.items()}
        executions = {(label, record, loop): Execution(system, record=record, native_loop=LOOPS[loop])
                      for label, system in systems.items() for record, loop in ((True, "C"), (False, "C"),
                                                                                 (True, "Python"))}
        for execution in executions.values():
            execution.initialize()
        samples: dict[tuple[str, bool, str], list[float]] = {key: [] for key in executions}
        floors: dict[str, list[float]] = {label: [] for label in (NATIVE, EMPTY_NATIVE)}
        for _ in range(args.repeats):  # interleaved: every system sees the same machine load
            for (label, record, loop), execution in executions.items():
                samples[(label, record, loop)] += timed_runs(execution, 1)
                if label in floors and record and loop == "C":  # its floor, right after it
                    floors[label].append(floor_run(floor, execution)[0])
        steps = next(iter(systems.values())).steps
        per_step = {key: statistics.median(values) / steps * 1e6 for key, values in samples.items()}
        floor_step = {label: statistics.median(values) / steps * 1e6 for label, values in floors.items()}
        print(f"{steps} steps of 10 ms ({STOP_TIME:g} s simulated), median of {args.repeats} runs")
        width = 2 + max(len(label) for label, _, _ in per_step)
        print(f"{'system':<{width}}{'loop':>7}{'recording':>10}{'us/step':>10}{'RTF':>9}")
        for (label, record, loop), micros in per_step.items():
            print(f"{label:<{width}}{loop:>7}{'on' if record else 'off':>10}{micros:>10.2f}{1e4 / micros:>9.0f}")
        for label, micros in floor_step.items():
            print(f"{label:<{width}}{'plain C':>7}{'on':>10}{micros:>10.2f}{1e4 / micros:>9.0f}")
        native, python = per_step[(NATIVE, True, "C")], per_step[(PYTHON, True, "C")]
        empty_native = per_step[(EMPTY_NATIVE, True, "C")]
        print(f"real-time factor {NATIVE}: {1e4 / native:.0f} (goal >= 1500)")
        print(f"{NATIVE} against the plain C loop over the same FMUs: {native / floor_step[NATIVE]:.2f} x "
              "(goal <= 1.2)")
        print(f"{EMPTY_NATIVE}: {empty_native:.2f} us/step (goal <= 1), "
              f"{empty_native / floor_step[EMPTY_NATIVE]:.2f} x the plain C loop")
        for label in (NATIVE, PYTHON, EMPTY_NATIVE, EMPTY_PYTHON):
            before, after = per_step[(label, True, "Python")], per_step[(label, True, "C")]
            print(f"{label}: the Python loop {before:.2f} us/step, the loop in C {after:.2f} us/step "
                  f"({before / after:.2f} x faster)")
        if against:
            print(f"{NATIVE} against {against}: {native / per_step[(against, True, 'C')]:.3f} x the step "
                  f"(recording off: {per_step[(NATIVE, False, 'C')] / per_step[(against, False, 'C')]:.3f} x)")
        print(f"native vs pythonfmu: {NATIVE} {python / native:.1f} x faster than {PYTHON}")
        timed_runs(executions[(NATIVE, True, "C")], 1)  # its floor reset it
        recorder = executions[(NATIVE, True, "C")].recorder
        started = time.perf_counter()
        write_csv(recorder, Path(scratch) / "timeseries.csv")
        written = time.perf_counter() - started
        recording = paired_cost(samples[(NATIVE, True, "C")], samples[(NATIVE, False, "C")], steps)
        print(f"recording ({NATIVE}, loop in C): {recording}, against a step of {native:.2f} us; CSV of "
              f"{len(recorder)} rows written once in {written * 1e3:.0f} ms")
        bench_reads(executions[(NATIVE, True, "C")])
        for execution in executions.values():
            execution.close()
        for system in systems.values():
            system.close()


if __name__ == "__main__":
    main()
    end_process(0)  # pythonfmu's FMUs can crash an exiting interpreter
