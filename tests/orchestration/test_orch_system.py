"""A resolved System: who owns the extracted FMUs, and the one computation of a step's time."""

import dataclasses
import gc

import pytest
from orch_fixtures import SINE_GAIN, write_scenario

from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.orchestration.system import resolve

pytestmark = pytest.mark.integration


@pytest.fixture
def system(tmp_path, fixture_fmus):
    system = resolve(load_scenario(write_scenario(tmp_path, SINE_GAIN, fixture_fmus)))
    yield system
    system.close()


def test_closing_a_copy_leaves_the_original_its_fmus_and_the_last_close_deletes_them(system):
    folders = [model.unzip_dir for model in system.models]
    copy = dataclasses.replace(system, outputs=())
    assert copy.models is system.models and system.models.holders == 2
    copy.close()
    copy.close()  # twice: gives up nothing more
    assert system.models.holders == 1
    assert all(folder.is_dir() for folder in folders)
    with Execution(system) as execution:  # the original still instantiates and runs its FMUs
        execution.initialize()
        execution.step(10)
        assert execution.time == pytest.approx(0.1, abs=1e-12)
    system.close()
    assert system.models.holders == 0
    assert [folder for folder in folders if folder.exists()] == []


def test_a_copy_collected_unclosed_gives_up_its_hold(system):
    """As ``orchestrate run`` does: the original is dropped, its copy runs and is closed."""
    folders = [model.unzip_dir for model in system.models]
    copy = dataclasses.replace(system, outputs=())
    del copy
    gc.collect()
    assert system.models.holders == 1
    assert all(folder.is_dir() for folder in folders)
    with Execution(dataclasses.replace(system), owns_system=True) as execution:
        execution.initialize()
    assert system.models.holders == 1  # the execution closed its copy, the original holds on
    system.close()
    assert [folder for folder in folders if folder.exists()] == []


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
