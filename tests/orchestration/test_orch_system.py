"""A resolved System: who owns the extracted FMUs, and the one computation of a step's time."""

import dataclasses

import pytest
from orch_fixtures import SINE_GAIN, write_scenario

from nacpg_cosim.orchestration.config import load_scenario
from nacpg_cosim.orchestration.system import resolve

pytestmark = pytest.mark.integration


@pytest.fixture
def system(tmp_path, fixture_fmus):
    system = resolve(load_scenario(write_scenario(tmp_path, SINE_GAIN, fixture_fmus)))
    yield system
    system.close()


def test_the_time_of_a_step_is_start_plus_step_times_step_size(system):
    scenario = dataclasses.replace(system.scenario, start_time=0.3, step_size=0.1)
    shifted = dataclasses.replace(system, scenario=scenario)
    try:
        assert shifted.time(0) == 0.3
        assert shifted.time(7) == 0.3 + 7 * 0.1  # bit for bit: the one float expression
        assert shifted.time(1000) == 100.3  # integer steps: no drift (adding 0.1 1000 times
        # to 0.3 gives 100.29999999999858)
        assert shifted.stop_time == shifted.time(system.steps) == 0.3 + 100 * 0.1
    finally:
        shifted.close()
