"""Benchmark RoboticFish.fmu against an empty pythonfmu FMU, and the C kernel against numpy.

Prints, for RoboticFish.fmu and for an empty pythonfmu FMU with the same four inputs and
eighteen outputs, both built and run in this process through fmpy:

* the median of doStep (10 ms) alone, and of the cycle setReal(4) + doStep + getReal(18);
* the ratio fish doStep / empty cycle (the issue's goal: at most 3, and at most 60 us);

then the kernel's first-call compile time (into a fresh folder) and the cost of one right-hand
side in the numpy reference and in the kernel. A benchmark, not a test:
``python benchmarks/bench_fish.py [--cycles N]``. FMUs are timed before this process imports
the fish package, so the FMU runs its own shipped copy.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from empty_fmu import build_empty_fmu
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestration.build import COMPONENTS, build_component

OUTPUTS = ("x", "y", "psi", "vx", "vy", "r", "u", "v", "theta_1", "theta_2", "theta_3", "theta_4",
           "tau_1", "tau_2", "tau_3", "tau_4", "power", "energy")


class Timed:
    """One FMU instance through fmpy with its input and output value references."""

    def __init__(self, fmu: Path, scratch: Path):
        description = read_model_description(fmu)
        refs = {v.name: v.valueReference for v in description.modelVariables}
        self.inputs = [refs[f"theta_cmd_{k}"] for k in range(1, 5)]
        self.outputs = [refs[name] for name in OUTPUTS]
        self.fmu = FMU2Slave(guid=description.guid, instanceName="bench",
                             modelIdentifier=description.coSimulation.modelIdentifier,
                             unzipDirectory=extract(fmu, unzipdir=scratch / fmu.stem))
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.step = 0
        self.do_step: list[float] = []
        self.cycle: list[float] = []

    def run(self, cycles: int) -> None:
        """``cycles`` set + step + get cycles of the paper's gait amplitude, timed."""
        clock = time.perf_counter
        for _ in range(cycles):
            t = self.step * 0.01
            commands = [0.17 * (1 - 2 * ((self.step // 50 + k) % 2)) for k in range(4)]
            start = clock()
            self.fmu.setReal(self.inputs, commands)
            before_step = clock()
            self.fmu.doStep(t, 0.01)
            after_step = clock()
            self.fmu.getReal(self.outputs)
            end = clock()
            self.do_step.append(after_step - before_step)
            self.cycle.append(end - start)
            self.step += 1

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def time_fmus(cycles: int, scratch: Path) -> None:
    empty_fmu = build_empty_fmu(scratch / "fmus", [f"theta_cmd_{k}" for k in range(1, 5)], list(OUTPUTS))
    fish_fmu = build_component(COMPONENTS["RoboticFish"], scratch / "fmus")
    fish, empty = Timed(fish_fmu, scratch), Timed(empty_fmu, scratch)
    for timed in (fish, empty):  # warm up, then forget
        timed.run(200)
        timed.do_step.clear()
        timed.cycle.clear()
    for _ in range(10):  # interleaved blocks: both see the same machine load
        fish.run(cycles // 10)
        empty.run(cycles // 10)
    us = 1e6
    fish_step, fish_cycle = statistics.median(fish.do_step) * us, statistics.median(fish.cycle) * us
    empty_step, empty_cycle = statistics.median(empty.do_step) * us, statistics.median(empty.cycle) * us
    print(f"RoboticFish.fmu  doStep median {fish_step:7.1f} us   set(4)+doStep+get(18) {fish_cycle:7.1f} us")
    print(f"empty pythonfmu  doStep median {empty_step:7.1f} us   set(4)+doStep+get(18) {empty_cycle:7.1f} us")
    print(f"fish doStep / empty cycle  {fish_step / empty_cycle:5.2f}   (goal <= 3, and <= 60 us)")
    print(f"fish cycle / empty cycle   {fish_cycle / empty_cycle:5.2f}")
    fish.close()
    empty.close()


def time_kernel(scratch: Path) -> None:
    import ctypes

    import numpy as np
    from fish import kernel, model
    from fish.bodies import STATE_SIZE, build_layout, initial_state
    from fish.parameters import FishParameters

    seconds = kernel.compile_kernel(scratch / "fresh" / kernel.library_name())
    print(f"kernel compile (cc {' '.join(kernel.FLAGS)}): {seconds:.3f} s")
    loaded = kernel.load_kernel()
    layout = build_layout(FishParameters())
    state = initial_state(FishParameters())
    state[3], state[6:10], state[10:14] = 0.3, [0.1, 0.2, -0.1, 0.3], [1.0, -0.5, 0.7, 2.0]
    command = np.array([0.2, 0.1, -0.2, 0.3])
    repeats = 300
    start = time.perf_counter()
    for _ in range(repeats):
        model.rhs(layout, state, command)
    reference = (time.perf_counter() - start) / repeats
    packed = layout.packed()
    buffers = [(ctypes.c_double * len(a))(*a) for a in (packed, state, command, np.zeros(STATE_SIZE))]
    addresses = [ctypes.addressof(b) for b in buffers]
    repeats = 20000
    start = time.perf_counter()
    for _ in range(repeats):
        loaded.library.fish_rhs(*addresses)
    through_ctypes = (time.perf_counter() - start) / repeats
    substeps = 4000
    output = (ctypes.c_double * len(model.OUTPUT_NAMES))()
    start = time.perf_counter()
    loaded.library.fish_advance(addresses[0], addresses[1], addresses[2], 1e-6, 1, substeps,
                                ctypes.addressof(output))
    in_c = (time.perf_counter() - start) / (4 * substeps)
    print(f"right-hand side: numpy reference {reference * 1e6:8.1f} us, kernel {in_c * 1e6:5.2f} us "
          f"in C ({through_ctypes * 1e6:.2f} us per call through ctypes); "
          f"{reference / in_c:,.0f}x")


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=5000, help="timed cycles per FMU")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_fish_") as scratch:
        time_fmus(args.cycles, Path(scratch))
        time_kernel(Path(scratch))


if __name__ == "__main__":
    main(sys.argv[1:])
    # pythonfmu 0.7.0's library destructor (finalizePythonInterpreter) reads C++ statics that
    # the exit handlers already freed (valgrind: invalid read), which can abort this process at
    # exit with "corrupted double-linked list". Everything is printed; skip the exit handlers.
    sys.stdout.flush()
    os._exit(0)
