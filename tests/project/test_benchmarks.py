"""What the benchmarks subtract is what the code does: a floor that makes other calls than the
master printed a negative cost for the master's loop."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import parse_scenario
from nacpg_cosim.orchestration.system import resolve

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import bench_cosim  # noqa: E402

pytestmark = pytest.mark.integration


def test_bench_cosims_floor_makes_the_fmi_calls_the_master_makes(tmp_path):
    """bench_cosim prints the master's step against a plain C loop's over the same FMUs: that loop
    must make the master's calls, with its arguments, in its order (Jacobi), and record what the
    master records, so both record the same bits (a floor that made other calls than the master
    once printed a negative cost for the master's loop)."""
    system = resolve(parse_scenario(bench_cosim.PAPER.format(stop=0.2, nacpg="NACPG", fish="RoboticFish")),
                     BuiltinLocator())
    with Execution(system) as execution:
        execution.initialize()
        execution.run()
        recorded = execution.recorder.arrays()
        _, rows = bench_cosim.floor_run(bench_cosim.compile_floor(tmp_path), execution)
    system.close()
    assert rows.shape == (20, 10)
    for column, (component, variable) in enumerate(system.outputs):
        assert np.array_equal(rows[:, column], recorded[f"{component}.{variable.name}"][1:])
    assert np.ptp(rows[:, 4]) > 0.0  # the fish moved
