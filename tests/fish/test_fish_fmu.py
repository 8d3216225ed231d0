"""RoboticFish.fmu, both flavours: valid FMI 2.0, the pure model's outputs, bad input refused."""

import math
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmi_host import FMICallException, Instance, assert_bundled_copy_ran
from fmpy import read_model_description
from fmpy.fmi2 import fmi2Discard, fmi2Error, fmi2OK
from fmpy.validation import validate_fmu

import nacpg_cosim.fish.swimmer
from nacpg_cosim.fish.parameters import FishParameters, scalar_parameters
from nacpg_cosim.fish.simulation import PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, simulate, sinusoidal_gait

pytestmark = pytest.mark.integration

OUTPUTS = ("x", "y", "psi", "vx", "vy", "r", "u", "v", "theta_1", "theta_2", "theta_3", "theta_4",
           "tau_1", "tau_2", "tau_3", "tau_4", "power", "energy")
GAIT = sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, 1.0)
STEPS = 300
DRIVER = Path(__file__).with_name("fish_libcosim_driver.py")


@pytest.fixture
def fmu_path(flavour_dir):
    return flavour_dir / "RoboticFish.fmu"


@pytest.fixture
def description(fmu_path):
    return read_model_description(fmu_path)


@pytest.fixture
def fish(fmu_path):
    instance = Instance(fmu_path)
    yield instance
    instance.close()


def command(instance, angles):
    for k, angle in enumerate(angles, start=1):
        instance.set(f"theta_cmd_{k}", angle)


def run_fmpy(instance, steps=STEPS):
    rows = []
    for n in range(steps):
        command(instance, GAIT(n * 0.01))
        instance.step()
        rows.append(instance.get(*OUTPUTS))
    return np.array(rows)


def errors(instance):
    """The texts the instance logged at fmi2Error, then forgotten."""
    texts = [text for status, text in instance.messages if status == fmi2Error]
    instance.messages.clear()
    return "\n".join(texts)


def test_fmpy_validate_finds_no_problem(fmu_path, description):
    assert validate_fmu(str(fmu_path)) == []
    assert description.defaultExperiment.stepSize == "0.01"
    assert description.fmiVersion == "2.0" and description.coSimulation is not None


def test_variables_are_the_commands_the_outputs_and_every_fish_parameter(description):
    by_causality = {}
    for variable in description.modelVariables:
        by_causality.setdefault(variable.causality, []).append(variable.name)
    assert by_causality["input"] == [f"theta_cmd_{k}" for k in range(1, 5)]
    assert by_causality["output"] == list(OUTPUTS)
    assert by_causality["parameter"] == [spec.name for spec in scalar_parameters()]
    start = {v.name: float(v.start) for v in description.modelVariables if v.causality == "parameter"}
    assert start["head.mass"] == 1.41 and start["link_2.height"] == 0.085
    described = {v.name: (v.unit, v.description) for v in description.modelVariables}
    assert described["tau_2"] == ("N m", "Servo torque at joint 2 on the links behind it")
    assert described["fin.area"] == ("m2", "Planform area of the caudal fin; its mean chord is area / span")


def test_outputs_equal_the_pure_model(fish):
    fmu_rows = run_fmpy(fish)
    pure = simulate(GAIT, STEPS * 0.01, FishParameters())
    names = [("shaft_energy" if n == "energy" else n) for n in OUTPUTS]
    expected = np.column_stack([pure[n][1:] for n in names])
    assert np.abs(fmu_rows - expected).max() <= 1e-12
    assert fmu_rows[-1, 0] > 0.2  # it swam
    assert_bundled_copy_ran(fish, nacpg_cosim.fish.swimmer)


