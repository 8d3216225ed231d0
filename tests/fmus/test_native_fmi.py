"""The native FMUs as an FMI 2.0 importer sees them: the same interface as the pythonfmu flavour,
no Python, every misuse answered with fmi2Error and a log line, independent instances, states
that save, serialize and travel, and binaries that rebuild from their own sources bit for bit."""

from __future__ import annotations

import shutil
import subprocess
import threading
import zipfile
from pathlib import Path

import pytest
from fmi_host import FMICallException, Instance
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from nacpg_cosim.orchestration.errors import FmiStatus
from nacpg_cosim.orchestration.fmi import logging_callbacks

pytestmark = pytest.mark.integration

NAMES = ("NACPG", "HopfCPG", "RoboticFish", "HeadingController")
START = {"NACPG": {"A_1": 0.2, "A_4": 0.5, "dphi_1": 0.4, "h_a_2": 0.3},
         "HopfCPG": {"A_2": 0.3, "dphi_2": 0.5},
         "RoboticFish": {"theta_cmd_1": 0.2, "theta_cmd_4": -0.4, "head.mass": 1.5},
         "HeadingController": {"k_p": 0.7, "psi_cmd": 0.8, "waypoints": 2.0, "wp_x_1": 0.3, "wp_x_2": -1.0}}
"""Start values that leave each FMU's defaults."""
DRIVEN = {"NACPG": "A_2", "HopfCPG": "A_1", "RoboticFish": "theta_cmd_2", "HeadingController": "psi"}
"""An input of each that the runs below change."""


def outputs_of(instance: Instance) -> list[str]:
    return [v.name for v in instance.description.modelVariables if v.causality == "output"]


def run(instance: Instance, steps: int, driven: str) -> list[list[float]]:
    """Step ``steps`` times, changing ``driven`` every 25 steps; every output after every step."""
    rows, names = [], outputs_of(instance)
    for k in range(steps):
        if k % 25 == 0:
            instance.set(driven, 0.1 + 0.02 * (k // 25 % 5))
        instance.step()
        rows.append(instance.get(*names))
    return rows


@pytest.fixture(params=NAMES)
def name(request) -> str:
    return request.param


@pytest.fixture
def instance(fmu_dir, name):
    made = Instance(fmu_dir / f"{name}.fmu", START[name])
    yield made
    made.slave.freeInstance()


def test_fmpy_validate_finds_no_problem(fmu_dir, name):
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


def test_same_interface_as_the_pythonfmu_flavour(fmu_dir, name):
    native, python = (read_model_description(str(folder / f"{name}.fmu")) for folder in (fmu_dir, fmu_dir / "python"))

    def interface(description):
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.start, v.unit, v.min,
                 v.max, v.description) for v in description.modelVariables]

    assert interface(native) == interface(python)
    assert len(interface(native)) > 10
    assert native.defaultExperiment.stepSize == python.defaultExperiment.stepSize == "0.01"
    assert [u.name for u in native.unitDefinitions] == [u.name for u in python.unitDefinitions]
    cosim = native.coSimulation
    assert (cosim.modelIdentifier, cosim.needsExecutionTool, cosim.canGetAndSetFMUstate,
            cosim.canSerializeFMUstate) == (name, False, True, True)
    assert native.guid != python.guid


def test_every_input_and_parameter_starts_at_its_declared_start_value(fmu_dir, name):
    """The C models keep no copy of the start values: they read them from the variable table
    generated from the model description, so an instance starts at what the description says."""
    instance = Instance(fmu_dir / f"{name}.fmu", initialize=False)
    getters = {"Real": instance.slave.getReal, "Boolean": instance.slave.getBoolean,
               "String": instance.slave.getString}
    declared = {"Real": float, "Boolean": lambda text: text == "true", "String": str.encode}
    started = [(v.name, getters[v.type]([v.valueReference])[0], declared[v.type](v.start))
               for v in instance.description.modelVariables if v.start is not None]
    instance.slave.freeInstance()
    assert len(started) >= 10  # HopfCPG: omega, A_k, dphi_k, alpha, h
    assert [(name, value) for name, value, _ in started] == [(name, start) for name, _, start in started]


