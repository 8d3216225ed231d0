"""Variable handles of an execution, the recorder's rows since a row, and the one FMI status enum."""

import math

import fmpy.fmi2
import fmpy.fmi3
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orch_fixtures import write_scenario

from nacpg_cosim.orchestration.errors import ConfigError, CosimError, FmiStatus, FmuCallError
from nacpg_cosim.orchestration.execution import Execution

pytestmark = pytest.mark.integration

SINE_GAIN = """\
name: handles
stop_time: 1.0
step_size: 0.01
components:
  src: {fmu: $OrchSine, start: {amplitude: 2, omega: 1 Hz}}
  g: {fmu: $OrchGain, start: {k: 3}}
connections: [src.y -> g.u]
outputs: [src.y, g.y]
"""


@pytest.fixture
def execution(tmp_path, fixture_fmus):
    with Execution.from_scenario(write_scenario(tmp_path, SINE_GAIN, fixture_fmus)) as execution:
        yield execution


def problems(caught) -> list[str]:
    return [problem.message for problem in caught.value.problems]


def test_a_handle_reads_outputs_from_the_signals_and_parameters_from_the_fmu(execution):
    output, parameter = execution.variable("src.y"), execution.variable("g.k")
    assert (output.component, output.variable.name, output.type) == ("src", "y", "Real")
    assert output.index is not None and parameter.index is None  # g.k is read from the FMU
    execution.run_until(0.37)
    assert output.get() == pytest.approx(2 * math.sin(2 * math.pi * 0.37), rel=1e-13)
    assert execution.variable("g.y").get() == pytest.approx(3 * 2 * math.sin(2 * math.pi * 0.36),
                                                            rel=1e-13)  # Jacobi: u from the step before
    assert parameter.get() == 3.0
    assert execution.get("src.y") == output.get()


def test_a_handle_sets_checked_values_and_refuses_a_wrong_one_without_setting_it(execution):
    omega = execution.variable("src.omega")
    omega.set("2 Hz")
    assert omega.get() == pytest.approx(4 * math.pi)
    execution.run_until(0.1)
    assert execution.get("src.y") == pytest.approx(2 * math.sin(4 * math.pi * 0.1), rel=1e-12)
    with pytest.raises(ConfigError) as caught:
        omega.set("3 deg")
    assert "src.omega = 3 deg" in problems(caught)[0] and "does not fit" in problems(caught)[0]
    with pytest.raises(ConfigError) as caught:
        execution.variable("g.u").set(1.0)
    assert problems(caught) == ["g.u is driven by a connection; setting it has no effect"]
    with pytest.raises(ConfigError, match="src.y is a continuous output and cannot be set during the run"):
        execution.variable("src.y").set(1.0)
    assert omega.get() == pytest.approx(4 * math.pi)


@settings(max_examples=60)
@given(amplitude=st.floats(-200.0, 200.0))
def test_a_handle_keeps_the_value_it_cannot_set(tmp_path_factory, fixture_fmus, amplitude):
    """The declared range [0, 100] is checked by the master; the FMU itself refuses above 10."""
    path = write_scenario(tmp_path_factory.mktemp("amplitude"), SINE_GAIN, fixture_fmus)
    with Execution.from_scenario(path) as execution:
        handle = execution.variable("src.amplitude")
        if 0.0 <= amplitude <= 10.0:
            handle.set(amplitude)
            assert handle.get() == amplitude
            return
        refusal = ConfigError if not 0.0 <= amplitude <= 100.0 else FmuCallError
        with pytest.raises(refusal, match="src.amplitude|component 'src'"):
            handle.set(amplitude)
        assert handle.get() == 2.0


def test_an_unknown_name_fails_when_the_handle_is_made_naming_near_ones(execution):
    with pytest.raises(ConfigError) as caught:
        execution.variable("src.omgea")
    assert problems(caught) == ["OrchSine (src) has no variable 'omgea'; did you mean omega?"]
    with pytest.raises(ConfigError) as caught:
        execution.handles(["src.y", "g.yy", "fish.x", "src.t"])
    assert problems(caught) == ["OrchGain (g) has no variable 'yy'; did you mean y?",
                                "unknown component 'fish' in 'fish.x' (components: src, g)"]


