"""NA-CPG speed: the pure model over graph sizes, and NACPG.fmu against an empty FMU.

With the venv active (``. .venv/bin/activate``):

    python benchmarks/bench_nacpg.py [--quick]

Prints steps per second of the pure model (both schemes) for n = 4, 16, 64, 256 oscillators in
the chain and fully connected graphs, and the median set(4) + doStep + get(4) cycle of the
native NACPG.fmu and of the pythonfmu python/NACPG.fmu, each beside an empty FMU of its flavour
with the same 4 inputs and 4 outputs, all built and measured in the same run, blocks
interleaved. Goals: the pythonfmu FMU within 1.5 x its empty cycle at n = 4; the chain O(n).
Figures, not a timed test: machines here are shared and noisy.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from empty_fmu import build_native_empty_fmu
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from nacpg_cosim.components.build import build_all
from nacpg_cosim.nacpg import NACPG, NacpgSettings, chain, fully_connected


def model_rates(sizes: list[int], seconds: float) -> None:
    print("pure model, steps per second (per-oscillator cost in us)")
    print(f"{'n':>5} {'graph':>6} {'precise':>20} {'paper':>20}")
    for n in sizes:
        for name, graph in (("chain", chain(n, 2.0)), ("full", fully_connected(n, 2.0 / max(1, n - 1)))):
            cells = []
            for scheme in ("precise", "paper"):
                model = NACPG(graph, NacpgSettings(scheme=scheme), amplitude=0.3)
                steps, start = 0, time.perf_counter()
                while time.perf_counter() - start < seconds:
                    model.step(10)
                    steps += 10
                rate = steps / (time.perf_counter() - start)
                cells.append(f"{rate:10.0f} ({1e6 / rate / n:5.2f})")
            print(f"{n:>5} {name:>6} {cells[0]:>20} {cells[1]:>20}")


def open_fmu(path: Path, inputs: list[str], outputs: list[str]) -> tuple[FMU2Slave, list[int], list[int]]:
    description = read_model_description(str(path))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, [refs[name] for name in inputs], [refs[name] for name in outputs]


def cycle_block(slave: FMU2Slave, inputs: list[int], outputs: list[int], cycles: int, step: list[int]) -> float:
    """Median microseconds of set(4) + doStep + get(4) over one block."""
    values = [0.2, 0.25, 0.3, 0.35]
    samples = []
    for _ in range(cycles):
        start = time.perf_counter()
        slave.setReal(inputs, values)
        slave.doStep(step[0] * 0.01, 0.01)
        slave.getReal(outputs)
        samples.append(time.perf_counter() - start)
        step[0] += 1
    return statistics.median(samples) * 1e6


def fmu_cycles(blocks: int, cycles: int) -> None:
    with tempfile.TemporaryDirectory(prefix="bench_nacpg_") as scratch:
        scratch = Path(scratch)
        four = range(1, 5)
        empty_ports, nacpg_ports = ([f"u_{k}" for k in four], [f"y_{k}" for k in four]), (
            [f"A_{k}" for k in four], [f"theta_{k}" for k in four])
        build_native_empty_fmu(scratch, *empty_ports)
        build_all(scratch, ["NACPG", "python/NACPG"])
        fmus = {"empty native FMU": open_fmu(scratch / "Empty.fmu", *empty_ports),
                "NACPG.fmu (native)": open_fmu(scratch / "NACPG.fmu", *nacpg_ports),
                "empty pythonfmu FMU": open_fmu(scratch / "python" / "Empty.fmu", *empty_ports),
                "python/NACPG.fmu": open_fmu(scratch / "python" / "NACPG.fmu", *nacpg_ports)}
        steps = {label: [0] for label in fmus}
        times: dict[str, list[float]] = {label: [] for label in fmus}
        for _ in range(blocks):  # interleave, so drifting load hits all alike
            for label, fmu in fmus.items():
                times[label].append(cycle_block(*fmu, cycles, steps[label]))
        median = {label: statistics.median(values) for label, values in times.items()}
        print("\nset(4) + doStep + get(4) through fmpy, median of block medians")
        for label, micros in median.items():
            print(f"  {label:<22}{micros:7.1f} us   real-time factor at 10 ms {10_000 / micros:6.0f}")
        print(f"  native / its empty FMU     {median['NACPG.fmu (native)'] / median['empty native FMU']:5.2f}")
        print(f"  pythonfmu / its empty FMU  {median['python/NACPG.fmu'] / median['empty pythonfmu FMU']:5.2f}"
              "   (goal <= 1.5)")
        print(f"  native vs pythonfmu NACPG: {median['python/NACPG.fmu'] / median['NACPG.fmu (native)']:.1f} x faster")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="shorter measurements")
    args = parser.parse_args()
    model_rates([4, 16, 64, 256], 0.3 if args.quick else 1.0)
    fmu_cycles(blocks=5 if args.quick else 20, cycles=500 if args.quick else 2000)


if __name__ == "__main__":
    main()
