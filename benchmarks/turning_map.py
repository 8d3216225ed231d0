"""The turning map: yaw rate, turning radius and speed along the path over the NA-CPG's offset b
and asymmetry h_a at the initial gait, and where the servo limits clamp.

Each point swims scenarios/fish-initial-gait.yaml (the paper's initial gait, that
scenarios/paper-initial-gait.yaml starts from, without its event) from rest for ``--stop-time``
seconds, with b or h_a set on all four joints or on the tail joints 3 and 4 only, the others 0.
The fish's summary plug-in measures the window after its first 5 s (``fish.metrics``: the
turning metrics of docs/turning.md). The points run on the engine (``--workers``), a chunk per
worker, each worker loading the FMUs once and resetting them between points, as a sweep does.

Beside each point: the share of the measured steps whose command the fish clamps
(``fish.servo.limit_command``: each joint to its angle limit, then their sum), the fastest
commanded joint speed (from 10 ms steps) against the servos' rate limit, and the share of the
commanded peak-to-peak angle the slowest-following joint reaches. It prints a table per study, then, per
study, the tightest turn without clamping, and writes docs/figures/turning-map.png. With the venv
active (``. .venv/bin/activate``):

    python benchmarks/turning_map.py [--workers 2] [--stop-time 25] [--figure PATH]
"""

from __future__ import annotations

import argparse
import math
import time
from functools import partial
from pathlib import Path

import numpy as np

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.servo import limit_command
from nacpg_cosim.fish.summary import SETTLE
from nacpg_cosim.orchestration.engine import Engine, worker_cache
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.orchestration.scenario_file import Scenario, load_scenario
from nacpg_cosim.orchestration.summaries import installed, plan_summaries, summarize
from nacpg_cosim.orchestration.system import resolve

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "fish-initial-gait.yaml"
FIGURE = ROOT / "docs" / "figures" / "turning-map.png"
JOINTS = (1, 2, 3, 4)
STUDIES = {"b, all joints": ("b", JOINTS), "b, tail joints 3-4": ("b", (3, 4)),
           "h_a, all joints": ("h_a", JOINTS), "h_a, tail joints 3-4": ("h_a", (3, 4))}
"""Each study: the parameter set, and the joints it is set on."""
VALUES = {"b": np.round(np.linspace(-1.0, 1.0, 21), 2), "h_a": np.round(np.linspace(-0.9, 0.9, 19), 2)}
"""Within the NA-CPG's declared ranges: b in [-1, 1], h_a strictly inside (-1, 1)."""
METRICS = ("yaw_rate", "path_curvature", "turning_radius", "path_speed", "mean_speed")
FISH = FishParameters()
"""The scenario sets none of the fish's parameters: its servo limits are these."""


def point_values(parameter: str, joints: tuple[int, ...], value: float) -> dict[str, float]:
    """Every b and h_a of the CPG (a reset keeps what a point does not set): ``value`` on ``joints``."""
    return {f"cpg.{name}_{k}": value if name == parameter and k in joints else 0.0
            for name in ("b", "h_a") for k in JOINTS}


def _ready(scenario: Scenario) -> tuple[Execution, list]:
    system, plans = plan_summaries(resolve(scenario, BuiltinLocator(build_missing=False)), installed())
    execution = Execution(system, owns_system=True)
    execution.initialize()
    return execution, plans


def swim_points(scenario: Scenario, points: list[dict[str, float]]) -> list[dict[str, float]]:
    """On a worker: each point swum from rest, its window's turning metrics and its clamping."""
    execution, plans = worker_cache(("turning-map", scenario), lambda: _ready(scenario))
    rows = []
    for values in points:
        execution.reset(values)
        execution.run()
        arrays = execution.recorder.arrays()
        window = summarize(execution.system, plans, arrays, [])["fish"][-1]
        rows.append({**{name: window[name] for name in METRICS}, **clamping(arrays)})
    return rows


def clamping(arrays: dict[str, np.ndarray]) -> dict[str, float]:
    """Over the steps after the settle time: the share of commands the fish clamps [1], the
    fastest commanded joint speed [rad/s], and the least share of a joint's commanded
    peak-to-peak angle that the joint reaches [1]."""
    after = arrays["time"] >= SETTLE - 1e-9
    commands = np.column_stack([arrays[f"cpg.theta_{k}"][after] for k in JOINTS])
    clamped = [limit_command(row.tolist(), FISH.servo_angle_limit, FISH.servo_summed_angle_limit)[1]
               for row in commands]
    joints = np.column_stack([arrays[f"fish.theta_{k}"][after] for k in JOINTS])
    speed = np.abs(np.diff(commands, axis=0)) / np.diff(arrays["time"][after])[:, None]
    return {"clamped": float(np.mean(clamped)), "command_speed": float(speed.max()),
            "followed": float(np.min(np.ptp(joints, axis=0) / np.ptp(commands, axis=0)))}


def measure(engine: Engine, scenario: Scenario, points: list[dict[str, float]]) -> list[dict[str, float]]:
    """:func:`swim_points` of every point, a chunk per worker, in the points' order."""
    edges = np.linspace(0, len(points), engine.workers + 1).astype(int)
    chunks = [points[start:end] for start, end in zip(edges[:-1], edges[1:])]
    by_chunk = dict(engine.map(partial(swim_points, scenario), chunks))
    return [row for index in range(len(chunks)) for row in by_chunk[index]]


def limited(row: dict[str, float]) -> bool:
    """Whether the servos clamp the point's command or are commanded beyond their rate limit."""
    return row["clamped"] > 0.0 or row["command_speed"] > FISH.servo_rate_limit


