"""NACPG.fmu and HopfCPG.fmu, both flavours: valid FMI 2.0, the pure model's outputs, bad input refused."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmi_host import FMICallException, Instance, assert_bundled_copy_ran
from fmpy.validation import validate_fmu

import nacpg_cosim.nacpg.model
from nacpg_cosim.components.build import COMPONENTS, build_component
from nacpg_cosim.nacpg import NACPG, HopfCPG, NacpgSettings, chain, fully_connected, phases_from_lags
from nacpg_cosim.orchestration.errors import FmiStatus

pytestmark = pytest.mark.integration

JOINTS = range(1, 5)
OUTPUTS = [f"{kind}_{k}" for kind in ("theta", "x", "y") for k in JOINTS]
START = {"omega": 2 * math.pi, "A_1": 0.15, "A_2": 0.25, "A_3": 0.35, "A_4": 0.45,
         "dphi_1": 0.5, "dphi_2": 0.3, "dphi_3": 0.2, "h_a_3": 0.2, "b_4": 0.1}
# (step, variable, value): every kind of input changes at least once, some drastically
SCHEDULE = [(40, "omega", 4.0), (70, "A_2", 0.6), (90, "h_a_1", -0.4), (120, "b_2", -0.5),
            (150, "dphi_1", 1.2), (180, "omega", 30.0), (200, "A_1", 0.0), (230, "dphi_3", -0.4)]
STEP_SIZES = [0.01, 0.03, 0.01, 0.02]  # a doStep of k x 10 ms runs k updates


def model_like(start: dict, scheme: str = "precise", graph=chain(4, 2.0)) -> NACPG:
    """The pure model the FMU should be, started as the FMU starts (from rest, by default)."""
    lags = [start.get(f"dphi_{k}", 0.0) for k in (1, 2, 3)]
    model = NACPG(graph, NacpgSettings(scheme=scheme), omega=start["omega"],
                  amplitude=[start.get(f"A_{k}", math.radians(10)) for k in JOINTS],
                  offset=[start.get(f"b_{k}", 0.0) for k in JOINTS],
                  asymmetry=[start.get(f"h_a_{k}", 0.0) for k in JOINTS], phase=phases_from_lags(lags))
    if scheme == "precise" and start.get("start_from_rest", True):
        model.reset(from_rest=True)
    return model


def apply_to_model(model: NACPG, lags: list[float], name: str, value: float) -> None:
    kind, _, index = name.rpartition("_")
    if name == "omega":
        model.set_omega(value)
    elif kind == "A":
        model.set_amplitude(int(index) - 1, value)
    elif kind == "b":
        model.set_offset(int(index) - 1, value)
    elif kind == "h_a":
        model.set_asymmetry(int(index) - 1, value)
    else:
        lags[int(index) - 1] = value
        model.set_lags(lags)


def model_outputs(model) -> list[float]:
    return [*model.theta, *model.x, *model.y]


def run_both(instance: Instance, model: NACPG, steps: int = 260) -> float:
    """Run the schedule through the FMU and the pure model; the largest output difference."""
    lags = [START[f"dphi_{k}"] for k in (1, 2, 3)]
    events = {step: (name, value) for step, name, value in SCHEDULE}
    worst, k, sizes = 0.0, 0, iter(STEP_SIZES * steps)
    while k < steps:
        if k in events:
            instance.set(*events[k])
            apply_to_model(model, lags, *events[k])
        size = next(sizes)
        count = round(size / 0.01)
        instance.step(size)
        model.step(count)
        k += count
        worst = max(worst, float(np.max(np.abs(np.subtract(instance.get(*OUTPUTS), model_outputs(model))))))
    return worst


@pytest.mark.parametrize("name", ["NACPG", "HopfCPG"])
def test_fmpy_validate_finds_no_problem(flavour_dir, name):
    assert validate_fmu(str(flavour_dir / f"{name}.fmu")) == []


def test_model_description_declares_units_ranges_and_the_10ms_step(flavour_dir):
    instance = Instance(flavour_dir / "NACPG.fmu")
    variables = {v.name: v for v in instance.description.modelVariables}
    assert instance.description.defaultExperiment.stepSize == "0.01" or \
        float(instance.description.defaultExperiment.stepSize) == 0.01
    assert (variables["omega"].unit, variables["omega"].max) == ("rad/s", "50.0")
    assert (variables["A_1"].unit, variables["theta_4"].unit, variables["h_a_2"].min) == ("rad", "rad", "-1.0")
    assert [v.name for v in instance.description.modelVariables if v.causality == "input"] == [
        "omega", *[f"A_{k}" for k in JOINTS], *[f"b_{k}" for k in JOINTS], *[f"h_a_{k}" for k in JOINTS],
        "dphi_1", "dphi_2", "dphi_3"]
    instance.close()


@pytest.mark.parametrize("scheme", ["precise", "paper"])
@pytest.mark.parametrize("topology, graph", [("chain", chain(4, 2.0)), ("fully_connected", fully_connected(4, 2.0))])
def test_fmu_gives_the_pure_models_outputs_through_fmpy(flavour_dir, scheme, topology, graph):
    instance = Instance(flavour_dir / "NACPG.fmu", {**START, "scheme": scheme, "topology": topology})
    assert run_both(instance, model_like(START, scheme, graph)) <= 1e-12
    assert_bundled_copy_ran(instance, nacpg_cosim.nacpg.model)
    instance.close()


def test_fmu_gives_the_pure_models_outputs_through_libcosim(flavour_dir):
    """libcosim: an independent C++ master loading the FMU in this process."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    execution = CosimExecution.from_step_size(step_size=10_000_000)  # nanoseconds
    slave = execution.add_local_slave(CosimLocalSlave(fmu_path=str(flavour_dir / "NACPG.fmu"), instance_name="cpg"))
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(slave)}
    for name, value in START.items():
        execution.real_initial_value(slave, refs[name], value)
    observer, override = CosimObserver.create_last_value(), CosimManipulator.create_override()
    execution.add_observer(observer)
    execution.add_manipulator(override)
    model, lags = model_like(START), [START[f"dphi_{k}"] for k in (1, 2, 3)]
    events = {step: (name, value) for step, name, value in SCHEDULE}
    worst = 0.0
    for k in range(260):
        if k in events:
            override.slave_real_values(slave, [refs[events[k][0]]], [events[k][1]])
            apply_to_model(model, lags, *events[k])
        execution.step(1)
        model.step()
        fmu = observer.last_real_values(slave, [refs[name] for name in OUTPUTS])
        worst = max(worst, float(np.max(np.abs(np.subtract(fmu, model_outputs(model))))))
    assert worst <= 1e-12


