"""The pythonfmu flavour refuses illegal calls as far as pythonfmu 0.7.0 lets a slave: a step
outside step-complete mode is fmi2Discard with a log line (the native FMUs: fmi2Error), setting an
output or an unknown reference is a refused value (logged at fmi2Error, the next step discarded)
instead of pythonfmu's exception (fmi2Fatal), and the instance goes on."""

from __future__ import annotations

import pytest
from fmi_host import FMICallException, Instance

from nacpg_cosim.orchestration.errors import FmiStatus

pytestmark = pytest.mark.integration

OUTPUT = {"NACPG": "theta_1", "HopfCPG": "x_2", "RoboticFish": "power", "HeadingController": "u"}
"""An output of each FMU."""


@pytest.fixture(params=sorted(OUTPUT))
def name(request) -> str:
    return request.param


def errors_since(instance: Instance, logged: int) -> list[str]:
    return [text for status, text in instance.messages[logged:] if status == FmiStatus.Error]


def test_a_step_before_initialization_ends_is_discarded_with_a_log_line(fmu_dir, name):
    instance = Instance(fmu_dir / "python" / f"{name}.fmu", initialize=False)
    with pytest.raises(FMICallException, match="discard"):
        instance.slave.doStep(0.0, 0.01)
    assert errors_since(instance, 0) == ["fmi2DoStep: called in initialization mode; it belongs in step complete"]
    instance.initialize()
    instance.step()  # and the instance goes on
    instance.close()


def test_a_step_after_terminate_is_discarded_with_a_log_line(fmu_dir, name):
    instance = Instance(fmu_dir / "python" / f"{name}.fmu")
    instance.step()
    instance.slave.terminate()
    logged = len(instance.messages)
    with pytest.raises(FMICallException, match="discard"):
        instance.step()
    assert errors_since(instance, logged) == ["fmi2DoStep: called in terminated; it belongs in step complete"]
    instance.slave.freeInstance()


def test_setting_an_output_is_a_refused_value_not_fatal(fmu_dir, name):
    instance = Instance(fmu_dir / "python" / f"{name}.fmu")
    before = instance.get(OUTPUT[name])
    logged = len(instance.messages)
    instance.set(OUTPUT[name], 0.5)  # pythonfmu's own set_real raised here: fmi2Fatal
    assert errors_since(instance, logged) == [
        f"fmi2SetReal: {OUTPUT[name]} cannot be set: it is not an input or a parameter"]
    assert instance.get(OUTPUT[name]) == before
    with pytest.raises(FMICallException, match="discard"):
        instance.step()
    assert "refused after refused values" in errors_since(instance, logged)[-1]
    instance.step()
    instance.close()


def test_a_reference_that_is_no_variable_of_the_type_is_refused(fmu_dir):
    instance = Instance(fmu_dir / "python" / "NACPG.fmu")
    logged = len(instance.messages)
    instance.slave.setReal([9999], [1.0])
    instance.slave.setBoolean([instance.refs["omega"]], [True])
    assert errors_since(instance, logged) == [
        "fmi2SetReal: value reference 9999 is not a variable",
        f"fmi2SetBoolean: value reference {instance.refs['omega']} is omega, not a Boolean"]
    instance.close()


def test_an_initialization_out_of_order_is_logged_and_does_nothing(fmu_dir):
    """pythonfmu answers fmi2OK for these whatever the slave does; the log line says what happened
    and the step that follows is refused."""
    instance = Instance(fmu_dir / "python" / "HopfCPG.fmu")
    logged = len(instance.messages)
    instance.slave.enterInitializationMode()
    assert errors_since(instance, logged) == [
        "fmi2EnterInitializationMode: called in step complete; it belongs in instantiated"]
    instance.step()  # still stepping
    instance.close()
