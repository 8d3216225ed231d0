"""What the benchmarks subtract is what the code does: a floor that makes other calls than the
master printed a negative cost for the master's loop."""

from __future__ import annotations

import collections
import sys
from pathlib import Path

import pytest

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import parse_scenario
from nacpg_cosim.orchestration.system import resolve

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import bench_cosim  # noqa: E402

pytestmark = pytest.mark.integration


def test_bench_cosims_floor_makes_the_fmi_calls_the_master_makes():
    """bench_cosim prints the master's loop, events and observers as a run's time less bare_calls':
    bare_calls must make every write, doStep and read of the run, and no other (it wrote the NACPG's
    empty inputs each step, 2,000 calls the master never makes, and the loop printed -8 us/step)."""
    system = resolve(parse_scenario(bench_cosim.PAPER.format(stop=0.2, nacpg="NACPG", fish="RoboticFish")),
                     BuiltinLocator())
    calls: collections.Counter = collections.Counter()
    with Execution(system, record=False) as execution:
        execution.initialize()
        for slot in execution.algorithm.slots:
            for method in ("write", "do_step", "read"):
                made = getattr(slot.instance, method)

                def counted(*args, made=made, key=(slot.instance.name, method)):
                    calls[key] += 1
                    return made(*args)
                setattr(slot.instance, method, counted)
        execution.reset()
        execution.run()
        by_the_master = dict(calls)
        calls.clear()
        bench_cosim.bare_calls(execution)
    system.close()
    assert dict(calls) == by_the_master
    assert by_the_master[("cpg", "do_step")] == 20
    assert ("cpg", "write") not in by_the_master
