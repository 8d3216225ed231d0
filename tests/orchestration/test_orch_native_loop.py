"""The loop in C (orchestration/stepper.c) against the Python loop: the same trajectories to the
bit, the same errors, end requests and interrupts, and the systems that fall back."""

from __future__ import annotations

import json
import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest
from orch_fixtures import build_fmi3_fixture, native_counter, write_scenario

from nacpg_cosim import scenarios
from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration import observers, stepper
from nacpg_cosim.orchestration.commands import TerminateAsInterrupt
from nacpg_cosim.orchestration.errors import FmuCallError
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.stepper import NativeLoop

pytestmark = pytest.mark.integration

EXAMPLES = sorted(Path(scenarios.__file__).parent.glob("*.yaml"))


def in_c(execution: Execution) -> bool:
    return NativeLoop.of(execution.algorithm, execution.system.start_time, execution.observers) is not None


def both_loops(scenario: Path, locate=None, until: float | None = None, prepare=lambda execution: None):
    """For the Python loop, then the loop in C: what the run to ``until`` (default the stop time)
    recorded, its failure as (component, time, function, status, log) and ``ended_by``."""
    outcomes = []
    for native in (False, True):
        with Execution.from_scenario(scenario, locate, native_loop=native) as execution:
            prepare(execution)
            assert in_c(execution) or not native
            try:
                execution.run_until(execution.stop_time if until is None else until)
                failure = None
            except FmuCallError as error:
                failure = (error.component, error.time, error.function, error.status, error.log)
            outcomes.append(([recorder.arrays() for recorder in execution.observers], failure,
                             execution.ended_by, execution.step_count))
    return outcomes


def assert_same(python, native) -> None:
    (python_rows, *python_rest), (native_rows, *native_rest) = python, native
    assert native_rest == python_rest
    for python_arrays, native_arrays in zip(python_rows, native_rows, strict=True):
        assert native_arrays.keys() == python_arrays.keys()
        for name, values in python_arrays.items():
            assert np.array_equal(native_arrays[name], values), name


@pytest.mark.parametrize("scenario", EXAMPLES, ids=[path.stem for path in EXAMPLES])
def test_every_example_scenario_steps_the_same_in_c(scenario, fmu_dir):
    python, native = both_loops(scenario, BuiltinLocator(fmu_dir))
    assert_same(python, native)
    assert len(native[0][0]["time"]) > 1000 or native[1] is not None  # fig2d-hopf diverges, as it should


SINE_GAIN = """\
    stop_time: 0.6
    step_size: 0.01
    algorithm: $algorithm
    order: [$order]
    components:
      src: {fmu: $OrchSine, start: {amplitude: 2, omega: 1 Hz}}
      g: {fmu: $OrchGain, start: {k: 3}, decimation: $decimation}
      counter: {fmu: $Counter, decimation: 2}
    connections: [src.y -> g.u]
    events:
      - {at: 0.0, set: {g.k: 2}}
      - {at: 0.25, set: {g.k: -1.5, src.omega: 2 Hz}}
    outputs: [src.y, g.y, g.integral, counter.steps]
    output_interval: $interval
    """


@pytest.fixture(scope="module")
def sine_gain(tmp_path_factory, fixture_fmus):
    """SINE_GAIN's scenario with ``settings`` (jacobi, stepping in order src, g, counter, g not
    decimated, every step recorded by default)."""
    counter = native_counter(tmp_path_factory.mktemp("counter"), once_per_process=False)
    folder = tmp_path_factory.mktemp("sine_gain")

    def scenario(**settings) -> Path:
        chosen = {"algorithm": "jacobi", "order": "src, g, counter", "decimation": 1, "interval": 0.01,
                  **settings}
        name = "-".join(str(value) for value in chosen.values()).replace(", ", "") + ".yaml"
        return write_scenario(folder, SINE_GAIN, {**fixture_fmus, "Counter": counter, **chosen}, name)
    return scenario


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize(("order", "decimation", "interval"), [("src, g, counter", 1, 0.01),
                                                                ("g, counter, src", 3, 0.03)])
def test_pythonfmu_and_native_fmus_step_the_same_in_c(sine_gain, algorithm, order, decimation, interval):
    """Both schemes, decimations, events (one at the start), recording every k-th step."""
    python, native = both_loops(sine_gain(algorithm=algorithm, order=order, decimation=decimation,
                                          interval=interval))
    assert_same(python, native)
    assert len(native[0][0]["time"]) == 60 // round(interval / 0.01) + 1
    assert native[0][0]["counter.steps"][-1] == 60  # 10 ms steps: 30 of 20 ms