def test_a_group_reads_the_values_the_recorder_records(execution):
    group = execution.handles(["g.y", "src.y"])
    mixed = execution.handles(["src.y", "g.k", "src.omega"])  # two read from their FMUs
    rows, out = [], np.empty(2)
    for _ in range(25):
        execution.step()
        assert group.get(out) is out
        rows.append(out.copy())
        np.testing.assert_array_equal(mixed.get(), [out[1], 3.0, 2 * math.pi])
    recorded = execution.recorder.arrays(since=1)
    np.testing.assert_array_equal(np.array(rows), np.column_stack([recorded["g.y"], recorded["src.y"]]))
    assert group.names == ("g.y", "src.y") and len(mixed) == 3
    assert execution.handles([]).get().shape == (0,)


def test_a_group_sets_all_its_values_or_none(execution):
    group = execution.handles(["src.omega", "src.amplitude", "g.k"])
    with pytest.raises(ConfigError) as caught:
        group.set(["2 Hz", 500, "1 m"])
    assert len(problems(caught)) == 2  # 500 above the maximum, 1 m not in k's unit (none)
    assert group.get().tolist() == [2 * math.pi, 2.0, 3.0]
    group.set(["0.5 Hz", 4, -1.5])
    assert group.get().tolist() == [math.pi, 4.0, -1.5]
    with pytest.raises(ConfigError, match="2 values for 3 variables"):
        group.set([1.0, 2.0])


def test_handles_of_a_closed_execution_refuse_to_read(tmp_path, fixture_fmus):
    with Execution.from_scenario(write_scenario(tmp_path, SINE_GAIN, fixture_fmus)) as execution:
        output, parameter, group = (execution.variable("src.y"), execution.variable("g.k"),
                                    execution.handles(["src.y"]))
    for read in (output.get, parameter.get, group.get):
        with pytest.raises(CosimError, match="the execution is closed"):
            read()


def test_handles_of_other_types_give_python_values_and_a_group_refuses_them(tmp_path, fixture_fmus):
    text = """\
        stop_time: 1.0
        step_size: 0.5
        components:
          t: {fmu: $OrchTypes2, start: {n_start: 40}}
        outputs: [t.count, t.flag, t.echo]
        """
    with Execution.from_scenario(write_scenario(tmp_path, text, fixture_fmus)) as execution:
        execution.variable("t.text_in").set("eel")
        execution.variable("t.flag_in").set(1)
        execution.variable("t.n_in").set(2)
        with pytest.raises(ConfigError, match="t.n_in is an Integer; 2.5 is not whole"):
            execution.variable("t.n_in").set(2.5)
        execution.run()
        count, echo, flag = (execution.variable(n) for n in ("t.count", "t.echo", "t.flag"))
        assert (count.get(), echo.get(), flag.get()) == (44, "eel!", False)
        assert type(count.get()) is int and count.type == "Integer" and execution.get("t.count") == 44
        with pytest.raises(ConfigError, match="t.count is Integer: a group reads float64 values"):
            execution.handles(["t.state", "t.count"])


def test_a_recorder_added_during_the_run_records_from_then_on(execution):
    execution.run_until(0.3)
    late = execution.add_recorder(["src.y"], record_every=2)
    execution.run_until(0.5)
    arrays, whole = late.arrays(), execution.recorder.arrays(since=30)
    np.testing.assert_allclose(arrays["time"], [0.3, 0.32, 0.34, 0.36, 0.38, 0.4, 0.42, 0.44,
                                                0.46, 0.48, 0.5], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(arrays["src.y"], whole["src.y"][::2])
    with pytest.raises(ConfigError, match="g.k is not among the system's outputs"):
        execution.add_recorder(["g.k"])


def test_the_status_enum_names_statuses_by_the_function_s_fmi_version():
    assert FmuCallError("fmi2DoStep", 3).status is FmiStatus.Error
    assert FmuCallError("fmi3DoStep", 2, "fish", 0.25).args[0] == (
        "component 'fish': fmi3DoStep returned fmi3Discard at t = 0.25 s")
    assert FmuCallError("fmi2SetReal", 4).status_name == "fmi2Fatal"
    assert FmuCallError("fmi2SetReal", 9).status_name == "9"  # no FMI status: shown as it is
    fmi2_values = [getattr(fmpy.fmi2, f"fmi2{status.name}") for status in FmiStatus]
    fmi3_values = [getattr(fmpy.fmi3, f"fmi3{status.name}") for status in FmiStatus
                   if status is not FmiStatus.Pending]
    assert fmi2_values == list(FmiStatus) and fmi3_values == list(FmiStatus)[:-1]
