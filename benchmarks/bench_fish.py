"""Benchmark RoboticFish.fmu in both flavours against empty FMUs and its kernel's arithmetic, and
the C kernel against numpy.

Prints, for the native RoboticFish.fmu, its pythonfmu flavour python/RoboticFish.fmu, and an
empty FMU of each flavour (benchmarks/empty_fmu.py) with the same four inputs and eighteen
outputs, all built and run in this process through fmpy, blocks of the four interleaved:

* the median of doStep (10 ms) alone, and of the cycle setReal(4) + doStep + getReal(18);
* for each flavour, the ratios fish doStep / empty cycle (the project's goal: at most 3, and at
  most 60 us) and fish cycle / empty cycle; the native speed-up over pythonfmu;

then the native doStep against its floor, the kernel's arithmetic for one 10 ms step
(fish_advance of 4 RK4 sub-steps of 2.5 ms, components/fish_fmu/fish/kernel.c), both timed in C
without Python by benchmarks/kernel_floor.c, compiled here (cc with the project's PORTABLE_FLAGS, as the
FMU): the median ns of each call and the ratio doStep / floor (goal: close to 1); then the
kernel's first-call compile time (into a fresh folder) and the cost of one right-hand side in the
numpy reference and in the kernel. A benchmark, not a test; with the venv active
(``. .venv/bin/activate``): ``python benchmarks/bench_fish.py [--cycles N] [--floor-calls N]``.
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from empty_fmu import build_native_empty_fmu
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from nacpg_cosim.components.build import COMPONENTS, COMPONENTS_DIR, build_component
from nacpg_cosim.components.native_build import find_compiler, fmi_include_dir, platform_folder, shared_library_suffix
from nacpg_cosim.fish import kernel, model
from nacpg_cosim.fish.bodies import STATE_SIZE, build_layout, initial_state
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.orchestration.pythonfmu_exit import end_process

OUTPUTS = ("x", "y", "psi", "vx", "vy", "r", "u", "v", "theta_1", "theta_2", "theta_3", "theta_4",
           "tau_1", "tau_2", "tau_3", "tau_4", "power", "energy")
KERNEL_DIR = COMPONENTS_DIR / "fish_fmu" / "fish"
KERNEL_FLOOR = Path(__file__).resolve().parent / "kernel_floor.c"


class Timed:
    """One FMU instance through fmpy with its input and output value references."""

    def __init__(self, fmu: Path, unzip_dir: Path):
        self.description = read_model_description(fmu)
        refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.inputs = [refs[f"theta_cmd_{k}"] for k in range(1, 5)]
        self.outputs = [refs[name] for name in OUTPUTS]
        self.folder = Path(extract(fmu, unzipdir=unzip_dir))
        self.fmu = FMU2Slave(guid=self.description.guid, instanceName="bench",
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             unzipDirectory=self.folder)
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


def time_fmus(cycles: int, scratch: Path) -> Timed:
    """Print the four FMUs' figures; return the native fish (closed), whose binary the floor runs."""
    empty = build_native_empty_fmu(scratch / "empty", [f"theta_cmd_{k}" for k in range(1, 5)], list(OUTPUTS))
    fish = build_component(COMPONENTS["RoboticFish"], scratch / "fmus")  # its python twin too
    fmus = {"RoboticFish.fmu (native)": fish, "python/RoboticFish.fmu": fish.parent / "python" / fish.name,
            "empty native": empty, "empty pythonfmu": empty.parent / "python" / empty.name}
    timed = {label: Timed(path, scratch / "extracted" / str(n)) for n, (label, path) in enumerate(fmus.items())}
    for one in timed.values():  # warm up, then forget
        one.run(200)
        one.do_step.clear()
        one.cycle.clear()
    for _ in range(10):  # interleaved blocks: all see the same machine load
        for one in timed.values():
            one.run(cycles // 10)
    us = 1e6
    step = {label: statistics.median(one.do_step) * us for label, one in timed.items()}
    cycle = {label: statistics.median(one.cycle) * us for label, one in timed.items()}
    for label in timed:
        print(f"{label:<26} doStep median {step[label]:7.2f} us   set(4)+doStep+get(18) {cycle[label]:7.2f} us")
    for flavour, fish_label, empty_label in (("native", "RoboticFish.fmu (native)", "empty native"),
                                             ("pythonfmu", "python/RoboticFish.fmu", "empty pythonfmu")):
        print(f"{flavour:<9} fish doStep / empty cycle  {step[fish_label] / cycle[empty_label]:5.2f}   "
              f"(goal <= 3, and <= 60 us)")
        print(f"{flavour:<9} fish cycle / empty cycle   {cycle[fish_label] / cycle[empty_label]:5.2f}")
    native, python = "RoboticFish.fmu (native)", "python/RoboticFish.fmu"
    print(f"native vs pythonfmu fish: doStep {step[python] / step[native]:.1f} x faster, cycle "
          f"{cycle[python] / cycle[native]:.1f} x faster")
    for one in timed.values():
        one.close()
    return timed[native]


def time_floor(fish: Timed, calls: int, scratch: Path) -> None:
    """The native doStep and the kernel's fish_advance for one 10 ms step, both timed in C."""
    packed = scratch / "packed.txt"
    packed.write_text("".join(f"{float(value)!r}\n" for value in build_layout(FishParameters()).packed()))
    driver = scratch / "kernel_floor"
    subprocess.run([find_compiler(), *kernel.PORTABLE_FLAGS, f"-I{fmi_include_dir()}", f"-I{KERNEL_DIR}",
                    "-o", str(driver), str(KERNEL_FLOOR), str(KERNEL_DIR / "kernel.c"), "-ldl", "-lm"], check=True)
    identifier = fish.description.coSimulation.modelIdentifier
    library = fish.folder / "binaries" / platform_folder() / f"{identifier}{shared_library_suffix()}"
    x = next(v.valueReference for v in fish.description.modelVariables if v.name == "x")
    result = subprocess.run([str(driver), str(library), fish.description.guid, (fish.folder / "resources").as_uri(),
                             *map(str, fish.inputs), str(x), str(packed), str(calls)],
                            capture_output=True, text=True, check=True)
    measured = dict(line.split(" ", 1) for line in result.stdout.splitlines())
    do_step, floor = float(measured["fmi2DoStep"]), float(measured["fish_advance"])
    fmu_x, kernel_x = measured["final_x"].split()
    print(f"native doStep in C (fmi2SetReal(4) untimed, then fmi2DoStep(t, 0.01)), {calls} calls: "
          f"median {do_step:7.0f} ns")
    print(f"its floor, fish_advance(p, state, cmd, 0.0025, 1, 4, out), {calls} calls: median {floor:7.0f} ns")
    print(f"native doStep / kernel floor  {do_step / floor:5.3f}   (goal: close to 1); both end at x = "
          f"{fmu_x} m" + ("" if fmu_x == kernel_x else f" and {kernel_x} m: NOT the same arithmetic"))


def time_kernel(scratch: Path) -> None:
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
    parser.add_argument("--floor-calls", type=int, default=20000,
                        help="timed calls of the native doStep and of its kernel floor, in C")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_fish_") as scratch:
        native_fish = time_fmus(args.cycles, Path(scratch))
        time_floor(native_fish, args.floor_calls, Path(scratch))
        time_kernel(Path(scratch))


if __name__ == "__main__":
    main(sys.argv[1:])
    end_process(0)  # pythonfmu's FMUs can crash an exiting interpreter