def test_fmi3_arrays_step_the_same_in_c(tmp_path):
    arrays3 = build_fmi3_fixture("OrchArrays3")
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.8
        step_size: 0.1
        algorithm: gauss-seidel
        components:
          a: {fmu: $A, start: {u: [0.5, -1, 2]}}
          b: {fmu: $A, start: {gains: [10, 100, 1000]}, decimation: 2}
        connections:
          - a.y -> b.u
          - a.y[2] -> b.s
        events:
          - {at: 0.3, set: {a.u: [1, 2, 3]}}
        outputs: [a.y, a.M, b.y, b.total]
        """, {"A": arrays3})
    python, native = both_loops(scenario)
    assert_same(python, native)
    assert native[0][0]["b.total"][-1] != 0.0


def test_systems_with_other_types_than_float64_step_in_python(tmp_path):
    arrays3 = build_fmi3_fixture("OrchArrays3")
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.3
        step_size: 0.1
        components: {a: {fmu: $A}}
        outputs: [a.y, a.k_out]
        """, {"A": arrays3})
    with Execution.from_scenario(scenario) as execution:
        assert not in_c(execution)
        execution.run()
        assert execution.recorder.arrays()["a.k_out[0]"].tolist() == [0, 1, 2, 3]


class Counting:
    """An observer that counts the steps it is told of."""

    def __init__(self) -> None:
        self.steps = 0

    def simulation_initialized(self, step, time) -> None:
        pass

    def step_complete(self, step, time) -> None:
        self.steps += 1


def test_traced_calls_and_other_observers_step_in_python(sine_gain):
    traced = []
    with Execution.from_scenario(sine_gain(), fmi_call_logger=traced.append) as execution:
        assert not in_c(execution)
        execution.run_for(0.1)
    assert sum("fmi2DoStep" in line for line in traced) == 10 + 10 + 5  # src, g, counter (decimated)
    with Execution.from_scenario(sine_gain()) as execution:
        assert in_c(execution)
        counting = Counting()
        execution.observers.append(counting)
        assert not in_c(execution)
        execution.run()
        assert counting.steps == 60


def brittle_pair(tmp_path, fixture_fmus, start: str) -> Path:
    return write_scenario(tmp_path, f"""\
        stop_time: 1.0
        components:
          src: {{fmu: $OrchSine}}
          brittle: {{fmu: $OrchFail, start: {start}}}
        connections: [src.y -> brittle.u]
        """, fixture_fmus)


@pytest.mark.parametrize("start", ["{fail_at: 0.3}", "{end_at: 0.3}"])
def test_an_fmu_failing_or_ending_mid_chunk_gives_what_the_python_loop_gives(tmp_path, fixture_fmus, start):
    python, native = both_loops(brittle_pair(tmp_path, fixture_fmus, start))
    assert_same(python, native)
    _, failure, ended_by, steps = native
    assert steps == 30 and len(native[0][0]["time"]) == 31
    if "fail_at" in start:
        component, time, function, status, log = failure
        assert (component, time, function, status.name) == ("brittle", 0.3, "fmi2DoStep", "Discard")
        assert any("simulated breakdown at t = 0.30 s" in line for line in log)
    else:
        assert failure is None and ended_by == ("brittle", 0.3)


@pytest.mark.parametrize("decimation", [1, 2])
def test_an_fmi3_fmu_asking_to_end_ends_the_run_where_the_python_loop_ends_it(tmp_path, decimation):
    """Decimated, it asks at the end of its longer step, which the master reaches later."""
    types3 = build_fmi3_fixture("OrchTypes3")
    scenario = write_scenario(tmp_path, f"""\
        stop_time: 1.0
        step_size: 0.1
        components:
          t3: {{fmu: $T, start: {{u: 1, stop_at: 0.3}}, decimation: {decimation}}}
        outputs: [t3.y]
        """, {"T": types3})
    python, native = both_loops(scenario)
    assert_same(python, native)
    assert native[2] == ("t3", pytest.approx(0.3 if decimation == 1 else 0.4))


