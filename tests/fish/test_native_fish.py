"""The native RoboticFish.fmu (components/fish_fmu/native/fish.c behind the FMI 2.0 wrapper) is the
Python fish without Python: bit for bit the compiled swimmer the pythonfmu slave runs, the numpy
reference to rounding, the same refusals and warnings, the same physics.

Tolerance against the numpy reference (fish.model): 1e-12 of each output's largest magnitude over
the run. The kernel evaluates the same equations, but the reference solves the head's 3x3 system
by LU (numpy.linalg.solve) where the kernel uses Cramer's rule, and sums some terms in another
order; over 40 random fish and command schedules of 200 steps (abrupt and clamped ones) the
largest such difference was 1.3e-13, so 1e-12 leaves a margin of 7 and still catches any change
of the equations. Against the compiled swimmer, which runs the same kernel.c, it is 0.
"""

from __future__ import annotations

import math
import shutil
import struct

import numpy as np
import pytest
from fish_physics_checks import assert_momentum_conserved, assert_work_balances_energy, momenta, record_states
from fmi_host import FMICallException, Instance
from fmpy import extract
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from nacpg_cosim.fish.model import OUTPUT_NAMES
from nacpg_cosim.fish.parameters import FishParameters, ParameterError, get_scalar, scalar_parameters, with_scalar
from nacpg_cosim.fish.simulation import PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, sinusoidal_gait
from nacpg_cosim.fish.swimmer import CompiledSwimmer, make_swimmer
from nacpg_cosim.orchestration.errors import FmiStatus

pytestmark = pytest.mark.integration

OUTPUTS = ("x", "y", "psi", "vx", "vy", "r", "u", "v", "theta_1", "theta_2", "theta_3", "theta_4",
           "tau_1", "tau_2", "tau_3", "tau_4", "power", "energy")
COLUMNS = [OUTPUT_NAMES.index("shaft_energy" if name == "energy" else name) for name in OUTPUTS]
PARAMETERS = [spec.name for spec in scalar_parameters()]
INPUTS = [f"theta_cmd_{k}" for k in range(1, 5)]
RELATIVE_TOLERANCE = 1e-12
"""Against the numpy reference, of each output's largest magnitude (see the module docstring)."""
GAIT = sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, 1.0)
IDEAL_FLUID = {name: 0.0 for name in ("drag.surge_coefficient", "drag.normal_coefficient",
                                      "drag.friction_coefficient", "drag.linear_damping",
                                      "fin.lift_slope", "fin.drag_minimum", "fin.drag_crossflow")}
"""Drag and lift off, set through the FMU: only the inviscid added-mass forces remain."""
LARGEST = {"compiled": 0.0, "reference": 0.0}
"""Largest differences seen, reported at the end of the module."""


@pytest.fixture(scope="session")
def native_fmu(fmu_dir):
    return fmu_dir / "RoboticFish.fmu"


@pytest.fixture(scope="session")
def unzipped(native_fmu):
    """One extraction for every instance of the module (hypothesis makes many)."""
    folder = extract(str(native_fmu))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="module", autouse=True)
def report_largest_differences(request):
    yield
    capture = request.config.pluginmanager.getplugin("capturemanager")
    with capture.global_and_fixture_disabled():  # printed even without -s
        print(f"\nnative fish: largest difference to the compiled swimmer {LARGEST['compiled']!r}, to the "
              f"numpy reference {LARGEST['reference']:.3g} of the output's magnitude (tolerance "
              f"{RELATIVE_TOLERANCE:g})")


def params_of(changes: dict[str, float]) -> FishParameters:
    params = FishParameters()
    for name, value in changes.items():
        params = with_scalar(params, name, value)
    return params


# -- the native FMU against the Python slave's logic on a swimmer -------------------------------------


def run_native(fmu, unzipped, changes, schedule):
    """Outputs after exit initialization and after each step, and the warnings logged.

    ``schedule`` is a list of (command, base steps): the first command is a start value, each
    further one is set before a doStep of that many base steps."""
    (first, _), rest = schedule[0], schedule[1:]
    fish = Instance(fmu, start={**changes, **dict(zip(INPUTS, first))}, unzipped=unzipped)
    rows = [fish.get(*OUTPUTS)]
    for command, count in rest:
        for name, angle in zip(INPUTS, command):
            fish.set(name, angle)
        fish.step(count * 0.01)
        rows.append(fish.get(*OUTPUTS))
    warnings = [text for status, text in fish.messages if status == FmiStatus.Warning]
    fish.close()
    return np.array(rows), warnings


