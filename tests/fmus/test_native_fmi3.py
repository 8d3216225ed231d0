"""The native FMUs over FMI 3.0 co-simulation (build/fmus/fmi3/NAME.fmu) as fmpy's FMU3Slave sees
them: the same C model and core as the FMI 2.0 build, so the same outputs bit for bit, the same
refusals and messages, FMU states that replay, binaries that rebuild from sources/ and need no
Python; every misuse an fmi3Error with a log line."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from collections.abc import Callable
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import numpy as np
import pytest
from fmi_host import FMICallException, Instance, Instance3
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.validation import validate_fmu
from hypothesis import given, seed, settings
from hypothesis import strategies as st
from test_native_cpg import CALM, HOPF_INPUTS, NACPG_INPUTS, values
from test_native_fmi import DRIVEN, NAMES, START, check_misuse, check_refusals, check_replay, outputs_of, run

pytestmark = pytest.mark.integration

EXAMPLES = max(settings.default.max_examples // 8, 1)  # 12 by default; HYPOTHESIS_PROFILE=long: 375
TICKS = 200  # communication steps of one example


@pytest.fixture(scope="module")
def folders(fmu_dir) -> dict[tuple[str, str], str]:
    """Each FMU extracted once for the module, by (version, name)."""
    return {(version, name): extract(str(path(fmu_dir, version, name))) for version in ("2.0", "3.0")
            for name in NAMES}


def path(fmu_dir: Path, version: str, name: str) -> Path:
    return fmu_dir / "fmi3" / f"{name}.fmu" if version == "3.0" else fmu_dir / f"{name}.fmu"


@pytest.fixture(params=NAMES)
def name(request) -> str:
    return request.param


def twins(fmu_dir, folders, name: str, start: dict) -> tuple[Instance, Instance3]:
    """An FMI 2.0 and an FMI 3.0 instance of the native `name`, with the same start values."""
    return (Instance(path(fmu_dir, "2.0", name), start, unzipped=folders["2.0", name]),
            Instance3(path(fmu_dir, "3.0", name), start, unzipped=folders["3.0", name]))


def test_fmpy_validate_finds_no_problem(fmu_dir, name):
    assert validate_fmu(str(path(fmu_dir, "3.0", name))) == []


def test_same_variables_as_the_fmi2_build_and_a_time(fmu_dir, name):
    fmi2, fmi3 = (read_model_description(str(path(fmu_dir, version, name))) for version in ("2.0", "3.0"))

    def interface(description):
        return [(v.name, v.valueReference, {"Real": "Float64"}.get(v.type, v.type), v.causality, v.variability,
                 v.start, v.unit, v.min, v.max, v.description) for v in description.modelVariables]

    time, *variables = interface(fmi3)
    assert variables == interface(fmi2)
    assert time[:5] == ("time", 1 + max(v.valueReference for v in fmi2.modelVariables), "Float64", "independent",
                        "continuous")
    assert [u.variable.valueReference for u in fmi3.outputs] == [v.valueReference for v in fmi2.modelVariables
                                                         if v.causality == "output"]
    assert [u.variable.valueReference for u in fmi3.initialUnknowns] == [u.variable.valueReference
                                                                for u in fmi2.initialUnknowns]
    with zipfile.ZipFile(path(fmu_dir, "3.0", name)) as archive:
        cosim = ElementTree.fromstring(archive.read("modelDescription.xml")).find("CoSimulation").attrib
    assert {key: cosim[key] for key in ("modelIdentifier", "canGetAndSetFMUState", "canSerializeFMUState",
                                        "hasEventMode", "providesIntermediateUpdate", "fixedInternalStepSize")} == {
        "modelIdentifier": name, "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
        "hasEventMode": "false", "providesIntermediateUpdate": "false", "fixedInternalStepSize": "0.01"}
    assert fmi3.fmiVersion == "3.0" and fmi3.instantiationToken not in (fmi2.guid, None)
    assert fmi3.defaultExperiment.stepSize == "0.01"


@pytest.mark.parametrize("scheme", ["precise", "paper"])
@seed(3)
@settings(max_examples=EXAMPLES, deadline=None)
@given(data=st.data())
def test_nacpg_gives_the_fmi2_outputs_bit_for_bit(fmu_dir, folders, scheme, data):
    lockstep(fmu_dir, folders, "NACPG", {"scheme": scheme}, data, {name: values(name) for name in NACPG_INPUTS})


@seed(4)
@settings(max_examples=EXAMPLES, deadline=None)
@given(data=st.data())
def test_hopf_gives_the_fmi2_outputs_bit_for_bit(fmu_dir, folders, data):
    lockstep(fmu_dir, folders, "HopfCPG", {}, data, {name: values(name, CALM) for name in HOPF_INPUTS})


@seed(5)
@settings(max_examples=EXAMPLES, deadline=None)
@given(data=st.data())
def test_fish_gives_the_fmi2_outputs_bit_for_bit(fmu_dir, folders, data):
    commands = {f"theta_cmd_{k}": st.floats(-0.8, 0.8) for k in range(1, 5)}
    lockstep(fmu_dir, folders, "RoboticFish", {"head.mass": data.draw(st.floats(0.5, 3.0))}, data, commands)


def lockstep(fmu_dir, folders, name: str, start: dict, data, inputs: dict[str, st.SearchStrategy]) -> None:
    """Both builds from the same start, stepped by 1 to 5 updates a tick, through the same input
    changes at random ticks; every output after every tick, and every outcome, the same."""
    changes = data.draw(st.lists(st.tuples(st.integers(0, TICKS - 1), st.sampled_from(sorted(inputs))),
                                 max_size=12))
    changes = sorted((tick, variable, data.draw(inputs[variable])) for tick, variable in changes)
    sizes = data.draw(st.lists(st.sampled_from((0.01, 0.02, 0.03, 0.05)), min_size=1, max_size=4))
    pair = twins(fmu_dir, folders, name, start)
    names = outputs_of(pair[0])
    for tick in range(TICKS):
        for instance in pair:
            for variable, value in ((v, x) for t, v, x in changes if t == tick):
                instance.set(variable, value)
        outcomes = [attempt(instance.step, sizes[tick % len(sizes)]) for instance in pair]
        assert outcomes[0] == outcomes[1]
        assert pair[0].get(*names) == pair[1].get(*names)
        if outcomes[0]:  # a diverging Hopf run: both refused the step alike
            break
    for instance in pair:
        instance.slave.freeInstance()


def attempt(call, *arguments) -> str | None:
    """None, or the status a failed FMI call raised (the function names differ by version)."""
    try:
        call(*arguments)
    except FMICallException as failure:
        return str(failure).rpartition(" with ")[2]
    return None


@pytest.mark.parametrize("started", [True, False])
def test_simulate_fmu_gives_the_fmi2_results(fmu_dir, name, started):
    start = (dict(START[name], scheme="paper", topology="fully_connected") if name == "NACPG" else START[name]
             ) if started else {}
    results = [simulate_fmu(str(path(fmu_dir, version, name)), stop_time=3.0, start_values=start)
               for version in ("2.0", "3.0")]
    assert results[0].dtype.names == results[1].dtype.names and len(results[0]) == 301
    for column in results[0].dtype.names:
        assert np.array_equal(results[0][column], results[1][column]), column


def nacpg3(fmu_dir, folders) -> Instance3:
    return Instance3(path(fmu_dir, "3.0", "NACPG"), START["NACPG"], unzipped=folders["3.0", "NACPG"])


def test_a_refused_value_is_an_error_of_the_set_call_and_changes_nothing(fmu_dir, folders):
    check_refusals(nacpg3(fmu_dir, folders), nacpg3(fmu_dir, folders), "fmi3SetFloat64")


@pytest.mark.parametrize("misuse, expected", [
    (lambda i: i.slave.setFloat64([i.refs["theta_1"]], [0.1]), "theta_1 cannot be set: it is not an input"),
    (lambda i: i.slave.setFloat64([i.refs["time"]], [0.1]), "time cannot be set: it is not an input"),
    (lambda i: i.slave.setFloat64([999], [0.1]), "fmi3SetFloat64: unknown value reference 999"),
    (lambda i: i.slave.getFloat64([999]), "fmi3GetFloat64: unknown value reference 999"),
    (lambda i: i.slave.getFloat64([i.refs["A_1"]], nValues=2), "nValues = 2 for 1 value references"),
    (lambda i: i.slave.setInt32([i.refs["A_1"]], [1]), "fmi3SetInt32: value reference 1 is A_1, of type Float64, "
                                                       "not Int32"),
    (lambda i: i.slave.getUInt64([i.refs["omega"]]), "is omega, of type Float64, not UInt64"),
    (lambda i: i.slave.getFloat32([i.refs["omega"]]), "is omega, of type Float64, not Float32"),
    (lambda i: i.slave.setBoolean([i.refs["omega"]], [True]), "is omega, of type Float64, not Boolean"),
    (lambda i: i.slave.getString([i.refs["A_1"]]), "is A_1, of type Float64, not String"),
    (lambda i: i.slave.getBinary([i.refs["A_1"]]), "is A_1, of type Float64, not Binary"),
    (lambda i: i.slave.setFloat64([i.refs["alpha"]], [20.0]), "alpha cannot be set: it is fixed after init"),
    (lambda i: i.slave.setString([i.refs["scheme"]], ["paper"]), "scheme cannot be set: it is fixed"),
    (lambda i: i.slave.enterInitializationMode(), "called in step mode; it belongs in instantiated"),
    (lambda i: i.slave.doStep(0.1, 0.0), "communication step 0.0 s at t = 0.1 s is not a positive, finite"),
    (lambda i: i.slave.doStep(0.1, -0.01), "communication step -0.01 s at t = 0.1 s is not a positive, finite"),
    (lambda i: i.slave.doStep(0.11, 0.01), "currentCommunicationPoint = 0.11 s, but the instance is at"),
    (lambda i: i.slave.enterEventMode(), "fmi3EnterEventMode: not supported"),
    (lambda i: i.slave.enterStepMode(), "fmi3EnterStepMode: not supported"),
    (lambda i: i.slave.getOutputDerivatives([i.refs["theta_1"]], [1]), "not supported"),
    (lambda i: i.slave.getDirectionalDerivative([i.refs["theta_1"]], [i.refs["A_1"]], [1.0]), "not supported"),
    (lambda i: i.slave.enterConfigurationMode(), "not supported"),
    (lambda i: i.slave.updateDiscreteStates(), "not supported"),
])
def test_an_illegal_call_is_an_error_with_a_log_line_and_the_instance_goes_on(fmu_dir, folders, misuse, expected):
    instance = nacpg3(fmu_dir, folders)
    check_misuse(instance, nacpg3(fmu_dir, folders), misuse, expected)
    assert instance.get("time") == [0.4]  # 10 steps before, 30 after


def sink() -> tuple[list[tuple[int, str]], Callable]:
    """A log and an FMI 3.0 logger that fills it."""
    messages = []
    return messages, lambda _environment, status, _category, text: messages.append((status, text.decode()))


def slave(fmu_dir, folders, name="RoboticFish", cls=FMU3Slave, **overrides):
    description = read_model_description(str(path(fmu_dir, "3.0", name)))
    arguments = dict(guid=description.guid, unzipDirectory=folders["3.0", name], modelIdentifier=name,
                     instanceName="fish")
    return cls(**{**arguments, **overrides})


def test_calls_out_of_order_are_errors(fmu_dir, folders):
    messages, logger = sink()
    fish = slave(fmu_dir, folders)
    fish.instantiate(logMessage=logger)
    for premature in (lambda: fish.doStep(0.0, 0.01), fish.exitInitializationMode, fish.terminate):
        with pytest.raises(FMICallException, match="status 3"):
            premature()
    fish.enterInitializationMode(startTime=0.5, stopTime=1.0)
    fish.exitInitializationMode()
    fish.doStep(0.5, 0.01)
    time, *_ = read_model_description(folders["3.0", "RoboticFish"]).modelVariables
    assert time.name == "time" and fish.getFloat64([time.valueReference]) == [0.51]
    fish.terminate()
    with pytest.raises(FMICallException, match="status 3"):
        fish.doStep(0.51, 0.01)
    assert [status for status, _ in messages] == [3] * 4
    assert "fmi3DoStep: called in instantiated" in messages[0][1] and "called in terminated" in messages[3][1]
    fish.reset()  # and a reset instance runs again, from the start
    fish.enterInitializationMode(startTime=0.0)
    fish.exitInitializationMode()
    fish.doStep(0.0, 0.01)
    fish.terminate()
    fish.freeInstance()


@pytest.mark.parametrize("kind, arguments, expected", [
    (FMU3Slave, {"eventModeUsed": True}, "eventModeUsed = true, but RoboticFish has no event mode"),
    (FMU3Slave, {"requiredIntermediateVariables": [0]}, "provides no intermediate update"),
    (FMU3Model, {}, "fmi3InstantiateModelExchange: RoboticFish is a co-simulation FMU only"),
    ("token", {}, "the GUID is not this FMU's"),
])
def test_what_the_fmu_cannot_honour_is_refused_at_instantiation(fmu_dir, folders, kind, arguments, expected):
    messages, logger = sink()
    fish = slave(fmu_dir, folders, guid="{not-this-one}") if kind == "token" else slave(fmu_dir, folders, cls=kind)
    with pytest.raises(Exception, match="instantiate"):
        fish.instantiate(logMessage=logger, **arguments)
    assert messages == [(3, messages[0][1])] and expected in messages[0][1]


def test_early_return_allowed_is_accepted_and_never_used(fmu_dir, folders):
    fish = slave(fmu_dir, folders)
    fish.instantiate(earlyReturnAllowed=True)
    fish.enterInitializationMode()
    fish.exitInitializationMode()
    assert fish.doStep(0.0, 0.05) == (False, False, False, 0.05)
    fish.freeInstance()


def test_a_saved_state_serializes_and_runs_on_in_another_instance(fmu_dir, folders, name):
    instance = Instance3(path(fmu_dir, "3.0", name), START[name], unzipped=folders["3.0", name])
    data = check_replay(instance, Instance3(path(fmu_dir, "3.0", name), unzipped=folders["3.0", name]),
                        DRIVEN[name])
    fmi2 = Instance(path(fmu_dir, "2.0", name), unzipped=folders["2.0", name])  # another build's GUID
    with pytest.raises(FMICallException, match="status 3"):
        fmi2.slave.deSerializeFMUstate(data)
    assert "not a state saved by this FMU" in fmi2.messages[-1][1]


def test_the_binary_needs_no_python(fmu_dir, folders, name):
    with zipfile.ZipFile(path(fmu_dir, "3.0", name)) as archive:
        binaries = [entry for entry in archive.namelist() if entry.startswith("binaries/")]
        sources = {entry for entry in archive.namelist() if entry.startswith("sources/")}
    assert f"binaries/x86_64-linux/{name}.so" in binaries  # beside the other platforms' (test_platforms.py)
    assert {"sources/fmi3_wrapper.c", "sources/fmu_core.c", "sources/variables.c",
            "sources/buildDescription.xml"} <= sources and "sources/fmi2_wrapper.c" not in sources
    library = Path(folders["3.0", name]) / f"binaries/x86_64-linux/{name}.so"
    needed = subprocess.run(["readelf", "-d", library], capture_output=True, text=True, check=True).stdout
    undefined = subprocess.run(["nm", "-D", "--undefined-only", library], capture_output=True, text=True,
                               check=True).stdout
    exported = subprocess.run(["nm", "-D", "--defined-only", library], capture_output=True, text=True,
                              check=True).stdout.split()[2::3]
    assert "python" not in needed.lower() and " Py" not in undefined and "_Py" not in undefined
    header = (Path(fmpy.__file__).parent / "c-code" / "fmi3Functions.h").read_text()
    assert {symbol for symbol in exported if not symbol.startswith("_")} == set(
        re.findall(r"fmi3FullName\((fmi3\w+)\)", header))  # every function of FMI 3.0, nothing else


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy's compile helper needs CMake")
def test_the_binary_rebuilt_from_sources_gives_the_same_outputs(fmu_dir, folders, name, tmp_path):
    """What a user on another platform does: compile sources/ by its buildDescription.xml with
    fmpy's own helper (CMake)."""
    from fmpy.build import build_platform_binary

    unzipped = tmp_path / name
    shutil.copytree(folders["3.0", name], unzipped)
    shutil.rmtree(unzipped / "binaries")
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipped, tmp_path / "build", cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
    assert (unzipped / "binaries" / "x86_64-linux" / f"{name}.so").is_file()
    shipped = Instance3(path(fmu_dir, "3.0", name), START[name], unzipped=folders["3.0", name])
    rebuilt = Instance3(path(fmu_dir, "3.0", name), START[name], unzipped=str(unzipped))
    assert run(rebuilt, 200, DRIVEN[name]) == run(shipped, 200, DRIVEN[name])