def test_the_binary_needs_no_python(fmu_dir, name):
    with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as archive:
        binaries = [entry for entry in archive.namelist() if entry.startswith("binaries/")]
        assert f"binaries/linux64/{name}.so" in binaries  # beside the other platforms' (test_platforms.py)
        sources = sorted(entry for entry in archive.namelist() if entry.startswith("sources/"))
        assert "sources/fmi2_wrapper.c" in sources and "sources/variables.c" in sources
        library = Path(extract(str(fmu_dir / f"{name}.fmu"))) / "binaries" / "linux64" / f"{name}.so"
    needed = subprocess.run(["readelf", "-d", library], capture_output=True, text=True, check=True).stdout
    undefined = subprocess.run(["nm", "-D", "--undefined-only", library], capture_output=True, text=True,
                               check=True).stdout
    exported = subprocess.run(["nm", "-D", "--defined-only", library], capture_output=True, text=True,
                              check=True).stdout.split()
    assert "python" not in needed.lower() and " Py" not in undefined and "_Py" not in undefined
    assert {symbol for symbol in exported[2::3] if symbol.startswith("fmi2")} == {
        symbol for symbol in exported[2::3] if not symbol.startswith(("_", "__"))}


REFUSED = [("omega", 60.0, "must be <= 50.0 rad/s"), ("omega", 0.0, "must be > 0 rad/s"), ("h_a_1", 1.0, "must be < 1"),
           ("A_2", float("nan"), "not finite"), ("dphi_3", float("-inf"), "not finite"),
           ("A_4", -0.5, "must be >= 0.0 rad")]
"""Values NACPG refuses, and why."""


def check_refusals(instance: Instance, twin: Instance, function: str) -> None:
    """Every value of REFUSED is refused by the set call ``function`` with its reason logged; the
    values of one call are all set or none; and the instance then runs on as its twin."""
    run(instance, 10, "A_3")
    run(twin, 10, "A_3")
    for name, value, reason in REFUSED:
        assert instance.refuse(name, value) == f"{function}: {name} = {value!r} refused, nothing changed: {reason}"
    with pytest.raises(FMICallException, match="status 3"):
        getattr(instance.slave, instance.SETTERS[float])([instance.refs["A_1"], instance.refs["omega"]], [0.4, -1.0])
    assert instance.get("A_1", "omega") == twin.get("A_1", "omega")
    assert run(instance, 60, "A_3") == run(twin, 60, "A_3")


def test_a_refused_value_is_an_error_of_the_set_call_and_changes_nothing(fmu_dir):
    check_refusals(*(Instance(fmu_dir / "NACPG.fmu", START["NACPG"]) for _ in range(2)), "fmi2SetReal")


@pytest.mark.parametrize("misuse, expected", [
    (lambda i: i.slave.setReal([i.refs["theta_1"]], [0.1]), "theta_1 cannot be set: it is not an input"),
    (lambda i: i.slave.setReal([999], [0.1]), "unknown value reference 999"),
    (lambda i: i.slave.getReal([999]), "unknown value reference 999"),
    (lambda i: i.slave.setBoolean([i.refs["omega"]], [True]), "is omega, of type Real, not Boolean"),
    (lambda i: i.slave.getString([i.refs["A_1"]]), "is A_1, of type Real, not String"),
    (lambda i: i.slave.setInteger([i.refs["A_1"]], [1]), "is A_1, of type Real, not Integer"),
    (lambda i: i.slave.setReal([i.refs["alpha"]], [20.0]), "alpha cannot be set: it is fixed after initialization"),
    (lambda i: i.slave.setString([i.refs["scheme"]], ["paper"]), "scheme cannot be set: it is fixed"),
    (lambda i: i.slave.enterInitializationMode(), "called in step complete"),
    (lambda i: i.slave.doStep(0.1, 0.0), "communication step 0.0 s at t = 0.1 s is not a positive, finite"),
    (lambda i: i.slave.doStep(0.1, -0.01), "communication step -0.01 s at t = 0.1 s is not a positive, finite"),
    (lambda i: i.slave.doStep(0.11, 0.01), "currentCommunicationPoint = 0.11 s, but the instance is at"),
    (lambda i: i.slave.getDirectionalDerivative([i.refs["theta_1"]], [i.refs["A_1"]], [1.0]), "not supported"),
])
def test_an_illegal_call_is_an_error_with_a_log_line_and_the_instance_goes_on(fmu_dir, misuse, expected):
    check_misuse(*(Instance(fmu_dir / "NACPG.fmu", START["NACPG"]) for _ in range(2)), misuse, expected)


def check_misuse(instance: Instance, twin: Instance, misuse, expected: str) -> None:
    """After 10 steps of both, ``misuse(instance)`` fails with fmi?Error and a log line saying
    ``expected``, again and again, and the instance then runs on as its twin."""
    for fmu in (instance, twin):
        for _ in range(10):
            fmu.step()
    for _ in range(3):  # again and again: no crash, no state change
        with pytest.raises(FMICallException, match="status 3"):
            misuse(instance)
    errors = [text for status, text in instance.messages if status == FmiStatus.Error]
    assert len(errors) == 3 and expected in errors[0], errors
    assert run(instance, 30, "A_2") == run(twin, 30, "A_2")


