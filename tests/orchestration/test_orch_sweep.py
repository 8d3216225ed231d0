"""`orchestrate sweep`: points equal to single runs, tables independent of the workers, a real
Dask cluster, a worker killed mid-sweep, a point that kills its worker, resuming, bad input,
constraints and the Pareto front."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from orch_fixtures import write_scenario

from nacpg_cosim.fish.summary import WINDOW_METRICS
from nacpg_cosim.orchestration import cli, stepper
from nacpg_cosim.orchestration.sweep import parse_constraint, parse_vary
from nacpg_cosim.orchestration.sweep.run import MAX_BATCH, MIN_BATCH, TASK_STEPS, batches, pareto_front
from nacpg_cosim.orchestration.sweep.space import Axis, CheckedConstraint, latin_hypercube, sample
from nacpg_cosim.orchestration.sweep.table import SweepTable
from nacpg_cosim.orchestration.units import Quantity

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
FISH = str(ROOT / "scenarios" / "fish-initial-gait.yaml")
DASK = Path(sys.executable).with_name("dask")
LHS = ["--lhs", "12", "--seed", "7", "--stop-time", "2", "--vary", "cpg.A_1=5..30 deg",
       "--vary", "cpg.A_4=10..40 deg", "--constraint", "cpg.A_1 <= cpg.A_4"]
"""A small sweep: 12 points of 2 s."""


def sweep(fmu_dir: Path, out: Path, *options: str) -> int:
    return cli.main(["sweep", FISH, "--fmu-dir", str(fmu_dir), "--out", str(out), *options])


def rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "sweep.csv").open(newline="") as table:
        return list(csv.DictReader(table))


def without_wall_time(folder: Path) -> str:
    """The table but for its last column, the wall time: what must not depend on the workers."""
    lines = (folder / "sweep.csv").read_text().splitlines()
    assert lines[0].endswith(",wall_time_s")
    return "\n".join(line.rsplit(",", 1)[0] for line in lines)


def test_a_point_gives_the_metrics_of_orchestrate_run_with_its_set(fmu_dir, tmp_path, capsys):
    assert sweep(fmu_dir, tmp_path / "sweep", "--stop-time", "3", "--workers", "1",
                 "--vary", "cpg.A_1=5..30deg:3", "--vary", "cpg.omega=0.8,1.2 Hz") == 0
    table = rows(tmp_path / "sweep")
    assert [r["index"] for r in table] == [str(i) for i in range(6)]
    assert {r["status"] for r in table} == {"completed"}
    point = table[3]
    sets = [f"--set=cpg.A_1={point['cpg.A_1']}", f"--set=cpg.omega={point['cpg.omega']}"]
    assert cli.main(["run", FISH, "--fmu-dir", str(fmu_dir), "--stop-time", "3",
                     "--results", str(tmp_path / "run"), *sets]) == 0
    window, = json.loads((tmp_path / "run" / "summary.json").read_text())["metrics"]["fish"]
    assert set(window) == {"from", "to", *WINDOW_METRICS}  # the table has a column for every metric
    assert {name: float(point[f"fish.{name}"]) for name in WINDOW_METRICS} == \
        {name: window[name] for name in WINDOW_METRICS}
    assert {"sweep.png", "pareto.png", "pareto.csv"} <= {p.name for p in (tmp_path / "sweep").iterdir()}
    assert "non-dominated" in capsys.readouterr().out


def test_the_same_seed_gives_the_same_table_with_one_and_two_workers_and_either_loop(fmu_dir, tmp_path,
                                                                                     monkeypatch):
    """One worker steps in the Python loop (the workers inherit the environment), two in C."""
    monkeypatch.setenv(stepper.PYTHON_LOOP, "1")
    assert sweep(fmu_dir, tmp_path / "one", *LHS, "--workers", "1") == 0
    monkeypatch.delenv(stepper.PYTHON_LOOP)
    assert sweep(fmu_dir, tmp_path / "two", *LHS, "--workers", "2") == 0
    assert without_wall_time(tmp_path / "one") == without_wall_time(tmp_path / "two")
    table = rows(tmp_path / "two")
    assert len(table) == 12 and all(float(r["cpg.A_1"]) <= float(r["cpg.A_4"]) for r in table)


@contextmanager
def dask_cluster(folder: Path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, started elsewhere than
    the test's working directory; yields the scheduler's address and the workers' processes."""
    from distributed import Client

    file = folder / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": folder}
    started = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                 "--scheduler-file", file], **quiet)]
    try:
        while not file.exists():
            time.sleep(0.05)
        workers = [subprocess.Popen([DASK, "worker", "--scheduler-file", file, "--host", "127.0.0.1",
                                     "--nthreads", "1", "--no-nanny", "--no-dashboard"], **quiet)
                   for _ in range(2)]
        started += workers
        with Client(scheduler_file=str(file)) as client:
            client.wait_for_workers(2, timeout=60)
            address = client.scheduler.address
        yield address, workers
    finally:
        for process in reversed(started):
            process.kill()
            process.wait()