def test_full_recorders_grow_and_stream_mid_chunk(sine_gain, monkeypatch):
    monkeypatch.setattr(observers, "STREAMED_ROWS", 16)
    streamed: list[dict] = []

    def recorders(execution):
        streamed.append({"sink": []})
        execution.add_recorder(["g.y", "src.y"], capacity=5)
        execution.add_recorder(["g.integral"], record_every=3,
                               sink=lambda recorder, rows=streamed[-1]["sink"]: rows.append(recorder.arrays()))
    python, native = both_loops(sine_gain(), prepare=recorders)
    assert_same(python, native)
    assert len(native[0][1]["time"]) == 61 and len(native[0][2]["time"]) == 21 - 16
    for python_rows, native_rows in zip(*(s["sink"] for s in streamed), strict=True):
        assert all(np.array_equal(native_rows[name], python_rows[name]) for name in python_rows)


LONG_PAPER = """\
    stop_time: 2000.0
    step_size: 0.01
    components:
      cpg: {fmu: NACPG, start: {omega: 1 Hz, A_1: 10 deg}}
      fish: {fmu: RoboticFish}
    connections: [cpg.theta_1 -> fish.theta_cmd_1, cpg.theta_2 -> fish.theta_cmd_2]
    outputs: [cpg.theta_1, fish.x, fish.vx]
    """


@pytest.mark.parametrize("signal_number", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_inside_a_chunk_stops_it_between_whole_steps(tmp_path, fmu_dir, signal_number):
    """The signal arrives while stepper.c runs (0.2 s in, of a run of minutes): the run stops
    within a chunk's budget with every completed step recorded, as the Python loop recorded them."""
    scenario = write_scenario(tmp_path, LONG_PAPER, {})
    with Execution.from_scenario(scenario, BuiltinLocator(fmu_dir)) as execution, TerminateAsInterrupt():
        assert in_c(execution)
        threading.Timer(0.2, os.kill, (os.getpid(), signal_number)).start()
        with pytest.raises(KeyboardInterrupt):
            execution.run()
        stopped = execution.step_count
        arrays = execution.recorder.arrays()
    assert 0 < stopped < execution.system.steps and len(arrays["time"]) == stopped + 1
    with Execution.from_scenario(scenario, BuiltinLocator(fmu_dir), native_loop=False) as reference:
        reference.run_until(stopped * 0.01)
        expected = reference.recorder.arrays()
    assert all(np.array_equal(arrays[name], expected[name]) for name in expected)


def test_the_python_loop_is_chosen_by_the_environment(sine_gain, monkeypatch):
    with Execution.from_scenario(sine_gain()) as execution:
        assert in_c(execution)
        monkeypatch.setenv(stepper.PYTHON_LOOP, "1")
        assert not in_c(execution)


def test_the_loop_compiles_with_the_projects_portable_flags_into_a_file_named_by_them(monkeypatch):
    from nacpg_cosim.fish.kernel import PORTABLE_FLAGS

    assert stepper.FLAGS[:len(PORTABLE_FLAGS)] == PORTABLE_FLAGS
    assert stepper.load_library() is not None
    name = stepper.library_name()
    monkeypatch.setattr(stepper, "FLAGS", (*stepper.FLAGS, "-g"))
    assert stepper.library_name() != name


def test_orchestrate_run_writes_the_same_timeseries_and_summary_from_either_loop(tmp_path, fmu_dir, monkeypatch):
    """The streamed timeseries.csv and the summary's metrics (recorders with sinks, the swim
    plug-in's): the same bytes and numbers."""
    from nacpg_cosim.orchestration import cli

    written = {}
    for loop in ("python", "c"):
        monkeypatch.setenv(stepper.PYTHON_LOOP, "1" if loop == "python" else "0")
        out = tmp_path / loop
        scenario = Path(scenarios.__file__).parent / "fish-initial-gait.yaml"
        assert cli.main(["run", str(scenario), "--results", str(out), "--fmu-dir", str(fmu_dir),
                         "--no-animation"]) == 0
        summary = json.loads((out / "summary.json").read_text())
        written[loop] = (out / "timeseries.csv").read_bytes(), summary["metrics"]
    assert written["c"] == written["python"]
    assert written["c"][0].count(b"\n") == 2002 and written["c"][1]  # a header and 2,001 rows


def test_without_a_compiler_the_loop_is_unavailable_and_executions_step_in_python(sine_gain, tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")
    with pytest.raises(OSError, match="false failed on .*stepper.c"):
        stepper._compile(tmp_path / stepper.library_name())
    assert not (tmp_path / stepper.library_name()).exists() and list(tmp_path.iterdir()) == []
    monkeypatch.setattr(stepper, "load_library", lambda: None)
    with Execution.from_scenario(sine_gain()) as execution:
        assert not in_c(execution)
        execution.run()
        assert execution.step_count == 60
