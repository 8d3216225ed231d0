"""The orchestrator and libcosim's own master give the same trajectories (to 1e-9)."""

import textwrap
from pathlib import Path

import numpy as np
import pytest

from orch_fixtures import fixture_fmus, write_scenario  # noqa: F401  (pytest fixture)
from orch_libcosim import run_ssp_with_libcosim, run_with_libcosim
from orchestration.build import DEFAULT_OUT
from orchestration.config import load_scenario
from orchestration.execution import Execution
from orchestration.ssp import export_ssp
from orchestration.system import resolve

pytestmark = pytest.mark.integration

SCENARIOS = Path(__file__).parents[1] / "scenarios"
TOLERANCE = 1e-9


def largest_difference(system) -> float:
    with Execution(system) as execution:
        execution.initialize()
        execution.run()
        ours = execution.recorder.arrays()
    theirs = run_with_libcosim(system)
    return max(float(np.max(np.abs(ours[name][1:] - theirs[name]))) for name in theirs)


def test_libcosim_agrees_on_the_test_fmus_with_an_event(tmp_path, fixture_fmus):
    text = textwrap.dedent("""\
        stop_time: 2.0
        components:
          src: {fmu: $OrchSine, start: {amplitude: 2, omega: 1.5 Hz}}
          g: {fmu: $OrchGain, start: {k: 3}}
        connections: [src.y -> g.u]
        events:
          - {at: 0.73, set: {g.k: -1.5}}
        """)
    system = resolve(load_scenario(write_scenario(tmp_path, text, fixture_fmus)))
    try:
        assert largest_difference(system) <= TOLERANCE
    finally:
        system.close()


def test_libcosim_agrees_on_a_decimated_fmu_through_the_ssp_package(tmp_path, fixture_fmus):
    text = textwrap.dedent("""\
        stop_time: 1.0
        components:
          src: {fmu: $OrchSine, start: {amplitude: 2, omega: 1 Hz}}
          g: {fmu: $OrchGain, start: {k: 3}, decimation: 3}
        connections: [src.y -> g.u]
        """)
    system = resolve(load_scenario(write_scenario(tmp_path, text, fixture_fmus)))
    try:
        with Execution(system) as execution:
            execution.initialize()
            execution.run()
            ours = execution.recorder.arrays()
        assert export_ssp(system, tmp_path / "decimated.ssp") == []
        theirs = run_ssp_with_libcosim(tmp_path / "decimated.ssp", system)
    finally:
        system.close()
    for name, values in theirs.items():
        np.testing.assert_allclose(ours[name][1:], values, rtol=0, atol=TOLERANCE)
    assert not np.any(ours["g.y"][:6]) and ours["g.y"][6] == 3 * ours["src.y"][3]


def test_libcosim_agrees_on_the_paper_initial_gait():
    missing = [name for name in ("NACPG", "RoboticFish")
               if not (DEFAULT_OUT / f"{name}.fmu").exists()]
    if missing:
        pytest.skip(f"{', '.join(missing)}.fmu not built in {DEFAULT_OUT} (orchestrate build)")
    system = resolve(load_scenario(SCENARIOS / "paper-initial-gait.yaml"), build_missing=False)
    try:
        assert largest_difference(system) <= TOLERANCE
    finally:
        system.close()