def test_libcosim_runs_the_pythonfmu_flavour_with_libpython_preloaded(fmu_dir, tmp_path):
    """What a non-Python host needs for the pythonfmu flavour (the native one needs nothing:
    tests/fmus/test_native_hosts.py)."""
    fmu_path = fmu_dir / "python" / "RoboticFish.fmu"
    fmu_rows = run_fmpy(Instance(fmu_path))
    out = tmp_path / "libcosim.npy"
    environment = dict(os.environ)
    environment["LD_PRELOAD"] = str(Path(sysconfig.get_config_var("LIBDIR"))
                                    / sysconfig.get_config_var("LDLIBRARY"))
    environment["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{environment.get('PATH', '')}"
    environment.pop("PYTHONPATH", None)
    result = subprocess.run([sys.executable, str(DRIVER), str(fmu_path), str(out), str(STEPS)],
                            capture_output=True, text=True, env=environment, timeout=120)
    assert result.returncode == 0, result.stderr[-3000:]
    assert np.array_equal(np.load(out), fmu_rows)
    # A fresh host that never imported fish runs the FMU's own copy and its shipped library.
    assert "fish kernel: shipped" in result.stdout + result.stderr


def test_a_host_runs_the_fmu_again_after_the_first_extraction_is_gone(fmu_path):
    # fmpy extracts to a new folder per run and deletes it; the host keeps the first run's
    # modules, so a second run must not need that folder's files.
    # It ends as orchestrate does (pythonfmu_exit): pythonfmu 0.7.0's wrapper can abort the
    # interpreter's teardown after the work is done (NTNU-IHB/PythonFMU#228), 3 runs in 8 here.
    script = f"""
import fmpy
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
runs = [fmpy.simulate_fmu({str(fmu_path)!r}, stop_time=0.5,
                          start_values={{"initial.surge_speed": 0.3}}) for _ in range(3)]
assert all((run["u"] == runs[0]["u"]).all() for run in runs), "runs differ"
print(runs[0]["u"][-1])
end_process(0)
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert 0.15 < float(result.stdout.split()[-1]) < 0.3


def test_nan_and_infinite_commands_are_refused_and_change_nothing(fish):
    command(fish, [0.1, 0.1, 0.1, 0.1])
    fish.step()
    log = []
    for bad in (math.nan, math.inf, -math.inf, math.nan, math.nan):
        before = fish.get(*OUTPUTS, "theta_cmd_2")
        log.append(fish.refuse("theta_cmd_2", bad))  # the host hears of it, and survives
        assert fish.get(*OUTPUTS, "theta_cmd_2") == before
    assert "theta_cmd_2 = nan refused, nothing changed" in log[0]
    assert "theta_cmd_2 = inf refused" in log[1] and "theta_cmd_2 = -inf refused" in log[2]
    fish.step()  # a good command steps again
    assert fish.get("x") != before[:1]


def test_invalid_parameters_are_refused_by_name_and_value(fmu_path):
    bad = {"head.mass": (-1.0, "must be a finite number > 0"),
           "link_3.length": (0.0, "must be a finite number > 0"),
           "fluid.density": (math.nan, "not finite"),
           "head.joint_offset": (0.3, "must be shorter than head.length")}
    fish = Instance(fmu_path, initialize=False)
    for name, (value, reason) in bad.items():
        assert f"{name} = {value!r} refused, nothing changed: {reason}" in fish.refuse(name, value)
    fish.set("initial.surge_speed", 0.3)
    fish.set("head.length", 0.26)
    fish.initialize()
    defaults = FishParameters()
    assert fish.get("head.mass", "link_3.length", "fluid.density", "head.joint_offset") == [
        defaults.head_mass, defaults.link_length[2], defaults.fluid_density,
        defaults.head_joint_offset]
    assert fish.get("u", "head.length") == [0.3, 0.26]  # the good values did apply
    assert "after initiali" in fish.refuse("head.mass", 1.6)
    assert fish.get("head.mass") == [defaults.head_mass]
    fish.close()


@pytest.mark.parametrize("size", [0.0, -0.015, math.nan])
def test_a_step_that_is_not_positive_and_finite_is_refused(fish, size):
    command(fish, GAIT(0.0))
    before = fish.get(*OUTPUTS)
    with pytest.raises(FMICallException) as caught:
        fish.slave.doStep(0.0, size)
    assert caught.value.status == (fmi2Error if fish.native else fmi2Discard)
    assert fish.get(*OUTPUTS) == before
    assert f"communication step {size!r} s at t = 0.0 s is not a positive, finite duration" in errors(fish)
    fish.step(0.015)  # one and a half base steps: taken
    fish.step(0.02)  # two base steps in one call
    assert fish.get("x") != before[:1]


def test_commands_beyond_the_servo_limits_are_clamped_and_logged_once(fish):
    for _ in range(20):
        command(fish, [2.0, -2.0, 2.0, 2.0])
        # the warning is in the log; the step is OK, so that hosts which stop at fmi2Warning go on
        assert fish.slave.fmi2DoStep(fish.slave.component, fish.time, 0.01, 1) == fmi2OK
        fish.time += 0.01
    assert max(fish.get("theta_1", "theta_3")) <= FishParameters().servo_angle_limit
    warnings = [text for _, text in fish.messages if "exceeds the servo limits" in text]
    assert len(warnings) == 1 and "clamped to" in warnings[0]


def test_reset_starts_the_same_swim_again(fish):
    first = run_fmpy(fish, 100)
    fish.slave.reset()
    fish.slave.setupExperiment(startTime=0.0)
    fish.slave.enterInitializationMode()
    fish.slave.exitInitializationMode()
    fish.time = 0.0
    assert fish.get("x", "u", "theta_1") == [0.0, 0.0, 0.0]
    assert np.array_equal(run_fmpy(fish, 100), first)


def test_two_instances_in_one_process_are_independent(fmu_path):
    swimming, resting = Instance(fmu_path), Instance(fmu_path)
    for n in range(100):
        command(swimming, GAIT(n * 0.01))
        swimming.step()
        resting.step()
    assert swimming.get("x")[0] > 0.01
    assert resting.get(*OUTPUTS) == [0.0] * len(OUTPUTS)
    swimming.close()
    resting.close()


def test_what_the_kernel_cannot_evaluate_is_refused_and_changes_nothing(fmu_path):
    fish = Instance(fmu_path, initialize=False)
    names = [*OUTPUTS, "fluid.density"]
    before = fish.get(*names)
    assert "the fish kernel failed" in fish.refuse("fluid.density", 1e308)  # valid, but the masses overflow
    assert fish.get(*names) == before
    fish.initialize()
    fish.close()
    # A servo far too stiff for the 2.5 ms RK4 sub-step overflows within the first step.
    stiff = Instance(fmu_path, start={"servo.natural_frequency": 1e5, "servo.rate_limit": 1e6, "theta_cmd_1": 0.5})
    before = stiff.get(*OUTPUTS)
    with pytest.raises(FMICallException) as caught:
        stiff.step()
    assert caught.value.status == fmi2Discard
    assert stiff.get(*OUTPUTS) == before
    assert any("the fish kernel failed" in text for _, text in stiff.messages)
    stiff.close()
