"""Crafted FMU states and a freed instance, against the native FMUs over FMI 2.0 and 3.0: a state
handed back (deserialize, set) is checked as a set call is, so a state copied from a real one with
one field out of range is refused naming the field and the value, and the instance goes on as it
was; a second fmi2FreeInstance / fmi3FreeInstance does nothing.

The crafted fields are found, not assumed: a state of the same instance with one value changed is
compared with the original, and the first bytes that differ are the changed field (struct model
stores its values before what is derived from them)."""

from __future__ import annotations

import ctypes
import math
import shutil
import struct
import subprocess
from pathlib import Path

import fmpy
import pytest
from fmi_host import FMICallException, Instance, Instance3
from fmpy import extract
from test_native_hosts import MEMCHECK

from nacpg_cosim.orchestration.errors import FmiStatus

pytestmark = pytest.mark.integration

NAN = struct.pack("<d", math.nan)


@pytest.fixture(scope="module", params=["2.0", "3.0"])
def version(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def folders(fmu_dir, version) -> dict[str, str]:
    return {name: extract(str(fmu_path(fmu_dir, version, name)))
            for name in ("NACPG", "HopfCPG", "RoboticFish", "HeadingController")}


def fmu_path(fmu_dir, version: str, name: str):
    return fmu_dir / "fmi3" / f"{name}.fmu" if version == "3.0" else fmu_dir / f"{name}.fmu"


def instance_of(fmu_dir, folders, version: str, name: str, start: dict | None = None,
                initialize: bool = True) -> Instance:
    kind = Instance3 if version == "3.0" else Instance
    return kind(fmu_path(fmu_dir, version, name), start, unzipped=folders[name], initialize=initialize)


def state_bytes(instance: Instance) -> bytes:
    get, serialize, *_, free = (getattr(instance.slave, call) for call in instance.STATE_CALLS)
    state = get()
    data = bytes(serialize(state))
    free(state)
    return data


def first_difference(a: bytes, b: bytes, width: int) -> int:
    """The offset of the `width`-aligned field where `a` and `b` first differ."""
    assert len(a) == len(b)
    index = next(i for i in range(len(a)) if a[i] != b[i])
    return index - index % width


def crafted(fmu_dir, folders, version, name, start: dict, changed: dict, width: int, value: bytes,
            initialize: bool = False) -> bytes:
    """A state of `name` set up with `start`, with the field that `changed` alters overwritten by `value`."""
    plain = state_bytes(instance_of(fmu_dir, folders, version, name, start, initialize=initialize))
    other = state_bytes(instance_of(fmu_dir, folders, version, name, {**start, **changed}, initialize=initialize))
    offset = first_difference(plain, other, width)
    return plain[:offset] + value + plain[offset + width:]


def check_refused(instance: Instance, data: bytes, expected: str) -> None:
    """`data` is refused by deserialize with an error naming `expected`; the instance's outputs are
    as they were, and it steps on to finite outputs."""
    names = [v.name for v in instance.description.modelVariables if v.causality == "output"]
    before = instance.get(*names)
    logged = len(instance.messages)
    with pytest.raises(FMICallException, match="status 3"):
        getattr(instance.slave, instance.STATE_CALLS[2])(data)
    errors = [text for status, text in instance.messages[logged:] if status == FmiStatus.Error]
    assert errors and "the state is refused, nothing changed" in errors[0] and expected in errors[0], errors
    assert instance.get(*names) == before
    instance.step()
    assert all(math.isfinite(value) for value in instance.get(*names))


@pytest.mark.parametrize("field, choices, value, expected", [
    ("scheme", ("precise", "paper"), 7, "scheme = 7 is not 0 ('precise') or 1 ('paper')"),
    ("topology", ("chain", "fully_connected"), -1, "topology = -1 is not 0 ('chain')"),
    ("start_from_rest", (True, False), 2, "start_from_rest = 2 is not a Boolean"),
])
def test_a_state_with_an_enumeration_or_boolean_out_of_range_is_refused(fmu_dir, folders, version, field, choices,
                                                                        value, expected):
    """These once crashed the next fmi2GetString (an array indexed by the scheme)."""
    data = crafted(fmu_dir, folders, version, "NACPG", {field: choices[0]}, {field: choices[1]}, 4,
                   struct.pack("<i", value))
    instance = instance_of(fmu_dir, folders, version, "NACPG", {"A_1": 0.3})
    check_refused(instance, data, expected)
    assert getattr(instance.slave, "getString")([instance.refs["scheme"]]) in ([b"precise"], ["precise"])


@pytest.mark.parametrize("name, start, changed, value, expected", [
    ("NACPG", {"A_1": 0.2}, {"A_1": 0.3}, NAN, "A_1 = nan: not finite"),
    ("HopfCPG", {"omega": 3.0}, {"omega": 4.0}, NAN, "omega = nan: not finite"),
    ("RoboticFish", {"theta_cmd_2": 0.1}, {"theta_cmd_2": 0.2}, NAN, "theta_cmd_2 = nan: not finite"),
    ("NACPG", {"h": 2.0}, {"h": 3.0}, struct.pack("<d", -1.0), "h = -1.0: must be >= 0.0"),
    ("NACPG", {"alpha": 30.0}, {"alpha": 20.0}, struct.pack("<d", 0.0), "alpha = 0 must be > 0"),
    ("NACPG", {"h_a_1": 0.5}, {"h_a_1": 0.6}, struct.pack("<d", 1.0), "h_a_1 = 1 must be < 1"),
    ("RoboticFish", {"head.mass": 1.4}, {"head.mass": 1.5}, struct.pack("<d", 0.0),
     "head.mass = 0.0 must be a finite number > 0"),
    ("RoboticFish", {"head.joint_offset": 0.1}, {"head.joint_offset": 0.11}, struct.pack("<d", 0.3),
     "head.joint_offset = 0.3 must be shorter than head.length = 0.25"),
    ("HeadingController", {"psi": 0.1}, {"psi": 0.2}, NAN, "psi = nan: not finite"),
    ("HeadingController", {"b_max": 0.3}, {"b_max": 0.4}, struct.pack("<d", 0.0), "b_max = 0.0 must be > 0"),
    ("HeadingController", {"waypoints": 2.0}, {"waypoints": 3.0}, struct.pack("<d", 2.5),
     "waypoints = 2.5 must be a whole number"),
])
def test_a_state_with_a_value_no_setter_accepts_is_refused(fmu_dir, folders, version, name, start, changed, value,
                                                          expected):
    """NaN inputs, parameters out of their declared range, open intervals and rules between
    parameters: what the setters refuse, a restored state cannot bring in."""
    data = crafted(fmu_dir, folders, version, name, start, changed, 8, value)
    check_refused(instance_of(fmu_dir, folders, version, name), data, expected)


def header_field(data: bytes, guid: str) -> int:
    """The offset of the phase, the int after the header's 64-byte GUID."""
    return data.index(guid.encode()) + 64


@pytest.mark.parametrize("phase, expected", [(4, "phase = 4 is not a phase"), (-1, "phase = -1 is not a phase")])
def test_a_state_with_a_phase_out_of_range_is_refused(fmu_dir, folders, version, phase, expected):
    instance = instance_of(fmu_dir, folders, version, "HopfCPG")
    data = state_bytes(instance)
    at = header_field(data, instance.description.guid)
    check_refused(instance, data[:at] + struct.pack("<i", phase) + data[at + 4:], expected)


@pytest.mark.parametrize("steps, expected", [(-5, "steps = -5 is not a step count"),
                                             (2**62, f"steps = {2**62} is not a step count")])
def test_a_state_with_a_step_count_out_of_range_is_refused(fmu_dir, folders, version, steps, expected):
    instance = instance_of(fmu_dir, folders, version, "HopfCPG")
    for _ in range(37):
        instance.step()
    data = state_bytes(instance)
    start = header_field(data, instance.description.guid)
    at = data.index(struct.pack("<q", 37), start)  # the header's step count, after the GUID
    check_refused(instance, data[:at] + struct.pack("<q", steps) + data[at + 8:], expected)


@pytest.mark.parametrize("time, expected", [(math.nan, "time = nan s is not within a base step of tick 37"),
                                           (0.5, "time = 0.5 s is not within a base step of tick 37")])
def test_a_state_whose_time_is_off_its_tick_count_is_refused(fmu_dir, folders, version, time, expected):
    """The instance's time (between ticks after a step that is not a whole multiple) must lie
    within a base step of its tick count, 37 ticks = 0.37 s here."""
    instance = instance_of(fmu_dir, folders, version, "HopfCPG")
    for _ in range(37):
        instance.step()
    data = state_bytes(instance)
    start = header_field(data, instance.description.guid)
    at = data.index(struct.pack("<q", 37), start) + 8  # the time follows the step count
    assert struct.unpack("<d", data[at:at + 8])[0] == pytest.approx(0.37)
    check_refused(instance, data[:at] + struct.pack("<d", time) + data[at + 8:], expected)


def test_a_real_state_still_travels_after_the_checks(fmu_dir, folders, version):
    """Every FMU's state after steps, inputs changed on the way (including a paper-scheme NACPG with
    an amplitude rescaled), passes the checks in another instance."""
    for name, start, driven in (("NACPG", {"scheme": "paper", "topology": "fully_connected", "h_a_2": -0.4},
                                 "A_3"), ("HopfCPG", {"dphi_1": 0.5}, "A_2"), ("RoboticFish", {"head.mass": 1.6},
                                                                              "theta_cmd_1"),
                                ("HeadingController", {"window": 0.25, "k_i": 1.0}, "psi")):
        instance = instance_of(fmu_dir, folders, version, name, start)
        for k in range(60):
            if k % 20 == 0:
                instance.set(driven, 0.05 + 0.1 * (k // 20))
            instance.step()
        data = state_bytes(instance)
        other = instance_of(fmu_dir, folders, version, name)
        state = getattr(other.slave, other.STATE_CALLS[2])(data)
        getattr(other.slave, other.STATE_CALLS[3])(state)
        names = [v.name for v in other.description.modelVariables if v.causality == "output"]
        assert other.get(*names) == instance.get(*names)


def test_freeing_an_instance_twice_is_harmless(fmu_dir, folders, version):
    """The second free, and a call on the freed instance (while the host has not reused its
    memory), find the instance's magic cleared and do nothing: a second free once crashed."""
    instance = instance_of(fmu_dir, folders, version, "NACPG")
    slave, prefix = instance.slave, "fmi3" if version == "3.0" else "fmi2"
    free = getattr(slave, f"{prefix}FreeInstance")
    free(slave.component)
    free(slave.component)
    with pytest.raises(FMICallException, match="status 3"):
        getattr(slave, f"{prefix}Terminate")(slave.component)
    slave.freeLibrary()


def test_a_crafted_state_handed_to_set_is_refused_too(fmu_dir, folders, version):
    """A host that writes into a state object (opaque to it, but memory all the same) reaches
    setFMUstate without deserialize: the same checks run there."""
    data = crafted(fmu_dir, folders, version, "NACPG", {"scheme": "precise"}, {"scheme": "paper"}, 4,
                   struct.pack("<i", 9))
    instance = instance_of(fmu_dir, folders, version, "NACPG")
    get, _, _, restore, free = (getattr(instance.slave, call) for call in instance.STATE_CALLS)
    state = get()
    ctypes.memmove(state, data, len(data))
    logged = len(instance.messages)
    with pytest.raises(FMICallException, match="status 3"):
        restore(state)
    assert "scheme = 9 is not 0" in instance.messages[logged][1]
    free(state)
    instance.step()


@pytest.mark.skipif(shutil.which("valgrind") is None or shutil.which("gcc") is None,
                    reason="needs valgrind and a C compiler")
def test_memcheck_finds_no_error_while_states_are_checked(fmu_dir, tmp_path):
    """A plain C host (native_host/state_host.c) hands the FMI 3.0 NACPG a real state and two
    crafted ones under valgrind's memcheck: the crafted are refused, the real one steps on, and
    memcheck finds nothing."""
    folder = extract(str(fmu_path(fmu_dir, "3.0", "NACPG")))
    folders = {"NACPG": folder}
    instance = instance_of(fmu_dir, folders, "3.0", "NACPG", {"A_1": 0.3})
    for _ in range(20):
        instance.step()
    states = {"real": state_bytes(instance),
              "scheme": crafted(fmu_dir, folders, "3.0", "NACPG", {"scheme": "precise"}, {"scheme": "paper"}, 4,
                                struct.pack("<i", 7)),
              "nan": crafted(fmu_dir, folders, "3.0", "NACPG", {"A_1": 0.2}, {"A_1": 0.3}, 8, NAN)}
    for name, data in states.items():
        (tmp_path / name).write_bytes(data)
    saved_at = instance.time
    instance.step()  # what the host's step from the real state must give
    host = tmp_path / "state_host"
    subprocess.run(["gcc", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    "-o", str(host), str(Path(__file__).with_name("native_host") / "state_host.c"), "-ldl"],
                   check=True)
    library = Path(folder) / "binaries" / "x86_64-linux" / "NACPG.so"
    result = subprocess.run([*MEMCHECK, str(host), str(library), instance.description.guid,
                             str(Path(folder) / "resources") + "/", repr(saved_at),
                             str(instance.refs["theta_1"]), *(str(tmp_path / name) for name in states)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr
    real, scheme, nan = (line.split() for line in result.stdout.splitlines())
    assert real[:3] == ["0", "0", "0"] and float(real[3]) == instance.get("theta_1")[0]
    assert scheme[0] == nan[0] == "3"
    assert "scheme = 7 is not 0" in result.stderr and "A_1 = nan: not finite" in result.stderr

