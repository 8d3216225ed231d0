"""Benchmark ``orchestrate sweep``: throughput on 1 and 2 workers, the per-point overhead, and what
a study of a million gaits takes.

The sweep is the paper's tuning problem: a Latin hypercube over the seven CPG parameters (A_1..A_4
in 5..30 deg, non-decreasing from head to tail; dphi_1..dphi_3 in 0..60 deg) of
scenarios/fish-initial-gait.yaml, each point a co-simulation of ``--stop-time`` seconds (10) with
the fish's metrics. In one run it prints:

* in this process, per point of the same system a worker runs: the co-simulation itself
  (``Execution.run``), the reset, and the metrics computed from the recorded arrays;
* the sweep's wall time on a local cluster of 1 and of 2 workers (after a warm-up sweep that loads
  the FMUs in every worker), its throughput and the speed-up (goal: at least 1.8 on 2 cores);
* the per-point overhead: the reset, and the worker time per point (wall time x workers /
  points) less the point's time on its worker (its mean wall_time_s in the table: reset, run,
  metrics), that is scheduling, results back to the client and into sweep.csv, workers idle at
  the end; as a fraction of the co-simulation in the workers (wall_time_s less the reset and
  the metrics), goal at most 5 %, and the same with the metrics counted as overhead too. The
  co-simulation itself is slower in a worker process than in this one (by 8 to 14 % in our
  runs, with run-to-run noise of a few %): that is printed, not counted as overhead;
* the gaits per core-hour that follow, and the hours of a 1,000,000-point study on this machine
  and on 50 like it.

With the venv active (``. .venv/bin/activate``): ``python benchmarks/bench_sweep.py [--points N] [--stop-time T]``
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from pathlib import Path

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.orchestration.summaries import installed, plan_summaries, summarize
from nacpg_cosim.orchestration.sweep import define_sweep, parse_constraint, parse_vary, run_sweep
from nacpg_cosim.orchestration.sweep.run import MAX_BATCH, read_table
from nacpg_cosim.orchestration.sweep.table import TABLE
from nacpg_cosim.orchestration.system import resolve
from nacpg_cosim.orchestration.values import Assignment

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "fish-initial-gait.yaml"
VARY = [*(f"cpg.A_{k}=5..30 deg" for k in range(1, 5)), *(f"cpg.dphi_{k}=0..60 deg" for k in range(1, 4))]
CONSTRAINT = "cpg.A_1 <= cpg.A_2 <= cpg.A_3 <= cpg.A_4"
STUDY = 1_000_000
MACHINES = 50


def lhs_sweep(system, count: int, seed: int):
    return define_sweep(system, BuiltinLocator(build_missing=False), [parse_vary(v) for v in VARY], "lhs",
                        count, seed, [parse_constraint(CONSTRAINT)], plugins=installed())


def in_process(system, sweep, points: int) -> dict[str, float]:
    """Mean seconds of a point's parts, run here as a worker runs them."""
    system, plans = plan_summaries(dataclasses.replace(system, outputs=()), installed())
    parts: dict[str, list[float]] = {"reset": [], "run": [], "metrics": []}
    varied = [system.variable(name) for name in sweep.job.names]
    with Execution(system) as execution:
        execution.initialize()
        for values in sweep.points[:points].tolist():
            started = time.perf_counter()
            execution.restart([Assignment(c, v, value) for (c, v), value in zip(varied, values)])
            reset = time.perf_counter()
            execution.run()
            ran = time.perf_counter()
            summarize(execution.system, plans, execution.recorder.arrays(), [])
            parts["reset"].append(reset - started)
            parts["run"].append(ran - reset)
            parts["metrics"].append(time.perf_counter() - ran)
    return {name: statistics.mean(times) for name, times in parts.items()}


def timed_sweep(system, workers: int, points: int, folder: Path) -> tuple[float, float]:
    """Wall seconds of a sweep of ``points`` on a local cluster of ``workers``, once they are warm,
    and the mean seconds of a point on its worker (its wall_time_s: reset, run, metrics)."""
    with Engine(workers=workers) as engine:
        run_sweep(lhs_sweep(system, 4 * workers, 1), folder / f"warm-{workers}", engine)
        started = time.perf_counter()
        report = run_sweep(lhs_sweep(system, points, 0), folder / f"sweep-{workers}", engine)
        wall = time.perf_counter() - started
    assert report.ran == points and report.failed == 0, report
    return wall, statistics.mean(float(row["wall_time_s"]) for row in read_table(folder / f"sweep-{workers}" / TABLE))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1000, help="points of each timed sweep")
    parser.add_argument("--stop-time", type=float, default=10.0, help="of each co-simulation [s]")
    args = parser.parse_args()
    system = resolve(load_scenario(SCENARIO).with_overrides(stop_time=args.stop_time), BuiltinLocator())
    part = in_process(system, lhs_sweep(system, args.points, 0), min(args.points, 200))
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} before; {args.points} points of "
          f"{args.stop_time:g} s, LHS over 7 CPG parameters "
          f"with {CONSTRAINT}")
    print(f"in process, per point (mean): co-simulation {1e3 * part['run']:.2f} ms, reset "
          f"{1e3 * part['reset']:.3f} ms, metrics {1e3 * part['metrics']:.3f} ms")
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as scratch:
        timed = {workers: timed_sweep(system, workers, args.points, Path(scratch)) for workers in (1, 2)}
    walls = {workers: wall for workers, (wall, _) in timed.items()}
    for workers, wall in walls.items():
        print(f"{workers} worker{'s' if workers > 1 else ''}: {wall:.2f} s, {args.points / wall:.1f} points/s")
    print(f"speed-up on 2 workers: {walls[1] / walls[2]:.2f}x (goal: at least 1.8x); load average "
          f"{os.getloadavg()[0]:.2f} after (other processes on these cores slow the 2-worker sweep)")
    for workers, (wall, point) in timed.items():
        per_point = wall * workers / args.points
        cosim = point - part["reset"] - part["metrics"]
        scheduling = per_point - point
        overhead = scheduling + part["reset"]
        print(f"{workers} worker{'s' if workers > 1 else ''}: {1e3 * per_point:.2f} ms of worker time per point, "
              f"{1e3 * point:.2f} ms in the point (co-simulation {1e3 * cosim:.2f} ms, "
              f"{100 * (cosim / part['run'] - 1):+.1f} % against this process); overhead "
              f"{1e3 * overhead:.3f} ms = {100 * overhead / cosim:.1f} % of the co-simulation (goal: at most 5 %): "
              f"reset {100 * part['reset'] / cosim:.1f} %, scheduling, results and idle workers at the end "
              f"{100 * scheduling / cosim:.1f} %; with the metrics {100 * (overhead + part['metrics']) / cosim:.1f} %")
    per_core_hour = 3600 * args.points / (walls[2] * 2)
    machine = args.points / walls[2]
    print(f"gaits per core-hour: {per_core_hour:,.0f}")
    print(f"a {STUDY:,}-point study: {STUDY / machine / 3600:.2f} h on this machine (2 workers), "
          f"{STUDY / (machine * MACHINES) / 60:.1f} min on {MACHINES} like it (linear scaling: "
          f"{MACHINES * machine / MAX_BATCH:.0f} tasks/s for the scheduler)")
    end_process(0)


if __name__ == "__main__":
    main()
