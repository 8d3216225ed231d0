"""Benchmark of the heading-step scenario: three native FMUs in a closed loop, against the pair.

Prints, from one run of this script (the systems' runs interleaved, medians of the repeats), at
10 ms steps with the scenario's own outputs recorded:

* the real-time factor of ``scenarios/heading-step.yaml`` (NACPG + RoboticFish +
  HeadingController, native, 30 s; goal: at least 1,000);
* beside it, that of the same scenario without the controller (the NACPG -> fish pair, the same
  outputs but the controller's), and the controller's cost per step, the difference;
* the same for the pythonfmu flavours (``python/...``), the readable reference.

Not a timed test; with the venv active (``. .venv/bin/activate``):
``python benchmarks/bench_heading.py [--fmu-dir build/fmus] [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import yaml
from bench_cosim import timed_runs

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.orchestration.scenario_file import parse_scenario

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "heading-step.yaml"
GOAL = 1000.0


def variants(flavour: str) -> dict[str, str]:
    """The scenario's text in the ``flavour`` ("" native, "python/"), with and without the controller."""
    loop = yaml.safe_load(SCENARIO.read_text())
    for component in loop["components"].values():
        component["fmu"] = flavour + component["fmu"]
    pair = {**loop, "components": {name: c for name, c in loop["components"].items() if name != "controller"},
            "connections": [c for c in loop["connections"] if "controller" not in c],
            "outputs": [o for o in loop["outputs"] if not o.startswith("controller.")]}
    del pair["events"]  # they set the controller's command
    return {f"{flavour}3 FMUs": yaml.safe_dump(loop), f"{flavour}pair": yaml.safe_dump(pair)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    locate = BuiltinLocator(args.fmu_dir)
    texts = {**variants(""), **variants("python/")}
    executions = {label: Execution.from_scenario(parse_scenario(text), locate) for label, text in texts.items()}
    times = {label: [] for label in texts}
    for _ in range(args.repeats):  # interleaved: the machine's drift hits every system alike
        for label, execution in executions.items():
            times[label] += timed_runs(execution, 1)
    stop = next(iter(executions.values())).system.stop_time
    steps = next(iter(executions.values())).system.steps
    for flavour in ("", "python/"):
        loop, pair = (statistics.median(times[f"{flavour}{kind}"]) for kind in ("3 FMUs", "pair"))
        print(f"{flavour or 'native '}heading-step, {stop:g} s: {loop * 1e6 / steps:.1f} us/step, real-time factor "
              f"{stop / loop:,.0f}" + (f" (goal {GOAL:,.0f})" if not flavour else ""))
        print(f"  the pair without the controller: {pair * 1e6 / steps:.1f} us/step, real-time factor "
              f"{stop / pair:,.0f}; the controller costs {(loop - pair) * 1e6 / steps:.1f} us/step "
              f"({loop / pair:.2f} x the pair)")
    for execution in executions.values():
        execution.close()
    end_process(0)


if __name__ == "__main__":
    main()