def test_a_real_cluster_gives_the_table_of_the_local_one(fmu_dir, tmp_path):
    assert sweep(fmu_dir, tmp_path / "local", *LHS, "--workers", "2") == 0
    with dask_cluster(tmp_path) as (address, _):
        assert sweep(fmu_dir, tmp_path / "remote", *LHS, "--scheduler", address) == 0
    assert without_wall_time(tmp_path / "local") == without_wall_time(tmp_path / "remote")


def test_a_worker_killed_mid_sweep_leaves_every_point_exactly_once(fmu_dir, tmp_path, monkeypatch):
    append = SweepTable.append
    with dask_cluster(tmp_path) as (address, workers):
        def kill_a_worker_first(table, batch):
            if workers[0].poll() is None:
                os.kill(workers[0].pid, signal.SIGKILL)
                workers[0].wait()
            append(table, batch)

        monkeypatch.setattr(SweepTable, "append", kill_a_worker_first)
        assert sweep(fmu_dir, tmp_path / "sweep", "--scheduler", address, "--stop-time", "4",
                     "--random", "64", "--vary", "cpg.A_1=5..30 deg") == 0
    assert workers[0].returncode == -signal.SIGKILL
    table = rows(tmp_path / "sweep")
    assert [int(r["index"]) for r in table] == list(range(64))
    assert {r["status"] for r in table} == {"completed"}


def test_a_point_that_kills_its_worker_is_a_failed_row_and_the_others_complete(fixture_fmus, tmp_path):
    import dask

    scenario = write_scenario(tmp_path, """\
        stop_time: 0.5
        step_size: 0.1
        components:
          src: {fmu: $OrchSine}
          brittle: {fmu: $OrchFail}
        connections: [src.y -> brittle.u]
        """, fixture_fmus)
    crash_at = ["9"] * 16  # 16 points on one worker: batches of 8, 4 and 4, so the poison shares one
    crash_at[5] = "0.2"
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):  # two deaths a task, not four
        assert cli.main(["sweep", str(scenario), "--out", str(tmp_path / "sweep"), "--workers", "1",
                         "--vary", f"brittle.crash_at={','.join(crash_at)}"]) == 0
    table = rows(tmp_path / "sweep")
    assert [int(r["index"]) for r in table] == list(range(16))
    assert [r["status"] for r in table] == ["completed"] * 5 + ["failed"] + ["completed"] * 10
    assert "its worker process died on every attempt" in table[5]["message"]
    assert table[5]["end_time"] == table[5]["wall_time_s"] == ""
    assert {float(r["end_time"]) for i, r in enumerate(table) if i != 5} == {0.5}


def test_an_interrupted_sweep_is_completed_by_running_only_the_missing_points(
        fmu_dir, tmp_path, monkeypatch, capsys):
    append, written = SweepTable.append, []

    def stop_after_two_batches(table, batch):
        if len(written) == 2:
            raise KeyboardInterrupt
        written.append(len(batch))
        append(table, batch)

    options = ["--grid", "--stop-time", "2", "--workers", "2", "--vary", "cpg.A_1=5..30 deg:8",
               "--vary", "cpg.A_2=10..20 deg:5"]
    monkeypatch.setattr(SweepTable, "append", stop_after_two_batches)
    assert sweep(fmu_dir, tmp_path / "sweep", *options) == cli.EXIT_INTERRUPTED
    done = len(rows(tmp_path / "sweep"))
    assert done == sum(written) and 0 < done < 40
    with (tmp_path / "sweep" / "sweep.csv").open("a") as table:
        table.write("39,0.5,0.3,compl")  # a row cut by a kill: dropped, and its point run again
    monkeypatch.setattr(SweepTable, "append", append)
    capsys.readouterr()
    assert sweep(fmu_dir, tmp_path / "sweep", *options) == 0
    assert f"(40 points ({40 - done} run now, {done} done before; 0 failed)" in f"({capsys.readouterr().out}"
    assert sweep(fmu_dir, tmp_path / "whole", *options) == 0
    assert without_wall_time(tmp_path / "sweep") == without_wall_time(tmp_path / "whole")