def run_swimmer(changes, schedule, compiled):
    """The same through fish_slave.RoboticFish's calls, without pythonfmu: parameters by with_scalar,
    commands limited by set_command (the first clamping warned of once), then refresh or advance."""
    swimmer = make_swimmer(params_of(changes), 0.01, 4, compiled=compiled)
    assert isinstance(swimmer, CompiledSwimmer) == compiled
    rows, warnings = [], []
    for n, (command, count) in enumerate(schedule):
        if swimmer.set_command(command) and not warnings:
            warnings.append(f"theta_cmd = {list(command)!r} rad exceeds the servo limits; clamped to "
                            f"{swimmer.command[:]!r} (logged once)")
        swimmer.refresh() if n == 0 else swimmer.advance(count)
        rows.append([swimmer.output[column] for column in COLUMNS])
    return np.array(rows), warnings


def command_schedule(seed: int, kind: str, amplitude: float, steps: int):
    """Seeded commands, up to 2 rad (far beyond the 60 degree and 90 degree sum limits): a
    travelling sine, random jumps held for a while, or a new random command every step; one
    doStep in ten covers 2-4 base steps."""
    rng = np.random.default_rng(seed)
    schedule, command = [], [0.0] * 4
    for n in range(steps):
        if kind == "sine":
            command = [amplitude * math.sin(2 * math.pi * 1.3 * n * 0.01 - 0.6 * k) for k in range(4)]
        elif kind == "noise" or rng.random() < 0.08:
            command = [float(value) for value in rng.uniform(-amplitude, amplitude, 4)]
        schedule.append((command, 1 if rng.random() < 0.9 else int(rng.integers(2, 5))))
    return schedule


def scaled(name: str, scale: float) -> float:
    default = get_scalar(FishParameters(), name)
    if name.startswith("initial."):
        return 0.4 * (scale - 1.0) * (1.0 if name != "initial.psi" else math.pi)
    return default * scale if default else 0.05 * (scale - 0.5)


fish_changes = st.dictionaries(st.sampled_from(PARAMETERS), st.floats(0.5, 1.5), max_size=8).map(
    lambda scales: {name: scaled(name, scale) for name, scale in scales.items()})
schedules = st.tuples(st.integers(0, 2**32 - 1), st.sampled_from(["sine", "jumps", "noise"]),
                      st.floats(0.05, 2.0))


def valid(changes):
    try:
        params_of(changes)
    except ParameterError:
        return False
    return True


@settings(max_examples=30, deadline=None)
@given(changes=fish_changes, schedule=schedules)
def test_native_fmu_equals_the_compiled_swimmer_bit_for_bit(native_fmu, unzipped, changes, schedule):
    assume(valid(changes))
    commands = command_schedule(*schedule, steps=150)
    native, native_warnings = run_native(native_fmu, unzipped, changes, commands)
    python, python_warnings = run_swimmer(changes, commands, compiled=True)
    LARGEST["compiled"] = max(LARGEST["compiled"], float(np.abs(native - python).max()))
    assert np.array_equal(native, python)
    assert native_warnings == python_warnings  # the first clamping, word for word, once


@settings(max_examples=6, deadline=None)
@given(changes=fish_changes, schedule=schedules)
def test_native_fmu_equals_the_numpy_reference_to_rounding(native_fmu, unzipped, changes, schedule):
    assume(valid(changes))
    commands = command_schedule(*schedule, steps=40)  # the reference takes 10 ms a step
    native, _ = run_native(native_fmu, unzipped, changes, commands)
    reference, _ = run_swimmer(changes, commands, compiled=False)
    magnitude = np.abs(reference).max(axis=0)
    relative = (np.abs(native - reference) / np.where(magnitude > 0, magnitude, 1.0)).max()
    LARGEST["reference"] = max(LARGEST["reference"], float(relative))
    print(f"largest difference to the numpy reference: {relative:.3g} of the output's magnitude")
    assert relative <= RELATIVE_TOLERANCE