def print_study(name: str, values: np.ndarray, rows: list[dict[str, float]], straight: dict[str, float]) -> None:
    """The study's table, then its tightest turn among the points the servos do not clamp."""
    parameter = STUDIES[name][0]
    print(f"\n{name}: {parameter} on joints {', '.join(map(str, STUDIES[name][1]))}")
    print(f"{parameter:>6} {'yaw rate':>10} {'radius':>9} {'path speed':>11} {'kept':>6} {'clamped':>8} "
          f"{'cmd speed':>10} {'followed':>9}")
    print(f"{'':>6} {'deg/s':>10} {'m':>9} {'m/s':>11} {'%':>6} {'% steps':>8} {'rad/s':>10} {'%':>9}")
    for value, row in zip(values, rows):
        print(f"{value:6.2f} {math.degrees(row['yaw_rate']):10.2f} {row['turning_radius']:9.3g} "
              f"{row['path_speed']:11.3f} {100 * row['path_speed'] / straight['path_speed']:6.1f} "
              f"{100 * row['clamped']:8.1f} {row['command_speed']:10.2f} {100 * row['followed']:9.1f}")
    free = [(value, row) for value, row in zip(values, rows) if not limited(row) and value > 0]
    clamped = [value for value, row in zip(values, rows) if limited(row) and value > 0]
    value, row = max(free, key=lambda pair: abs(pair[1]["path_curvature"]))
    print(f"tightest turn within the servo limits: {parameter} = {value:g}, radius {row['turning_radius']:.2f} m, "
          f"{abs(math.degrees(row['yaw_rate'])):.1f} deg/s, path speed {row['path_speed']:.3f} m/s "
          f"({100 * (row['path_speed'] / straight['path_speed'] - 1):+.1f} %); limited from "
          + (f"{parameter} = {min(clamped):g}" if clamped else "nowhere in the range"))
    mirrored = [(v, r) for v, r in zip(values, rows) if v > 0 and -v in values]
    worst = max(abs(r["yaw_rate"] + rows[list(values).index(-v)]["yaw_rate"]) for v, r in mirrored)
    print(f"mirror: yaw rate at +{parameter} and -{parameter} add to {math.degrees(worst):.2g} deg/s at most")


def plot(studies: dict[str, tuple[np.ndarray, list[dict[str, float]]]], straight: dict[str, float], path: Path) -> None:
    """Yaw rate, turning radius and path speed over b (left) and h_a (right); points the servos
    limit crossed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(3, 2, figsize=(9, 8), sharex="col")
    for name, (values, rows) in studies.items():
        parameter, joints = STUDIES[name]
        column = 0 if parameter == "b" else 1
        style = "-" if joints == JOINTS else "--"
        clamped = np.array([limited(row) for row in rows])
        series = (np.degrees([row["yaw_rate"] for row in rows]), [row["turning_radius"] for row in rows],
                  [row["path_speed"] for row in rows])
        for axis, ys in zip(axes[:, column], series):
            ys = np.asarray(ys)
            axis.plot(values, ys, style, marker=".", label=name)
            axis.plot(values[clamped], ys[clamped], "x", color="red", markersize=7)
    for column, parameter in enumerate(("b (offset ratio)", "h_a (asymmetry)")):
        axes[0, column].set_ylabel("yaw rate [deg/s]")
        axes[1, column].set_ylabel("turning radius [m]")
        axes[1, column].set_yscale("log")
        axes[1, column].set_ylim(0.1, 100.0)
        axes[2, column].set_ylabel("path speed [m/s]")
        axes[2, column].axhline(straight["path_speed"], color="grey", linewidth=0.8)
        axes[2, column].set_xlabel(parameter)
        axes[0, column].legend(fontsize=8)
        for axis in axes[:, column]:
            axis.grid(True, alpha=0.3)
    figure.suptitle("Turning at the initial gait (red x: beyond the servos' angle or rate limits)")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--stop-time", type=float, default=25.0, help="of each swim [s]")
    parser.add_argument("--figure", type=Path, default=FIGURE)
    args = parser.parse_args()
    scenario = load_scenario(SCENARIO).with_overrides(stop_time=args.stop_time)  # it records cpg.theta_1..4
    points = [point_values(*STUDIES[name], value) for name in STUDIES for value in VALUES[STUDIES[name][0]]]
    started = time.perf_counter()
    with Engine(workers=args.workers) as engine:
        rows = measure(engine, scenario, [point_values("b", JOINTS, 0.0), *points])
    print(f"{len(rows)} swims of {args.stop_time:g} s on {args.workers} workers in "
          f"{time.perf_counter() - started:.1f} s; measured from {SETTLE:g} s on")
    straight, rows = rows[0], rows[1:]
    print(f"straight (b = h_a = 0): path speed {straight['path_speed']:.3f} m/s, yaw rate "
          f"{math.degrees(straight['yaw_rate']):.3f} deg/s, radius {straight['turning_radius']:.3g} m; servo "
          f"limits: {math.degrees(FISH.servo_angle_limit):g} deg a joint, "
          f"{math.degrees(FISH.servo_summed_angle_limit):g} deg summed, {FISH.servo_rate_limit:g} rad/s")
    studies = {}
    for name in STUDIES:
        values = VALUES[STUDIES[name][0]]
        studies[name], rows = (values, rows[:len(values)]), rows[len(values):]
        print_study(name, *studies[name], straight)
    plot(studies, straight, args.figure)
    print(f"\nwrote {args.figure}")
    end_process(0)


if __name__ == "__main__":
    main()
