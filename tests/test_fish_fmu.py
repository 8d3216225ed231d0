"""RoboticFish.fmu: valid FMI 2.0, same outputs as the pure model and under libcosim, bad input refused."""

import math
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Discard
from fmpy.validation import validate_fmu

from fish.parameters import FishParameters, scalar_parameters
from fish.simulation import PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, simulate, sinusoidal_gait
from orchestration.build import COMPONENTS, build_component

pytestmark = pytest.mark.integration

OUTPUTS = ("x", "y", "psi", "vx", "vy", "r", "u", "v", "theta_1", "theta_2", "theta_3", "theta_4",
           "tau_1", "tau_2", "tau_3", "tau_4", "power", "energy")
GAIT = sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, 1.0)
STEPS = 300
DRIVER = Path(__file__).with_name("fish_libcosim_driver.py")


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory):
    return build_component(COMPONENTS["RoboticFish"], tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def description(fmu_path):
    return read_model_description(fmu_path)


class Fish:
    """One instance of the FMU through fmpy, looked up by variable name."""

    def __init__(self, fmu_path, description, tmp_path, initialize=True):
        self.refs = {v.name: v.valueReference for v in description.modelVariables}
        self.fmu = FMU2Slave(guid=description.guid, modelIdentifier=description.coSimulation.modelIdentifier,
                             unzipDirectory=extract(fmu_path, unzipdir=tmp_path / "unzipped"),
                             instanceName="fish")
        self.fmu.instantiate(loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if initialize:
            self.initialize()

    def initialize(self):
        self.fmu.exitInitializationMode()

    def set(self, **values):
        self.fmu.setReal([self.refs[n] for n in values], list(values.values()))

    def get(self, *names):
        return self.fmu.getReal([self.refs[n] for n in names])

    def command(self, values):
        self.set(**{f"theta_cmd_{k}": v for k, v in enumerate(values, start=1)})

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


@pytest.fixture
def fish(fmu_path, description, tmp_path):
    instance = Fish(fmu_path, description, tmp_path)
    yield instance
    instance.close()


def run_fmpy(fish):
    rows = []
    for n in range(STEPS):
        fish.command(GAIT(n * 0.01))
        fish.fmu.doStep(n * 0.01, 0.01)
        rows.append(fish.get(*OUTPUTS))
    return np.array(rows)


def test_fmpy_validate_finds_no_problem(fmu_path, description):
    assert validate_fmu(str(fmu_path)) == []
    assert description.defaultExperiment.stepSize == "0.01"
    assert description.fmiVersion == "2.0" and description.coSimulation is not None


def test_variables_are_those_of_the_issue_and_of_the_docstring(description):
    by_causality = {}
    for variable in description.modelVariables:
        by_causality.setdefault(variable.causality, []).append(variable.name)
    assert by_causality["input"] == [f"theta_cmd_{k}" for k in range(1, 5)]
    assert by_causality["output"] == list(OUTPUTS)
    assert by_causality["parameter"] == [spec.name for spec in scalar_parameters()]
    start = {v.name: float(v.start) for v in description.modelVariables if v.causality == "parameter"}
    assert start["head.mass"] == 1.41 and start["link_2.height"] == 0.085
    script = Path(COMPONENTS["RoboticFish"].script)
    doc = subprocess.run(  # a child process: the host must never import an FMU's script
        [sys.executable, "-c", f"import {script.stem}; print({script.stem}.RoboticFish.__doc__)"],
        cwd=script.parent, capture_output=True, text=True, check=True).stdout
    rows = re.findall(r"^    \| ([\w.]+) \| (input|output|parameter) \| (\w+) \| ([^|]*) \|", doc,
                      re.MULTILINE)
    assert [name for name, *_ in rows] == [v.name for v in description.modelVariables]
    units = {v.name: v.unit for v in description.modelVariables}
    assert all(units[name] == unit.strip() for name, _, _, unit in rows)


def test_outputs_equal_the_pure_model(fish):
    fmu_rows = run_fmpy(fish)
    pure = simulate(GAIT, STEPS * 0.01, FishParameters())
    names = [("shaft_energy" if n == "energy" else n) for n in OUTPUTS]
    expected = np.column_stack([pure[n][1:] for n in names])
    assert np.abs(fmu_rows - expected).max() <= 1e-12
    assert fmu_rows[-1, 0] > 0.2  # it swam


def test_libcosim_gives_identical_outputs_and_loads_the_shipped_kernel(fish, fmu_path, tmp_path):
    fmu_rows = run_fmpy(fish)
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


def assert_step_discarded(fish, time):
    with pytest.raises(FMICallException) as caught:
        fish.fmu.doStep(time, 0.01)
    assert caught.value.status == fmi2Discard


def test_a_host_runs_the_fmu_again_after_the_first_extraction_is_gone(fmu_path):
    # fmpy extracts to a new folder per run and deletes it; the host keeps the first run's
    # modules, so a second run must not need that folder's files.
    script = f"""
import fmpy
runs = [fmpy.simulate_fmu({str(fmu_path)!r}, stop_time=0.5,
                          start_values={{"initial.surge_speed": 0.3}}) for _ in range(3)]
assert all((run["u"] == runs[0]["u"]).all() for run in runs), "runs differ"
print(runs[0]["u"][-1])
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert 0.15 < float(result.stdout.split()[-1]) < 0.3


def test_nan_and_infinite_commands_are_refused_and_change_nothing(fish, capsys):
    fish.command([0.1, 0.1, 0.1, 0.1])
    fish.fmu.doStep(0.0, 0.01)
    for n, bad in enumerate((math.nan, math.inf, -math.inf, math.nan, math.nan), start=1):
        before = fish.get(*OUTPUTS, "theta_cmd_2")
        fish.set(theta_cmd_2=bad)
        assert fish.get(*OUTPUTS, "theta_cmd_2") == before
        assert_step_discarded(fish, n * 0.01)  # the host hears of it, and survives
        assert fish.get(*OUTPUTS) == before[:-1]
    log = capsys.readouterr().out
    assert "theta_cmd_2 = nan refused, nothing changed" in log
    assert "theta_cmd_2 = inf refused" in log and "theta_cmd_2 = -inf refused" in log
    fish.fmu.doStep(0.06, 0.01)  # a good command steps again
    assert fish.get("x") != before[:1]


def test_invalid_parameters_are_refused_by_name_and_value(fmu_path, description, tmp_path, capsys):
    fish = Fish(fmu_path, description, tmp_path, initialize=False)
    for name, value, reason in (("head.mass", -1.0, "must be a finite number > 0"),
                                ("link_3.length", 0.0, "must be a finite number > 0"),
                                ("fluid.density", math.nan, "not finite"),
                                ("head.joint_offset", 0.3, "must be shorter than head.length")):
        before = fish.get(name)
        fish.set(**{name: value})
        assert fish.get(name) == before
        log = capsys.readouterr().out
        assert f"{name} = {value!r} refused, nothing changed" in log and reason in log
    fish.set(**{"initial.surge_speed": 0.3, "head.mass": 1.5})
    fish.initialize()
    assert fish.get("u", "head.mass") == [0.3, 1.5]
    fish.set(**{"head.mass": 1.6})
    assert fish.get("head.mass") == [1.5]
    assert "cannot change after initialisation" in capsys.readouterr().out
    assert_step_discarded(fish, 0.0)
    fish.close()


def test_a_step_that_is_not_a_multiple_of_10_ms_is_discarded(fish, capsys):
    fish.command(GAIT(0.0))
    before = fish.get(*OUTPUTS)
    with pytest.raises(FMICallException) as caught:
        fish.fmu.doStep(0.0, 0.015)
    assert caught.value.status == fmi2Discard
    assert fish.get(*OUTPUTS) == before
    assert "communication step 0.015 s" in capsys.readouterr().out
    fish.fmu.doStep(0.0, 0.02)  # two base steps in one call
    assert fish.get("x") != before[:1]


def test_commands_beyond_the_servo_limits_are_clamped_and_logged_once(fish, capsys):
    for n in range(20):
        fish.command([2.0, -2.0, 2.0, 2.0])
        fish.fmu.doStep(n * 0.01, 0.01)
    assert max(fish.get("theta_1", "theta_3")) <= FishParameters().servo_angle_limit
    assert capsys.readouterr().out.count("exceeds the servo limits") == 1


def test_reset_starts_the_same_swim_again(fish):
    first = run_fmpy(fish)[:100]
    fish.fmu.reset()
    fish.fmu.setupExperiment(startTime=0.0)
    fish.fmu.enterInitializationMode()
    fish.initialize()
    assert fish.get("x", "u", "theta_1") == [0.0, 0.0, 0.0]
    again = []
    for n in range(100):
        fish.command(GAIT(n * 0.01))
        fish.fmu.doStep(n * 0.01, 0.01)
        again.append(fish.get(*OUTPUTS))
    assert np.array_equal(np.array(again), first)


def test_two_instances_in_one_process_are_independent(fmu_path, description, tmp_path):
    swimming = Fish(fmu_path, description, tmp_path / "a")
    resting = Fish(fmu_path, description, tmp_path / "b")
    for n in range(100):
        swimming.command(GAIT(n * 0.01))
        swimming.fmu.doStep(n * 0.01, 0.01)
        resting.fmu.doStep(n * 0.01, 0.01)
    assert swimming.get("x")[0] > 0.01
    assert resting.get(*OUTPUTS) == [0.0] * len(OUTPUTS)
    swimming.close()
    resting.close()