def test_hopf_fmu_gives_the_pure_models_outputs_and_refuses_the_step_it_diverges_in(flavour_dir):
    start = {"A_1": 0.2, "A_2": 0.2, "A_3": 0.2, "A_4": 0.2, "dphi_1": 0.3}
    instance = Instance(flavour_dir / "HopfCPG.fmu", start)
    model = HopfCPG(chain(4, 2.0), amplitude=0.2, phase=phases_from_lags([0.3, 0.0, 0.0]))
    for k in range(100):
        instance.step()
        model.step()
    assert instance.get(*OUTPUTS) == pytest.approx(model_outputs(model), abs=1e-12)
    for k in JOINTS:  # Fig. 2(d): a drastic amplitude change diverges
        instance.set(f"A_{k}", 3.0)
    with pytest.raises(FMICallException, match="discard"):
        for _ in range(300):
            instance.step()
    assert any("diverges" in text for _, text in instance.messages)
    assert all(map(math.isfinite, instance.get(*OUTPUTS)))  # no inf reaches a connected FMU
    instance.close()


BAD_VALUES = [("A_2", -0.1, "must be >= 0"), ("h_a_1", 1.0, "must be < 1"), ("h_a_4", -1.0, "must be > -1"),
              ("omega", 0.0, "must be > 0"), ("omega", 51.0, "must be <= 50"), ("b_3", math.nan, "not finite"),
              ("dphi_2", math.inf, "not finite"),
              ("omega", 1.2345678901234567e16, "must be <= 50")]  # quoted as repr: 1.2345678901234568e+16