def test_native_fmu_equals_the_pythonfmu_slave(native_fmu, unzipped, fmu_dir):
    commands = command_schedule(7, "jumps", 1.5, steps=100)
    native, native_warnings = run_native(native_fmu, unzipped, {"initial.surge_speed": 0.2}, commands)
    python, python_warnings = run_native(fmu_dir / "python" / "RoboticFish.fmu", None,
                                         {"initial.surge_speed": 0.2}, commands)
    assert np.array_equal(native, python)
    assert len(native_warnings) == 1 and native_warnings == python_warnings


# -- refusals ----------------------------------------------------------------------------------------


def python_reason(name: str, value: float) -> str:
    """What fish_slave.RoboticFish._set_parameter says of a refused value."""
    with pytest.raises(ParameterError) as caught:
        with_scalar(FishParameters(), name, value)
    error = caught.value
    return error.reason if error.name == name else str(error)


def initializing(fmu, unzipped) -> Instance:
    """An instance with the default values, in initialization mode, where parameters may change."""
    fish = Instance(fmu, unzipped=unzipped)
    fish.slave.reset()
    fish.slave.setupExperiment(startTime=0.0)
    fish.slave.enterInitializationMode()
    return fish


@pytest.mark.parametrize("name, value", [
    ("head.mass", -1.0), ("link_3.length", 0.0), ("drag.linear_damping", -0.5),
    ("fin.lift_slope", -1e-3), ("servo.angle_limit", 4.0), ("servo.summed_angle_limit", 0.0),
    ("head.joint_offset", 0.3), ("head.length", 0.1), ("servo.angle_limit", 0.3),
    ("fin.area", -0.0),
])
def test_invalid_parameters_are_refused_as_the_python_slave_refuses_them(native_fmu, unzipped, name, value):
    fish = initializing(native_fmu, unzipped)
    before = fish.get(*OUTPUTS, *PARAMETERS)
    logged = fish.refuse(name, value)
    assert logged.endswith(f"refused, nothing changed: {python_reason(name, value)}"), logged
    assert fish.get(*OUTPUTS, *PARAMETERS) == before
    fish.slave.exitInitializationMode()
    fish.close()


def test_parameters_the_kernel_cannot_evaluate_are_refused(native_fmu, unzipped):
    fish = initializing(native_fmu, unzipped)
    before = fish.get(*OUTPUTS, *PARAMETERS)
    # Valid for FishParameters, but the masses overflow (tests/fish/test_fish_fmu.py: both flavours).
    assert fish.refuse("fluid.density", 1e308).endswith(
        "refused, nothing changed: the fish kernel failed (too many strip points or a singular mass matrix)")
    assert fish.get(*OUTPUTS, *PARAMETERS) == before
    fish.slave.exitInitializationMode()
    fish.close()


def test_a_kernel_failure_discards_the_step_and_changes_nothing(native_fmu, unzipped):
    # A servo far too stiff for the 2.5 ms RK4 sub-step overflows within the first step.
    fish = Instance(native_fmu, start={"servo.natural_frequency": 1e5, "servo.rate_limit": 1e6,
                                       "theta_cmd_1": 0.5}, unzipped=unzipped)
    before = model_arrays(fish)
    with pytest.raises(FMICallException) as caught:
        fish.step()
    assert caught.value.status == FmiStatus.Discard
    after = model_arrays(fish)
    assert all(np.array_equal(before[name], after[name]) for name in MODEL_LAYOUT)
    assert any("the fish kernel failed" in text and "the step is refused" in text for _, text in fish.messages)
    fish.close()


def test_a_parameter_change_restarts_from_the_new_initial_state(native_fmu, unzipped):
    fish = Instance(native_fmu, start={"initial.surge_speed": 0.3, "initial.psi": 0.5}, unzipped=unzipped)
    assert fish.get("vx", "vy", "psi", "x") == [0.3 * math.cos(0.5), 0.3 * math.sin(0.5), 0.5, 0.0]
    fish.close()


