"""The FMI package's boundary: the one funnel from fmpy's exception to ours."""

import pytest
from fmpy.fmi1 import FMICallException

from nacpg_cosim.orchestration.errors import Fmi2Status, FmuCallError
from nacpg_cosim.orchestration.fmi.instance import fmu_call_errors


@pytest.mark.parametrize(("function", "status", "message"), [
    ("fmi2DoStep", 3, "an FMU: fmi2DoStep returned fmi2Error"),
    ("fmi3SetFloat64", 2, "an FMU: fmi3SetFloat64 returned fmi3Discard"),
    ("fmi2GetReal", 4, "an FMU: fmi2GetReal returned fmi2Fatal"),
    ("fmi2SetInteger", 7, "an FMU: fmi2SetInteger returned 7"),
])
def test_an_fmpy_call_failure_becomes_an_fmu_call_error_of_the_same_function_and_status(function, status, message):
    with pytest.raises(FmuCallError) as caught, fmu_call_errors():
        raise FMICallException(function, status)
    assert (caught.value.function, caught.value.status, caught.value.args[0]) == (function, status, message)
    assert isinstance(caught.value.__cause__, FMICallException)
    located = caught.value.located("fish", 0.25, ["[Error] diverged"])
    assert located.args[0] == f"component 'fish': {message.removeprefix('an FMU: ')} at t = 0.25 s; FMU log: " \
                              "[Error] diverged"


def test_a_tolerated_failure_passes_and_any_other_is_raised():
    def ending(error: FMICallException) -> bool:
        return error.status == Fmi2Status.Discard

    with fmu_call_errors(ending):
        raise FMICallException("fmi2DoStep", 2)
    with pytest.raises(FmuCallError, match="fmi2DoStep returned fmi2Error"), fmu_call_errors(ending):
        raise FMICallException("fmi2DoStep", 3)
    with pytest.raises(ValueError, match="not an FMI failure"), fmu_call_errors():
        raise ValueError("not an FMI failure")