def test_calls_out_of_order_are_errors(fmu_dir):
    description = read_model_description(str(fmu_dir / "RoboticFish.fmu"))
    messages = []

    class Sink:
        def log_message(self, status, category, text):
            messages.append((status, category, text))

    sink = Sink()  # the callbacks hold it weakly
    callbacks = logging_callbacks(sink)
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu_dir / "RoboticFish.fmu")),
                      modelIdentifier="RoboticFish", instanceName="fish")
    slave.instantiate(callbacks=callbacks)
    for premature in (lambda: slave.doStep(0.0, 0.01), slave.exitInitializationMode, slave.terminate):
        with pytest.raises(FMICallException, match="status 3"):
            premature()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.01)
    slave.terminate()
    with pytest.raises(FMICallException, match="status 3"):
        slave.doStep(0.01, 0.01)
    with pytest.raises(FMICallException, match="status 3"):
        slave.setReal([0], [0.1])
    assert [(status, category) for status, category, _ in messages] == [(3, "logStatusError")] * 5
    assert "fmi2DoStep: called in instantiated" in messages[0][2] and "called in terminated" in messages[3][2]
    slave.reset()  # and a reset instance runs again, from the start
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.01)
    slave.terminate()
    slave.freeInstance()


def test_a_wrong_guid_is_refused_at_instantiation(fmu_dir):
    messages = []

    class Sink:
        def log_message(self, status, category, text):
            messages.append(text)

    slave = FMU2Slave(guid="{not-this-one}", unzipDirectory=extract(str(fmu_dir / "NACPG.fmu")),
                      modelIdentifier="NACPG", instanceName="cpg")
    sink = Sink()  # the callbacks hold it weakly
    with pytest.raises(Exception, match="instantiate"):
        slave.instantiate(callbacks=logging_callbacks(sink))
    assert "the GUID is not this FMU's" in messages[0]


def check_replay(instance: Instance, other: Instance, driven: str) -> bytes:
    """A state of ``instance`` after 20 steps, serialized, restored into ``other`` (started from any
    values) runs on there as it did in ``instance``; the serialized state."""
    get, serialize, deserialize, restore, free = (getattr(instance.slave, call) for call in instance.STATE_CALLS)
    for _ in range(20):
        instance.step()
    saved, saved_at = get(), instance.time
    data = serialize(saved)
    expected = run(instance, 50, driven)
    state = getattr(other.slave, other.STATE_CALLS[2])(data)
    getattr(other.slave, other.STATE_CALLS[3])(state)
    other.time = saved_at
    assert run(other, 50, driven) == expected
    getattr(other.slave, other.STATE_CALLS[4])(state)
    restore(saved)  # and the same instance, back in time
    instance.time = saved_at
    assert run(instance, 50, driven) == expected
    free(saved)
    return data


def test_a_saved_state_serializes_and_runs_on_in_another_instance(fmu_dir, name, instance):
    data = check_replay(instance, Instance(fmu_dir / f"{name}.fmu"), DRIVEN[name])
    foreign = "RoboticFish" if name != "RoboticFish" else "NACPG"
    stranger = Instance(fmu_dir / f"{foreign}.fmu")
    with pytest.raises(FMICallException, match="status 3"):
        stranger.slave.deSerializeFMUstate(data)
    assert "not a state saved by this FMU" in stranger.messages[-1][1] or "bytes given" in stranger.messages[-1][1]


def test_instances_are_independent_also_in_threads(fmu_dir, name):
    """fmpy releases the GIL in every FMI call, so the threads really run the C code at once."""
    alone = Instance(fmu_dir / f"{name}.fmu", START[name])
    expected = run(alone, 300, DRIVEN[name])
    instances = [Instance(fmu_dir / f"{name}.fmu", START[name]) for _ in range(4)]
    results: dict[int, list] = {}
    threads = [threading.Thread(target=lambda k=k: results.__setitem__(k, run(instances[k], 300, DRIVEN[name])))
               for k in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert all(results[k] == expected for k in range(4))


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy's compile helper needs CMake")
def test_the_binary_rebuilt_from_sources_gives_the_same_outputs(fmu_dir, name, tmp_path):
    """What a user on another platform does: compile sources/ with fmpy's own helper (CMake)."""
    from fmpy.build import build_platform_binary

    unzipped = tmp_path / name
    shutil.copytree(extract(str(fmu_dir / f"{name}.fmu")), unzipped)
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, tmp_path / "build", cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    assert (unzipped / "binaries" / "linux64" / f"{name}.so").is_file()
    shipped = Instance(fmu_dir / f"{name}.fmu", START[name])
    rebuilt = Instance(fmu_dir / f"{name}.fmu", START[name], unzipped=str(unzipped))
    assert run(rebuilt, 200, DRIVEN[name]) == run(shipped, 200, DRIVEN[name])