# -- the FMU state -----------------------------------------------------------------------------------

MODEL_LAYOUT = {"parameters": len(PARAMETERS), "packed": 132, "state": 16, "held": 4, "commands": 4,
                "outputs": len(OUTPUT_NAMES)}
"""struct model of fish.c as doubles, in order: its serialized FMU state ends with these bytes."""


def model_arrays(fish: Instance) -> dict[str, np.ndarray]:
    """struct model out of the serialized FMU state (the wrapper's header, then the model's bytes),
    checked against what the FMU reports."""
    state = fish.slave.getFMUstate()
    blob = fish.slave.serializeFMUstate(state)
    fish.slave.freeFMUstate(state)
    _, model_bytes = struct.unpack_from("=II", blob)
    words = np.frombuffer(blob[len(blob) - model_bytes:], dtype=np.float64, count=sum(MODEL_LAYOUT.values()))
    arrays, start = {}, 0
    for name, size in MODEL_LAYOUT.items():
        arrays[name], start = words[start:start + size], start + size
    assert arrays["parameters"].tolist() == fish.get(*PARAMETERS)
    assert arrays["state"][[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 14]].tolist() == fish.get(
        "x", "y", "psi", "vx", "vy", "r", "theta_1", "theta_2", "theta_3", "theta_4", "energy")
    return arrays


def record_native_states(fmu, unzipped, changes, command, steps):
    """As fish_physics_checks.record_states, through the FMU: the full state after each step."""
    fish = Instance(fmu, start=changes, unzipped=unzipped)
    states, commands = [], []
    for n in range(steps + 1):
        if n:
            for name, angle in zip(INPUTS, command((n - 1) * 0.01)):
                fish.set(name, angle)
            fish.step()
        arrays = model_arrays(fish)
        states.append(arrays["state"].copy())
        commands.append(arrays["held"].copy())
    fish.close()
    return np.array(states), np.array(commands)


def test_a_restored_state_continues_exactly_as_the_original(native_fmu, unzipped):
    fish = Instance(native_fmu, unzipped=unzipped)
    commands = command_schedule(3, "jumps", 1.2, steps=120)

    def run(part):
        rows = []
        for command, count in part:
            for name, angle in zip(INPUTS, command):
                fish.set(name, angle)
            fish.step(count * 0.01)
            rows.append(fish.get(*OUTPUTS, *INPUTS))
        return rows

    run(commands[:40])
    saved = fish.slave.serializeFMUstate(state := fish.slave.getFMUstate())
    fish.slave.freeFMUstate(state)
    time, first = fish.time, run(commands[40:])
    restored = fish.slave.deSerializeFMUstate(saved)
    fish.slave.setFMUstate(restored)
    fish.slave.freeFMUstate(restored)
    fish.time = time
    assert run(commands[40:]) == first
    fish.close()


# -- physics, on the native FMU with the checks of test_fish_physics ---------------------------------


def test_momentum_of_body_plus_fluid_is_conserved_without_drag_and_lift(native_fmu, unzipped):
    states, commands = record_native_states(native_fmu, unzipped, IDEAL_FLUID, GAIT, steps=300)
    params = params_of(IDEAL_FLUID)
    assert np.array_equal(states, record_states(params, GAIT, steps=300, substeps=4)[0])
    # The FMU's 4 RK4 sub-steps drift 3.7e-5 (32 sub-steps: 7.7e-9, the h^4 of RK4), from rest.
    assert_momentum_conserved(params, states, commands, tolerance=1e-4)


def test_shaft_work_balances_kinetic_energy_and_losses_over_a_swim(native_fmu, unzipped):
    states, commands = record_native_states(native_fmu, unzipped, {}, GAIT, steps=300)
    assert np.array_equal(states, record_states(FishParameters(), GAIT, steps=300, substeps=4)[0])
    # 4 sub-steps: a mean power error of 1.2e-4 W, of a mean dissipation of 0.33 W.
    assert_work_balances_energy(FishParameters(), states, commands, duration=3.0, tolerance=3e-4)
    # With the water's resistance on, momentum is not conserved: the check above can fail.
    assert np.abs(momenta(FishParameters(), states, commands)).max() > 1e-2