@pytest.mark.parametrize("name, value, reason", BAD_VALUES)
def test_bad_value_is_refused_by_name_logged_and_changes_nothing(flavour_dir, name, value, reason):
    instance, twin = Instance(flavour_dir / "NACPG.fmu", START), Instance(flavour_dir / "NACPG.fmu", START)
    for fmu in (instance, twin):
        for _ in range(25):
            fmu.step()
    message = instance.refuse(name, value)
    assert f"{name} = {value!r} refused, nothing changed" in message and reason in message
    assert instance.get(name) == twin.get(name)
    for _ in range(40):  # and the instance goes on exactly as if nothing had been sent
        instance.step()
        twin.step()
    assert instance.get(*OUTPUTS) == twin.get(*OUTPUTS)
    instance.close()
    twin.close()


@pytest.mark.parametrize("logging_on", [True, False])
@pytest.mark.parametrize("size", [0.0, -0.01, math.nan, math.inf])
def test_a_step_that_is_not_positive_and_finite_is_refused(flavour_dir, logging_on, size):
    instance = Instance(flavour_dir / "NACPG.fmu", START, logging_on=logging_on)
    instance.step()
    before = instance.get(*OUTPUTS)
    with pytest.raises(FMICallException, match="status 3" if instance.native else "discard"):
        instance.slave.doStep(0.01, size)
    assert instance.get(*OUTPUTS) == before
    if logging_on or instance.native:  # a native FMU logs its errors even with logging off
        assert any(f"communication step {size!r} s at t = 0.01 s is not a positive, finite duration" in text
                   for _, text in instance.messages), instance.messages
    else:
        assert instance.messages == []
    instance.step(0.02)  # a good step still works
    instance.close()


def test_many_refusals_in_a_row_leave_the_host_alive(flavour_dir):
    """pythonfmu's exception path crashes the host after a few fmi2Fatal; refusals never use it."""
    instance = Instance(flavour_dir / "NACPG.fmu", START)
    for k in range(20):
        instance.refuse("A_1", -1.0)
        instance.step()
    errors_per_refusal = 1 if instance.native else 2  # pythonfmu's: at the set, and at the step
    assert len([m for m in instance.messages if m[0] == 3]) == 20 * errors_per_refusal
    instance.close()


def test_parameters_are_fixed_after_initialization(flavour_dir):
    instance = Instance(flavour_dir / "NACPG.fmu", {"alpha": 20.0, "h": 1.0, "scheme": "paper"})
    assert instance.get("alpha", "h") == [20.0, 1.0]
    assert "alpha" in instance.refuse("alpha", 50.0)
    assert "fixed after initialization" in instance.refuse("scheme", "precise")
    assert instance.get("alpha") == [20.0]
    assert instance.slave.getString([instance.refs["scheme"]]) == [b"paper"]


def test_unknown_scheme_and_topology_are_refused(flavour_dir):
    instance = Instance(flavour_dir / "NACPG.fmu", initialize=False)
    for name, value in (("scheme", "rk4"), ("topology", "ring")):
        if instance.native:
            with pytest.raises(FMICallException, match="status 3"):
                instance.set(name, value)
        else:
            instance.set(name, value)
    instance.slave.exitInitializationMode()
    assert instance.slave.getString([instance.refs["scheme"], instance.refs["topology"]]) == [b"precise", b"chain"]
    errors = [text for status, text in instance.messages if status == FmiStatus.Error]
    assert "scheme = 'rk4' refused" in errors[0]
    assert "topology = 'ring' refused" in errors[1] and "fully_connected" in errors[1]


