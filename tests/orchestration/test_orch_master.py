"""The generic master on small pythonfmu FMUs: schemes, decimation, events, reset, faults."""

import signal
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orch_fixtures import FIXTURES, native_counter, write_scenario

from nacpg_cosim.components.build import Component, build_component
from nacpg_cosim.orchestration.errors import ConfigError, CosimError, FmuCallError
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.fmi import FmuModel
from nacpg_cosim.orchestration.scenario_file import Setting, load_scenario, parse_value, parse_variable_ref
from nacpg_cosim.orchestration.system import resolve
from nacpg_cosim.orchestration.units import UNITS, UnitError
from nacpg_cosim.orchestration.values import Assignment

pytestmark = pytest.mark.integration

SINE_GAIN = textwrap.dedent("""\
    name: sine-gain
    stop_time: 1.0
    step_size: 0.01
    algorithm: $algorithm
    order: [$order]
    components:
      src: {fmu: $OrchSine, start: {amplitude: 2, omega: 1 Hz}}
      g: {fmu: $OrchGain, start: {k: 3}, decimation: $decimation}
    connections:
      - src.y -> g.u
    """)


DEFAULTS = dict(algorithm="jacobi", order="src, g", decimation=1)


def run(tmp_path, fmus, algorithm="jacobi", order="src, g", decimation=1, extra=""):
    settings = dict(algorithm=algorithm, order=order, decimation=decimation)
    with Execution.from_scenario(write_scenario(tmp_path, SINE_GAIN + extra,
                                                {**fmus, **settings})) as execution:
        execution.run()
        return execution.recorder.arrays()


