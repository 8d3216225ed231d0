"""The orchestrator and libcosim's own master give the same trajectories (to 1e-9)."""

import dataclasses
import textwrap
from pathlib import Path

import numpy as np
import pytest
from orch_fixtures import require_fish, write_scenario
from orch_libcosim import run_ssp_with_libcosim, run_with_libcosim

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.orchestration.ssp import export_ssp
from nacpg_cosim.orchestration.system import resolve

pytestmark = pytest.mark.integration

SCENARIOS = Path(__file__).parents[2] / "scenarios"
TOLERANCE = 1e-9


def run_ours(system) -> dict[str, np.ndarray]:
    with Execution(system) as execution:
        execution.initialize()
        execution.run()
        return execution.recorder.arrays()


def difference(ours, theirs) -> float:
    """Largest difference over every output; libcosim's rows start after the first step."""
    return max(float(np.max(np.abs(ours[name][1:] - theirs[name]))) for name in theirs)


def largest_difference(system) -> float:
    return difference(run_ours(system), run_with_libcosim(system))


def ssp_difference(system, package) -> float:
    """Export ``system``, run the package in libcosim and compare with our run."""
    assert export_ssp(system, package) == []
    return difference(run_ours(system), run_ssp_with_libcosim(package, system))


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
        assert ssp_difference(system, tmp_path / "decimated.ssp") <= TOLERANCE
        ours = run_ours(system)
    finally:
        system.close()
    assert not np.any(ours["g.y"][:6]) and ours["g.y"][6] == 3 * ours["src.y"][3]


def test_libcosim_agrees_on_the_paper_initial_gait():
    require_fish()
    system = resolve(load_scenario(SCENARIOS / "paper-initial-gait.yaml"), BuiltinLocator())
    try:
        assert largest_difference(system) <= TOLERANCE
    finally:
        system.close()


def test_libcosim_agrees_on_the_na_cpg_through_the_fig8_transitions():
    system = resolve(load_scenario(SCENARIOS / "fig8-transitions.yaml"), BuiltinLocator())
    try:
        assert largest_difference(system) <= TOLERANCE
    finally:
        system.close()


def ours_and_fmpys_runner(system, package: Path, stop_time: float):
    """Our run of ``system``, and fmpy's SSP runner on its export; with the exported start values."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    try:
        ours = run_ours(system)
        assert export_ssp(system, package) == []
    finally:
        system.close()
    start = read_ssd(str(package)).system.parameterBindings[0].parameterValues[0]
    theirs = simulate_ssp(str(package), stop_time=stop_time, step_size=0.01, parameter_set=start)
    return ours, theirs, start


def test_fmpys_ssp_runner_reproduces_the_na_cpg_from_the_exported_package(tmp_path):
    system = resolve(load_scenario(SCENARIOS / "fig7b-precision.yaml"), BuiltinLocator())
    ours, theirs, start = ours_and_fmpys_runner(system, tmp_path / "fig7b.ssp", 10.0)
    assert {p.name for p in start.parameters} >= {"cpg.alpha", "cpg.omega", "cpg.dphi_3"}
    for k in range(1, 5):  # fmpy labels a row with its step's start time, values after it
        name = f"cpg.theta_{k}"
        np.testing.assert_allclose(theirs[name][:1000], ours[name][1:1001], rtol=0, atol=TOLERANCE)


def test_the_exported_paper_system_runs_the_same_in_libcosim(tmp_path):
    require_fish()
    scenario = load_scenario(SCENARIOS / "fish-initial-gait.yaml")
    system = resolve(dataclasses.replace(scenario, stop_time=5.0), BuiltinLocator())
    try:
        assert ssp_difference(system, tmp_path / "fish.ssp") <= TOLERANCE
    finally:
        system.close()


def test_fmpys_ssp_runner_reproduces_the_paper_system_started_from_rest(tmp_path):
    """fmpy's runner feeds 0 to every input on its first step; NACPG.fmu starts from rest
    (theta = 0) by default, so the CPG-driven fish comes out the same as in our run."""
    require_fish()
    scenario = load_scenario(SCENARIOS / "fish-initial-gait.yaml")
    system = resolve(dataclasses.replace(scenario, stop_time=3.0), BuiltinLocator())
    ours, theirs, _ = ours_and_fmpys_runner(system, tmp_path / "fish.ssp", 3.0)
    assert all(ours[f"cpg.theta_{k}"][0] == 0.0 for k in range(1, 5))
    compared = [name for name in ours if name != "time" and name in theirs.dtype.names]
    assert {"cpg.theta_4", "fish.x", "fish.y", "fish.vy"} <= set(compared)
    for name in compared:  # fmpy labels a row with its step's start time, values after it
        np.testing.assert_allclose(theirs[name][:300], ours[name][1:301], rtol=0, atol=TOLERANCE, err_msg=name)