def test_bad_input_is_reported_at_once_with_status_2_and_nothing_written(fmu_dir, tmp_path, capsys):
    out = tmp_path / "sweep"
    assert sweep(fmu_dir, out, "--vary", "cpg.A_9=1..2:3", "--vary", "cpg.A_1=60..5 deg:4",
                 "--vary", "cpg.omega=1..2 deg:3", "--vary", "cpg.A_2=1..2 parsecs",
                 "--constraint", "cpg.A_1 <= cpg.Z_2", "--constraint", "cpg.A_1 < 1 + 2") == 2
    err = capsys.readouterr().err
    for expected in ("6 problems", "has no variable 'A_9'", "the range is empty", "does not fit the variable's unit",
                     "unknown unit 'parsecs'", "has no variable 'Z_2'", "cpg.A_1 < 1 + 2: unknown unit '+ 2'"):
        assert expected in err
    assert not out.exists()
    assert sweep(fmu_dir, out, "--stop-time", "2") == 2
    assert "nothing is varied" in capsys.readouterr().err
    assert sweep(fmu_dir, out, "--vary", "cpg.A_1=5..10 deg:3", "--constraint", "cpg.A_1 >= 20 deg") == 2
    assert "no grid point satisfies the constraints" in capsys.readouterr().err
    assert not out.exists()


def test_another_sweep_into_the_same_folder_is_refused(fmu_dir, tmp_path, capsys):
    options = ["--stop-time", "2", "--workers", "1", "--vary", "cpg.A_1=5..30 deg:2"]
    assert sweep(fmu_dir, tmp_path / "sweep", *options) == 0
    before = (tmp_path / "sweep" / "sweep.csv").read_text()
    assert sweep(fmu_dir, tmp_path / "sweep", *options[:-1], "cpg.A_1=5..30 deg:3") == 2
    assert "holds another sweep (sweep.json: points, vary differ)" in capsys.readouterr().err
    assert (tmp_path / "sweep" / "sweep.csv").read_text() == before


def test_grid_points_that_violate_a_constraint_are_left_out_in_order():
    axes = [Axis("cpg.A_1", "rad", 1.0, 3.0, (1.0, 2.0, 3.0)), Axis("cpg.A_2", "rad", 1.0, 3.0, (1.0, 2.0, 3.0))]
    points = sample(axes, "grid", None, 0, [CheckedConstraint((0, 1), ("<=",))])
    assert points.tolist() == [[1, 1], [1, 2], [1, 3], [2, 2], [2, 3], [3, 3]]


def test_a_vary_reads_ranges_counts_lists_and_units():
    vary = parse_vary("cpg.A_1=5..60deg:12")
    assert (vary.values, vary.is_range, vary.count) == ((Quantity(5, "deg"), Quantity(60, "deg")), True, 12)
    assert parse_vary("cpg.omega = 1 Hz..2 rad/s").values == (Quantity(1, "Hz"), Quantity(2, "rad/s"))
    assert parse_vary("cpg.omega=1,2,3 Hz").values == tuple(Quantity(v, "Hz") for v in (1, 2, 3))
    for bad in ("cpg.A_1", "cpg.A_1=1..2..3", "cpg.A_1=1,2:3", "A_1=1..2"):
        with pytest.raises(ValueError):
            parse_vary(bad)


NAMES = ["cpg.A_1", "cpg.A_2", "fish.L_body"]
operands = st.one_of(st.sampled_from(NAMES),
                     st.tuples(st.floats(-1e3, 1e3, allow_nan=False), st.sampled_from(["", " deg", "rad"])))


@given(st.lists(operands, min_size=2, max_size=5), st.lists(st.sampled_from(["<", "<=", ">", ">="]),
                                                            min_size=4, max_size=4), st.sampled_from(["", " ", "  "]))
def test_a_constraint_is_read_as_its_chain_of_comparisons(chain, operators, space):
    text = "".join(f"{space}{op}{space}" * (k > 0) + (o if isinstance(o, str) else f"{o[0]!r}{o[1]}")
                   for k, (o, op) in enumerate(zip(chain, ["", *operators])))
    constraint = parse_constraint(text)
    assert constraint.operators == tuple(operators[:len(chain) - 1])
    assert [str(o) if not isinstance(o, Quantity) else (o.magnitude, o.unit) for o in constraint.operands] == \
        [o if isinstance(o, str) else (o[0], o[1].strip() or None) for o in chain]