@pytest.mark.parametrize("name, start, changes", [
    ("NACPG", START, [("A_2", 0.6), ("h_a_1", 0.3), ("dphi_1", 1.0)]),
    ("HopfCPG", {"A_1": 0.3, "dphi_1": 0.4}, [("A_2", 0.5), ("omega", 9.0)]),
    ("RoboticFish", {}, [("theta_cmd_1", 0.3), ("theta_cmd_4", -0.5), ("theta_cmd_2", 0.2)]),
])
def test_a_saved_fmu_state_replays_the_same_run(flavour_dir, name, start, changes):
    """fmi2GetFMUstate / fmi2SetFMUstate: a master can roll back and run again, bit for bit."""
    instance = Instance(flavour_dir / f"{name}.fmu", start)
    outputs = [v.name for v in instance.description.modelVariables if v.causality == "output"]
    for _ in range(30):
        instance.step()
    saved, saved_at = instance.slave.getFMUstate(), instance.time

    def run() -> list[list[float]]:
        rows = []
        for k in range(60):
            if k % 20 == 0:
                instance.set(*changes[k // 20 % len(changes)])
            instance.step()
            rows.append(instance.get(*outputs))
        return rows

    first = run()
    for _ in range(2):  # a state restores as often as needed
        instance.slave.setFMUstate(saved)
        instance.time = saved_at
        assert run() == first
    instance.slave.freeFMUstate(saved)
    instance.close()


@pytest.mark.parametrize("from_rest", [True, False])
def test_nacpg_starts_from_rest_unless_told_otherwise(flavour_dir, from_rest):
    instance = Instance(flavour_dir / "NACPG.fmu", {**START, "start_from_rest": from_rest})
    theta = instance.get(*(f"theta_{k}" for k in JOINTS))
    on_cycle = model_like({**START, "start_from_rest": False}).theta  # where the model starts
    assert min(map(abs, on_cycle[1:])) > 0.01  # joint 1 starts at phase 0
    assert theta == ([0.0] * 4 if from_rest else on_cycle)
    instance.close()


BUNDLED_RUN = """
import json, sys
import nacpg_cosim.nacpg.model  # the host's model, imported before any FMU
from nacpg_cosim.orchestration.errors import ConfigError
from nacpg_cosim.orchestration.fmi import FmuModel
from nacpg_cosim.orchestration.pythonfmu_exit import end_process

sys.path[:0] = sys.argv[3:]  # this test module and the helpers beside it (fmi_host)
from test_nacpg_fmu import JOINTS, START, model_like

patched, genuine = FmuModel(sys.argv[1]), FmuModel(sys.argv[2])
instance = patched.instantiate("cpg")
for name, value in START.items():
    instance.set_value(patched.variables[name], value)
instance.setup_experiment(0.0)
instance.enter_initialization_mode()
instance.exit_initialization_mode()
for k in range(50):
    instance.do_step(k * 0.01, 0.01)
model = model_like(START)
model.step(50)
try:
    genuine.instantiate("genuine")
    refusal = ""
except ConfigError as error:
    refusal = error.problems[0].message
print(json.dumps({"fmu": [instance.get_value(patched.variables[f"theta_{k}"]) for k in JOINTS],
                  "host": model.theta, "bundled": sys.modules["nacpg.model"].__file__,
                  "host_file": nacpg_cosim.nacpg.model.__file__, "unzipped": str(patched.unzip_dir),
                  "refusal": refusal}))
instance.free()
end_process(0)
"""


def test_a_pythonfmu_fmu_runs_its_own_bundled_model_even_after_the_host_imported_it(fmu_dir, tmp_path):
    """An FMU built from a copy of nacpg whose joint angles are doubled: run in a process that has
    imported the host's nacpg_cosim.nacpg first, it gives twice the host's angles, so it ran its
    own copy; the genuine FMU, which bundles another nacpg, is then refused by name."""
    patched = tmp_path / "nacpg"
    shutil.copytree(COMPONENTS["python/NACPG"].project_files[0], patched)
    source = (patched / "model.py").read_text()
    doubled = source.replace("return [a * y for a, y in zip(self._gain, self.y)]",
                             "return [2.0 * a * y for a, y in zip(self._gain, self.y)]")
    assert doubled != source
    (patched / "model.py").write_text(doubled)
    component = dataclasses.replace(COMPONENTS["python/NACPG"],
                                    project_files=(patched, *COMPONENTS["python/NACPG"].project_files[1:]))
    fmu = build_component(component, tmp_path / "fmus")
    genuine = fmu_dir / "python" / "NACPG.fmu"
    result = subprocess.run([sys.executable, "-c", BUNDLED_RUN, str(fmu), str(genuine), str(Path(__file__).parent),
                             str(Path(__file__).parents[1])],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    run = json.loads(result.stdout.splitlines()[-1])
    assert max(abs(angle) for angle in run["host"]) > 0.05  # the joints did move
    assert np.max(np.abs(np.subtract(run["fmu"], np.multiply(2.0, run["host"])))) <= 1e-12
    assert Path(run["bundled"]).is_relative_to(run["unzipped"])
    assert Path(run["host_file"]) == Path(nacpg_cosim.nacpg.model.__file__)
    assert run["refusal"].startswith(f"{genuine.resolve()} and {fmu.resolve()} bundle different versions "
                                     "of the Python module 'nacpg'"), run["refusal"]
