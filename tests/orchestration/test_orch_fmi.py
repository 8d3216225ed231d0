"""The FMI package's boundary: the one funnel from fmpy's exception to ours (the one importer of
fmpy is checked with the other boundaries, tests/project/test_boundaries.py)."""

import pytest
from fmpy.fmi1 import FMICallException
from orch_fixtures import write_scenario

from nacpg_cosim.orchestration.errors import FmiStatus, FmuCallError
from nacpg_cosim.orchestration.execution import Execution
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
        return error.status == FmiStatus.Discard

    with fmu_call_errors(ending):
        raise FMICallException("fmi2DoStep", 2)
    with pytest.raises(FmuCallError, match="fmi2DoStep returned fmi2Error"), fmu_call_errors(ending):
        raise FMICallException("fmi2DoStep", 3)
    with pytest.raises(ValueError, match="not an FMI failure"), fmu_call_errors():
        raise ValueError("not an FMI failure")


BRITTLE = """\
stop_time: 1.0
components:
  src: {fmu: $OrchSine}
  brittle: {fmu: $OrchFail, start: START}
connections: [src.y -> brittle.u]
"""


@pytest.mark.integration
@pytest.mark.parametrize(("start", "outcome"), [
    ("{fail_at: 0.3}", "component 'brittle': fmi2DoStep returned fmi2Discard at t = 0.3 s; FMU log: "
                       "[Error] simulated breakdown at t = 0.30 s"),
    ("{end_at: 0.3}", ("brittle", 0.3)),
])
def test_a_traced_run_fails_and_ends_as_an_untraced_one(tmp_path, fixture_fmus, start, outcome):
    """--fmi-logging's calls go through fmpy's wrappers and the funnel; the hot loop's do not."""
    scenario = write_scenario(tmp_path, BRITTLE.replace("START", start), fixture_fmus)
    for trace in ([], None):
        with Execution.from_scenario(scenario, fmi_call_logger=None if trace is None else trace.append) as execution:
            try:
                execution.run()
            except FmuCallError as error:
                assert str(error) == outcome
            else:
                assert execution.ended_by == outcome and execution.time == 0.3
        assert trace is None or sum(line.startswith("fmi2DoStep") for line in trace) == 2 * 31  # both, up to 0.3 s