@given(st.integers(1, 40), st.integers(1, 4), st.integers(0, 2**32 - 1), st.booleans(), st.data())
def test_samples_lie_in_their_ranges_and_satisfy_the_constraints(count, dimensions, seed, lhs, data):
    lows = data.draw(st.lists(st.floats(-10, 10), min_size=dimensions, max_size=dimensions))
    widths = data.draw(st.lists(st.floats(0.1, 10), min_size=dimensions, max_size=dimensions))
    axes = [Axis(f"c.x{k}", None, low, low + width) for k, (low, width) in enumerate(zip(lows, widths))]
    constraints = [CheckedConstraint((0, float(lows[0] + widths[0] / 2)), ("<=",))]
    points = sample(axes, "lhs" if lhs else "random", count, seed, constraints)
    assert points.shape == (count, dimensions)
    assert all(((points[:, k] >= a.low) & (points[:, k] < a.high)).all() for k, a in enumerate(axes))
    assert constraints[0].satisfied(points).all()
    again = sample(axes, "lhs" if lhs else "random", count, seed, constraints)
    assert np.array_equal(points, again)


@given(st.integers(1, 50), st.integers(1, 5), st.integers(0, 1000))
def test_a_latin_hypercube_has_one_point_in_each_stratum_of_every_axis(count, dimensions, seed):
    points = latin_hypercube(np.random.default_rng(seed), count, dimensions)
    for k in range(dimensions):
        assert sorted(np.floor(points[:, k] * count).astype(int)) == list(range(count))


@given(st.integers(0, 5000), st.integers(1, 64))
def test_tasks_take_every_point_once_in_order_and_shrink_to_the_end(points, workers):
    tasks = batches(range(points), workers)
    sizes = [len(task) for task in tasks]
    assert [i for task in tasks for i in task] == list(range(points))
    assert all(MIN_BATCH <= size <= MAX_BATCH for size in sizes[:-1]) and all(0 < size <= MAX_BATCH for size in sizes)
    assert sizes == sorted(sizes, reverse=True)
    assert all(size <= MIN_BATCH for size in sizes[-workers:])  # a worker's last task is short
    assert len(tasks) <= points / MAX_BATCH + 2 * workers * (np.log(MAX_BATCH / MIN_BATCH) + 1) + 1


@given(st.integers(1, 2000), st.integers(1, 8), st.integers(1, 10**7))
def test_a_task_holds_at_most_its_share_of_steps_and_one_point_at_least(points, workers, point_steps):
    tasks = batches(range(points), workers, point_steps)
    assert [i for task in tasks for i in task] == list(range(points))
    assert all(len(task) * point_steps <= TASK_STEPS or len(task) == 1 for task in tasks)
    if point_steps <= TASK_STEPS // MAX_BATCH:  # short points: as many as without the bound
        assert tasks == batches(range(points), workers)


@given(st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6)), min_size=1, max_size=40))
def test_the_pareto_front_is_the_points_no_other_dominates(pairs):
    speed, swing = (np.array(column, dtype=float) for column in zip(*pairs))
    expected = [not any(speed[j] >= speed[i] and swing[j] <= swing[i] and (speed[j], swing[j]) != (speed[i], swing[i])
                        for j in range(len(pairs))) for i in range(len(pairs))]
    assert pareto_front(speed, swing).tolist() == expected
    assert not pareto_front(np.array([np.nan, 1.0]), np.array([0.0, 1.0]))[0]


def test_a_failing_point_is_a_failed_row_and_the_sweep_goes_on(fmu_dir, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    assert sweep(fmu_dir, tmp_path / "sweep", "--stop-time", "2", "--workers", "1",
                 "--vary", "cpg.h_a_1=0.5,1,0.5") == 0  # NACPG refuses h_a_1 = 1, inside its declared range
    first, failed, again = rows(tmp_path / "sweep")
    assert (first["status"], failed["status"], again["status"]) == ("completed", "failed", "completed")
    assert "refused the start value cpg.h_a_1 = 1" in failed["message"] and failed["fish.mean_speed"] == ""
    metrics = [f"fish.{name}" for name in WINDOW_METRICS]
    assert [first[m] for m in metrics] == [again[m] for m in metrics]  # after the failure, FMUs loaded again
    bar = capsys.readouterr().err  # a terminal gets a progress bar
    assert "3/3" in bar and "point/s" in bar