def test_jacobi_feeds_each_fmu_the_outputs_from_before_the_step(tmp_path, fixture_fmus):
    arrays = run(tmp_path, fixture_fmus)
    time, source, gained = arrays["time"], arrays["src.y"], arrays["g.y"]
    assert len(time) == 101 and time[-1] == 1.0 and time[37] == 0.37
    np.testing.assert_allclose(source, 2 * np.sin(2 * np.pi * time), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(gained[1:], 3 * source[:-1])
    assert arrays["g.integral"][-1] == pytest.approx(0.01 * np.sum(3 * source[:-1]), rel=1e-12)


def test_gauss_seidel_feeds_later_fmus_this_steps_outputs(tmp_path, fixture_fmus):
    forward = run(tmp_path, fixture_fmus, algorithm="gauss-seidel", order="src, g")
    np.testing.assert_array_equal(forward["g.y"][1:], 3 * forward["src.y"][1:])
    backward = run(tmp_path, fixture_fmus, algorithm="gauss-seidel", order="g, src")
    np.testing.assert_array_equal(backward["g.y"][1:], 3 * backward["src.y"][:-1])


def test_a_decimated_fmu_steps_every_kth_step_and_publishes_at_its_steps_end(tmp_path,
                                                                             fixture_fmus):
    arrays = run(tmp_path, fixture_fmus, decimation=2)
    source, gained = arrays["src.y"], arrays["g.y"]
    assert gained[1] == 0.0
    np.testing.assert_array_equal(gained[2::2], 3 * source[0:-1:2])
    np.testing.assert_array_equal(gained[3::2], 3 * source[0:97:2])
    assert arrays["g.integral"][-1] == pytest.approx(0.02 * np.sum(3 * source[0:-1:2]), rel=1e-12)


def test_an_event_applies_before_the_step_at_its_time(tmp_path, fixture_fmus):
    arrays = run(tmp_path, fixture_fmus, extra="events:\n  - {at: 0.5, set: {g.k: 1}}\n")
    source, gained = arrays["src.y"], arrays["g.y"]
    assert gained[50] == 3 * source[49]
    assert gained[51] == source[50]
    np.testing.assert_array_equal(gained[51:], source[50:-1])


def test_an_fmu_whose_step_does_not_divide_the_masters_is_refused(tmp_path, fixture_fmus):
    text = """\
        stop_time: 1.0
        step_size: 0.01
        components:
          slow: {fmu: $OrchSlow20, decimation: $decimation}
        """
    with pytest.raises(ConfigError, match=r"declares a 0.02 s step, which does not divide"):
        load_and_run(write_scenario(tmp_path, text, {**fixture_fmus, "decimation": 1}))
    arrays = load_and_run(write_scenario(tmp_path, text, {**fixture_fmus, "decimation": 2}))
    assert arrays["slow.steps"][-1] == 50.0
    np.testing.assert_array_equal(arrays["slow.steps"][:6], [0, 0, 1, 1, 2, 2])


def load_and_run(path):
    with Execution.from_scenario(path) as execution:
        execution.run()
        return execution.recorder.arrays()


def test_reset_restarts_fast_from_the_same_extracted_fmus(tmp_path, fixture_fmus):
    path = write_scenario(tmp_path, SINE_GAIN, {**fixture_fmus, **DEFAULTS})
    with Execution.from_scenario(path) as execution:
        folders = [spec.model.unzip_dir for spec in execution.system.components.values()]
        instances = dict(execution.instances)
        execution.run()
        first = execution.recorder.arrays()
        execution.reset()  # no extraction, no loading: the same instances in the same folders (below)
        assert execution.time == 0.0 and len(execution.recorder) == 1
        assert execution.initialization_time > 0.0 and execution.wall_time == 0.0
        execution.run()
        second = execution.recorder.arrays()
        for name in first:
            np.testing.assert_array_equal(first[name], second[name])
        assert execution.instances == instances
        assert [spec.model.unzip_dir for spec in execution.system.components.values()] == folders
        execution.reset()
        execution.set_values({"src.omega": "2 Hz", "g.k": 1})
        assert execution.get("src.omega") == pytest.approx(4 * np.pi)
        execution.run_for(0.25)
        assert execution.time == 0.25
        assert execution.get("g.y") == pytest.approx(2 * np.sin(4 * np.pi * 0.24), rel=1e-12)
    assert all(not folder.exists() for folder in folders)


def test_reset_can_start_from_other_values(tmp_path, fixture_fmus):
    path = write_scenario(tmp_path, SINE_GAIN, {**fixture_fmus, **DEFAULTS})
    with Execution.from_scenario(path) as execution:
        execution.reset({"src.amplitude": "90 deg", "g.k": -1})
        execution.run()
        arrays = execution.recorder.arrays()
        np.testing.assert_allclose(arrays["src.y"], np.pi / 2 * np.sin(2 * np.pi * arrays["time"]),
                                   rtol=0, atol=1e-14)
        np.testing.assert_array_equal(arrays["g.y"][1:], -arrays["src.y"][:-1])
        with pytest.raises(ConfigError, match="no variable 'nope'"):
            execution.reset({"src.nope": 1})
        execution.reset()
        execution.run_for(0.5)
        assert execution.get("g.y") == pytest.approx(3 * 2 * np.sin(2 * np.pi * 0.49), rel=1e-13)


def test_restart_from_checked_values_runs_as_reset_from_their_names(tmp_path, fixture_fmus):
    path = write_scenario(tmp_path, SINE_GAIN, {**fixture_fmus, **DEFAULTS})
    with Execution.from_scenario(path) as execution:
        execution.reset({"src.amplitude": 0.5, "g.k": -1})
        execution.run()
        by_name = execution.recorder.arrays()
        execution.restart([Assignment(*execution.system.variable("src.amplitude"), 0.5),
                           Assignment(*execution.system.variable("g.k"), -1.0)])
        execution.run()
        checked = execution.recorder.arrays()
    np.testing.assert_allclose(by_name["src.y"], 0.5 * np.sin(2 * np.pi * by_name["time"]), rtol=0, atol=1e-15)
    assert by_name.keys() == checked.keys()
    for name in by_name:
        np.testing.assert_array_equal(by_name[name], checked[name])


def test_set_values_checks_names_causality_and_units(tmp_path, fixture_fmus):
    path = write_scenario(tmp_path, SINE_GAIN, {**fixture_fmus, **DEFAULTS})
    with Execution.from_scenario(path) as execution:
        with pytest.raises(ConfigError) as caught:
            execution.set_values({"src.nope": 1, "src.y": 1, "src.omega": "3 deg", "g.u": 1,
                                  "src.amplitude": 500})
        messages = [p.message for p in caught.value.problems]
        assert len(messages) == 5
        assert "has no variable 'nope'" in messages[0]
        assert "cannot be set during the run" in messages[1]
        assert "does not fit" in messages[2]
        assert "driven by a connection" in messages[3]
        assert "above its declared maximum 100" in messages[4]
        assert execution.get("src.omega") == pytest.approx(2 * np.pi)


def test_leaving_out_outputs_records_every_output(tmp_path, fixture_fmus):
    text = "stop_time: 0.05\ncomponents:\n  src: {fmu: $OrchSine}\n  g: {fmu: $OrchGain}\n"
    arrays = load_and_run(write_scenario(tmp_path, text, fixture_fmus))
    assert list(arrays) == ["time", "src.y", "src.t", "g.y", "g.integral"]
    assert load_scenario(tmp_path / "s.yaml").outputs is None


def test_a_start_value_the_fmu_refuses_is_a_scenario_problem(tmp_path, fixture_fmus):
    text = """\
        stop_time: 1.0
        components:
          src:
            fmu: $OrchSine
            start: {amplitude: 50}
        """
    with pytest.raises(ConfigError) as caught:
        Execution.from_scenario(write_scenario(tmp_path, text, fixture_fmus))
    (problem,) = caught.value.problems
    assert problem.line == 5
    assert "refused the start value src.amplitude = 50" in problem.message
    assert "amplitude = 50.0 is outside [0, 10]" in problem.message


def brittle_pair(tmp_path, fixture_fmus, start: str):
    """A sine driving the OrchFail fixture, with ``start`` its start values (YAML flow)."""
    text = f"""\
        stop_time: 1.0
        components:
          src: {{fmu: $OrchSine}}
          brittle: {{fmu: $OrchFail, start: {start}}}
        connections: [src.y -> brittle.u]
        """
    return write_scenario(tmp_path, text, fixture_fmus)


def test_an_fmu_failing_mid_run_names_component_time_and_log_line(tmp_path, fixture_fmus):
    with Execution.from_scenario(brittle_pair(tmp_path, fixture_fmus, "{fail_at: 0.3}")) as execution:
        with pytest.raises(FmuCallError) as caught:
            execution.run()
        error = caught.value
        assert (error.component, error.time, error.function) == ("brittle", 0.3, "fmi2DoStep")
        assert error.status_name == "fmi2Discard"
        assert any("simulated breakdown at t = 0.30 s" in line for line in error.log)
        assert "component 'brittle'" in str(error) and "t = 0.3 s" in str(error)
        arrays = execution.recorder.arrays()
        assert len(arrays["time"]) == 31 and arrays["time"][-1] == 0.3
        np.testing.assert_array_equal(arrays["brittle.y"][1:], arrays["src.y"][:-1])
        assert execution.failure is error


def test_an_fmi2_fmu_that_ends_the_simulation_ends_the_run_complete(tmp_path, fixture_fmus):
    """A discarded step with fmi2Terminated and no error logged: the FMU's own end, as fmpy and
    fmusim take it; the rows up to its end are kept and a rerun after reset() ends there again."""
    with Execution.from_scenario(brittle_pair(tmp_path, fixture_fmus, "{end_at: 0.3}")) as execution:
        for _ in range(2):
            execution.run()
            assert execution.failure is None and execution.ended_by == ("brittle", 0.3)
            arrays = execution.recorder.arrays()
            assert len(arrays["time"]) == 31 and arrays["time"][-1] == 0.3
            execution.reset()


class InterruptAt:
    """An observer that sends this process a SIGINT after a given step."""

    def __init__(self, step):
        self.at = step

    def simulation_initialized(self, step, time):
        pass

    def step_complete(self, step, time):
        if step == self.at:
            signal.raise_signal(signal.SIGINT)


def test_ctrl_c_stops_after_the_step_in_progress_never_inside_an_fmu(tmp_path, fixture_fmus):
    path = write_scenario(tmp_path, SINE_GAIN, {**fixture_fmus, **DEFAULTS})
    with Execution.from_scenario(path) as execution:
        execution.observers.append(InterruptAt(30))
        with pytest.raises(KeyboardInterrupt):
            execution.run()
        assert execution.step_count == 30 and len(execution.recorder) == 31
        assert execution.failure is None
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        execution.run()
        assert execution.time == 1.0 and len(execution.recorder) == 101


def test_fmus_instantiated_elsewhere_keep_fmpys_default_log_output(tmp_path, fixture_fmus,
                                                                     capsys):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = write_scenario(tmp_path, SINE_GAIN, {**fixture_fmus, **DEFAULTS})
    with Execution.from_scenario(path):  # retargets fmpy's one global logger proxy
        description = read_model_description(str(fixture_fmus["OrchSine"]))
        other = FMU2Slave(guid=description.guid, modelIdentifier="OrchSine", instanceName="other",
                          unzipDirectory=extract(str(fixture_fmus["OrchSine"])))
        other.instantiate(loggingOn=True)
        other.setReal([0], [50.0])
        other.freeInstance()
    assert "[ERROR] amplitude = 50.0 is outside [0, 10]; refused" in capsys.readouterr().out


values = st.one_of(st.floats(), st.integers(-10**6, 10**6), st.text(max_size=8),
                   st.builds(lambda x, unit: f"{x!r} {unit}", st.floats(allow_nan=False),
                             st.sampled_from(sorted(UNITS))))


@settings(max_examples=100, deadline=None)
@given(st.dictionaries(st.sampled_from(["src.amplitude", "src.omega", "src.y", "g.k", "g.u",
                                        "g.nothing", "zz.k"]), values, max_size=4))
def test_any_start_values_resolve_or_give_config_problems(fixture_fmus, tmp_path_factory, start):
    folder = tmp_path_factory.mktemp("fuzz")
    scenario = load_scenario(write_scenario(folder, SINE_GAIN, {**fixture_fmus, **DEFAULTS}))
    settings_ = []
    for name, value in start.items():
        try:
            settings_.append(Setting(parse_variable_ref(name), parse_value(value)))
        except UnitError:
            continue  # unreadable values are refused when parsed (test_orch_units)
    try:
        resolve(scenario.with_overrides(settings=settings_)).close()
    except ConfigError as error:
        assert error.problems


def test_fmus_bundling_different_versions_of_a_module_are_refused(tmp_path):
    versions = {}
    for version in ("a", "b"):
        folder = tmp_path / version
        folder.mkdir()
        (folder / "orch_shared.py").write_text(f"VERSION = {version!r}\n")
        versions[version] = folder / "orch_shared.py"
    fmus = {"src": build_component(Component("OrchSine", FIXTURES / "orch_sine.py",
                                             (versions["a"],)), tmp_path / "src"),
            "g": build_component(Component("OrchGain", FIXTURES / "orch_gain.py",
                                           (versions["b"],)), tmp_path / "g"),
            "g2": build_component(Component("OrchGain", FIXTURES / "orch_gain.py",
                                            (versions["a"],)), tmp_path / "g2")}
    text = "stop_time: 0.1\ncomponents:\n  src: {fmu: $src}\n  g: {fmu: $GAIN}\n"
    clash = (f"{fmus['g'].resolve()} and {fmus['src'].resolve()} bundle different versions of the Python module "
             "'orch_shared'")
    with pytest.raises(ConfigError) as caught:  # found by the check, with its line
        resolve(load_scenario(write_scenario(tmp_path, text, {**fmus, "GAIN": fmus["g"]})))
    (problem,) = caught.value.problems
    assert problem.line == 4 and problem.message.startswith(f"component 'g': {clash}")
    with Execution.from_scenario(write_scenario(tmp_path, text, {**fmus, "GAIN": fmus["g2"]})) as execution:
        execution.run()
        assert execution.time == pytest.approx(0.1)
    with pytest.raises(ConfigError) as caught:  # and once src runs, by any later check or instance
        resolve(load_scenario(write_scenario(tmp_path, "stop_time: 0.1\ncomponents:\n  g: {fmu: $g}\n", fmus)))
    assert caught.value.problems[0].message.startswith(
        f"component 'g': {fmus['g'].resolve()} and {fmus['src'].resolve()} bundle different versions")
    with pytest.raises(ConfigError, match="bundle different versions of the Python module 'orch_shared'"):
        FmuModel(fmus["g"]).instantiate("g")


def test_output_interval_records_every_kth_step(tmp_path, fixture_fmus):
    every_step = run(tmp_path, fixture_fmus)
    sparse = run(tmp_path, fixture_fmus, extra="output_interval: 0.05\n")
    assert len(sparse["time"]) == 21 and sparse["time"][-1] == 1.0
    for name, values in every_step.items():
        np.testing.assert_array_equal(sparse[name], values[::5])
    with pytest.raises(ConfigError, match="output_interval 0.015 s is not a whole number"):
        run(tmp_path, fixture_fmus, extra="output_interval: 0.015\n")


def test_an_execution_used_after_close_raises_instead_of_crashing(tmp_path, fixture_fmus):
    execution = Execution.from_scenario(brittle_pair(tmp_path, fixture_fmus, "{fail_at: 9}"))
    execution.initialize()
    execution.step(3)
    execution.close()
    execution.close()  # twice is fine
    for use in (execution.reset, execution.initialize, lambda: execution.set_values({"src.amplitude": 1.0}),
                lambda: execution.get("brittle.y"), lambda: execution.step(1)):
        with pytest.raises(CosimError, match="closed"):
            use()


@pytest.mark.parametrize("once_per_process, counted", [(True, 10), (False, 20)])
def test_an_fmu_instantiable_once_per_process_gets_a_library_of_its_own_per_component(
        tmp_path, once_per_process, counted):
    """OrchCounter counts the steps of its library's instances in a global variable. Declared
    canBeInstantiatedOnlyOncePerProcess, each of two components loads its own copy and counts
    its own 10 steps; undeclared, they share one library and both count 20."""
    fmu = native_counter(tmp_path / "fmus", once_per_process)
    scenario = write_scenario(tmp_path, f"""\
        stop_time: 0.1
        step_size: 0.01
        components: {{a: {{fmu: {fmu}}}, b: {{fmu: {fmu}}}}}
        """, {})
    with Execution.from_scenario(scenario) as execution:
        execution.run()
        arrays = execution.recorder.arrays()
        models = {spec.model for spec in execution.system.components.values()}
    assert len(models) == (2 if once_per_process else 1)
    assert arrays["a.steps"][-1] == arrays["b.steps"][-1] == counted
