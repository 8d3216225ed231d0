"""Any host's communication step, on all 12 FMUs (NACPG, HopfCPG, RoboticFish, HeadingController x
native FMI 2.0, native FMI 3.0, pythonfmu), and declared starts that read back bit for bit.

The CPGs and the heading controller tick every 10 ms from the start time and hold their outputs
in between; the fish
integrates to every communication point in RK4 sub-steps of at most 2.5 ms, the last one
shortened. Whole multiples of 10 ms run today's path. See components/fmu_native/README.md.
"""

from __future__ import annotations

import math
import zipfile
from fractions import Fraction
from pathlib import Path
from xml.etree import ElementTree

import pytest
from fmi_host import FMICallException, Instance, Instance3
from fmpy import extract, simulate_fmu
from hypothesis import example, given, settings
from hypothesis import strategies as st

from nacpg_cosim.orchestration.errors import FmiStatus

pytestmark = pytest.mark.integration

NAMES = ("NACPG", "HopfCPG", "RoboticFish", "HeadingController")
SAMPLED = ("NACPG", "HopfCPG", "HeadingController")
"""The sampled-data models: they tick every 10 ms and hold their outputs between."""
FLAVOURS = ("fmi2", "fmi3", "python")
BASE = Fraction("0.01")
"""The models' base step [s]."""
TOLERANCE = Fraction(1, 1000)
"""fmu_core.c's TIME_TOLERANCE, in base steps."""
DRIVEN = {"NACPG": "A_2", "HopfCPG": "A_1", "RoboticFish": "theta_cmd_2", "HeadingController": "psi"}
"""An input of each that the runs change every CHANGE seconds."""
CHANGE = Fraction("0.3")
"""A communication point of every host step below (1, 2.5, 10, 15 and 100 ms), so that every run
sees the same input changes at the same times."""
DURATION = Fraction("1.2")
"""Length of the single-FMU runs [s]."""
FISH_TOLERANCE = {"x": 1e-6, "y": 1e-7, "psi": 2e-6, "theta_2": 1e-6}
"""The fish alone at 1 ms host steps against 10 ms over 1.2 s [m, rad]: RK4 steps of 1 ms against
2.5 ms (measured 4.5e-7 m, 2.1e-8 m, 7.5e-7 rad, 5.4e-7 rad; components/fmu_native/README.md)."""


def fmu_path(fmu_dir: Path, flavour: str, name: str) -> Path:
    return {"fmi2": fmu_dir, "fmi3": fmu_dir / "fmi3", "python": fmu_dir / "python"}[flavour] / f"{name}.fmu"


@pytest.fixture(scope="module")
def folders(fmu_dir) -> dict[tuple[str, str], str]:
    """Each of the 12 FMUs extracted once for the module, by (flavour, name)."""
    return {(flavour, name): extract(str(fmu_path(fmu_dir, flavour, name))) for flavour in FLAVOURS
            for name in NAMES}


def open_instance(fmu_dir: Path, folders: dict, flavour: str, name: str, initialize: bool = True,
                  start: dict[str, float] | None = None) -> Instance:
    host = Instance3 if flavour == "fmi3" else Instance
    return host(fmu_path(fmu_dir, flavour, name), start, unzipped=folders[flavour, name], initialize=initialize)


def outputs_of(instance: Instance) -> list[str]:
    return [v.name for v in instance.description.modelVariables if v.causality == "output"]


def drive(instance: Instance, name: str, k: int, size: Fraction) -> None:
    """Change the driven input at every multiple of CHANGE (step ``k`` of ``size`` seconds)."""
    every = CHANGE / size
    if k % every == 0:
        instance.set(DRIVEN[name], 0.1 + 0.05 * (k // every % 3))


def run(instance: Instance, name: str, size: Fraction, duration: Fraction = DURATION) -> list[list[float]]:
    """Every output at every communication point of ``size``-second steps (a host that sums its
    time, as fmi_host.Instance does), the driven input changed every CHANGE seconds."""
    names, rows = outputs_of(instance), [instance.get(*outputs_of(instance))]
    for k in range(int(duration / size)):
        drive(instance, name, k, size)
        instance.step(float(size))
        rows.append(instance.get(*names))
    errors = [text for status, text in instance.messages if status >= FmiStatus.Error]
    assert errors == [], errors
    instance.close()
    return rows


_RUNS: dict[tuple[str, str, Fraction], list[list[float]]] = {}


@pytest.fixture(scope="module")
def runs(fmu_dir, folders):
    """run() of (flavour, name, size), each made once for the module."""

    def get(flavour: str, name: str, size: str) -> list[list[float]]:
        key = (flavour, name, Fraction(size))
        if key not in _RUNS:
            _RUNS[key] = run(open_instance(fmu_dir, folders, flavour, name), name, key[2])
        return _RUNS[key]

    return get


def common_points(size: Fraction, duration: Fraction = DURATION) -> list[tuple[int, int]]:
    """(index in a ``size`` run, index in the 10 ms run) of the points the two runs share."""
    return [(k, int(k * size / BASE)) for k in range(int(duration / size) + 1) if (k * size / BASE).denominator == 1]


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("size", ["0.02", "0.1"])
def test_a_whole_multiple_of_10ms_gives_the_10ms_results_bit_for_bit(runs, flavour, name, size):
    ours, base = runs(flavour, name, size), runs(flavour, name, "0.01")
    points = common_points(Fraction(size))
    assert len(points) == int(DURATION / Fraction(size)) + 1
    assert [ours[k] for k, _ in points] == [base[j] for _, j in points]


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", SAMPLED)
@pytest.mark.parametrize("size", ["0.001", "0.0025", "0.015", "0.1"])
def test_a_sampled_model_runs_every_tick_inside_a_step_and_holds_its_outputs_between(runs, flavour, name, size):
    """At every communication point the outputs are the 10 ms run's at the last tick passed:
    floor(t / 10 ms + tolerance)."""
    ours, base, step = runs(flavour, name, size), runs(flavour, name, "0.01"), Fraction(size)
    last_tick = [math.floor(k * step / BASE + TOLERANCE) for k in range(len(ours))]
    assert ours == [base[n] for n in last_tick]
    assert ours[0] != ours[-1]  # it did run


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("size", ["0.0025", "0.015"])
def test_the_fish_on_the_2_5ms_grid_gives_the_10ms_results_bit_for_bit(runs, flavour, size):
    """2.5 ms is one RK4 sub-step, 15 ms six: the same sub-steps as the 10 ms run's."""
    ours, base = runs(flavour, "RoboticFish", size), runs(flavour, "RoboticFish", "0.01")
    points = common_points(Fraction(size))
    assert [ours[k] for k, _ in points] == [base[j] for _, j in points]


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_the_fish_at_1ms_stays_within_the_rk4_truncation_of_the_10ms_run(runs, fmu_dir, folders, flavour):
    """Steps of 1 ms are single RK4 steps of 1 ms, finer than the 10 ms run's 2.5 ms: the two
    differ by the truncation error of the coarser one."""
    ours, base = runs(flavour, "RoboticFish", "0.001"), runs(flavour, "RoboticFish", "0.01")
    names = outputs_of(open_instance(fmu_dir, folders, flavour, "RoboticFish", initialize=False))
    points = common_points(Fraction("0.001"))
    for variable, bound in FISH_TOLERANCE.items():
        i = names.index(variable)
        difference = max(abs(ours[k][i] - base[j][i]) for k, j in points)
        assert 0.0 < difference <= bound, (variable, difference)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("size", ["0.001", "0.0025", "0.015", "0.1"])
def test_native_equals_pythonfmu_bit_for_bit_on_every_host_step(runs, name, size):
    ours = runs("fmi2", name, size)
    assert ours == runs("python", name, size)
    assert ours == runs("fmi3", name, size)


def coupled(fmu_dir: Path, folders: dict, flavour: str, size: Fraction, duration: Fraction) -> list[list[float]]:
    """NACPG's theta_k -> RoboticFish's theta_cmd_k at every communication point of ``size``
    steps; the fish's outputs at every point."""
    cpg, fish = (open_instance(fmu_dir, folders, flavour, name, initialize=False) for name in ("NACPG", "RoboticFish"))
    joints = [f"theta_{k}" for k in range(1, 5)]
    for instance in (cpg, fish):
        instance.initialize()
    names, rows = outputs_of(fish), []
    for k in range(int(duration / size) + 1):
        for joint, value in zip(joints, cpg.get(*joints), strict=True):
            fish.set(f"theta_cmd_{joint[-1]}", value)
        rows.append(fish.get(*names))
        if k < duration / size:
            cpg.step(float(size))
            fish.step(float(size))
    cpg.close()
    fish.close()
    return rows


COUPLED = Fraction(3)
"""Length of the coupled runs [s]."""
COUPLED_DIFFERENCE = {"0.001": 1e-5, "0.015": 5e-4, "0.1": 5e-2}
"""max |x difference| [m] of the coupled pair against its 10 ms run over 3 s (measured 5.4e-6,
2.1e-4, 2.7e-2): RK4 truncation at 1 ms; at 15 and 100 ms the fish holds each command for the
whole step, longer than the CPG's 10 ms (components/fish_fmu/README.md)."""


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_the_coupled_pair_at_2_5ms_equals_the_10ms_pair_and_longer_steps_stay_within_their_bounds(
        fmu_dir, folders, flavour):
    base = coupled(fmu_dir, folders, flavour, BASE, COUPLED)
    quarter = coupled(fmu_dir, folders, flavour, Fraction("0.0025"), COUPLED)
    assert [quarter[k] for k, _ in common_points(Fraction("0.0025"), COUPLED)] == base
    x = 0  # x is the fish's first output
    for size, bound in COUPLED_DIFFERENCE.items():
        ours = coupled(fmu_dir, folders, flavour, Fraction(size), COUPLED)
        difference = max(abs(ours[k][x] - base[j][x]) for k, j in common_points(Fraction(size), COUPLED))
        assert 0.0 < difference <= bound, (size, difference)


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", NAMES)
def test_a_host_that_sums_its_time_runs_50s_and_takes_its_tiny_last_step(fmu_dir, folders, flavour, name):
    """OMSimulator's loop: time += h while time < stop, the last step stop - time (1.4e-12 s)."""
    instance = open_instance(fmu_dir, folders, flavour, name, start={DRIVEN[name]: 0.3})
    names, stop, h, time, sizes = outputs_of(instance), 50.0, 0.01, 0.0, []
    while time < stop:
        size = min(h, stop - time)
        instance.slave.doStep(time, size)
        time += size
        sizes.append(size)
        if len(sizes) == 5000:
            before = instance.get(*names)
    after = instance.get(*names)
    errors = [text for status, text in instance.messages if status >= FmiStatus.Error]
    assert errors == [] and len(sizes) == 5001 and 0.0 < sizes[-1] < 1e-11, (errors, sizes[-1])
    if name in SAMPLED:
        assert after == before  # no tick in the last 1.4e-12 s
    else:  # the fish integrated 1.4e-12 s more: it moved, by about its speed times that
        assert after != before and abs(after[0] - before[0]) < 1e-11
    instance.close()


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("options", [{}, {"output_interval": 0.001, "stop_time": 2.0}])
def test_fmpy_simulate_fmu_runs_every_fmu_alone(fmu_dir, flavour, name, options):
    """With its defaults and with an output interval (its communication step) of 1 ms: a
    refused step would raise."""
    result = simulate_fmu(str(fmu_path(fmu_dir, flavour, name)), **options)
    stop = options.get("stop_time", 20.0)
    assert result["time"][-1] == pytest.approx(stop)
    if "output_interval" in options:
        assert len(result) == 2001


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", NAMES)
def test_every_fmu_declares_variable_steps_and_keeps_its_10ms_experiment(fmu_dir, flavour, name):
    with zipfile.ZipFile(fmu_path(fmu_dir, flavour, name)) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    cosim = root.find("CoSimulation")
    assert cosim.get("canHandleVariableCommunicationStepSize") == "true"
    assert float(root.find("DefaultExperiment").get("stepSize")) == float(BASE)
    if flavour == "fmi3":
        assert float(cosim.get("fixedInternalStepSize")) == float(BASE)


def declared_reals(fmu: Path) -> list[ElementTree.Element]:
    """The Float64 (FMI 3.0) or Real (FMI 2.0) elements of ``fmu``'s model description, each
    with its variable's name in ``name``."""
    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    found = []
    for variable in root.find("ModelVariables"):
        real = variable if variable.tag == "Float64" else variable.find("Real")
        if real is not None:
            real.set("name", variable.get("name"))
            found.append(real)
    return found


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", NAMES)
def test_every_declared_number_round_trips_and_every_start_is_what_a_fresh_instance_holds(
        fmu_dir, folders, flavour, name):
    reals = declared_reals(fmu_path(fmu_dir, flavour, name))
    texts = [real.get(key) for real in reals for key in ("start", "min", "max", "nominal") if real.get(key)]
    assert texts and all(text == repr(float(text)) for text in texts), [t for t in texts if t != repr(float(t))]
    instance = open_instance(fmu_dir, folders, flavour, name, initialize=False)
    started = [real for real in reals if real.get("start") is not None and real.get("name") != "time"]
    held = instance.get(*(real.get("name") for real in started))
    declared = [float(real.get("start")) for real in started]
    assert held == declared, [(r.get("name"), h, d) for r, h, d in zip(started, held, declared) if h != d]
    instance.close()


TICKS = 300
"""Length of the reference run of the property test below, in 10 ms ticks."""


@pytest.fixture(scope="module")
def reference(fmu_dir, folders) -> list[list[float]]:
    """NACPG's outputs after each of TICKS ticks (index 0: before the first), inputs at start."""
    instance = open_instance(fmu_dir, folders, "fmi2", "NACPG")
    rows = [instance.get(*outputs_of(instance))]
    for _ in range(TICKS):
        instance.step()
        rows.append(instance.get(*outputs_of(instance)))
    instance.close()
    return rows


STEP_SIZES = st.one_of(st.sampled_from([0.01, 0.02, 0.05, 0.1]),
                       st.floats(min_value=1e-6, max_value=0.05, allow_nan=False),
                       st.sampled_from([1e-12, 0.001, 0.0025, 0.015]))
"""Whole multiples of 10 ms, steps anywhere in between, and the steps hosts use."""


@settings(max_examples=max(settings.default.max_examples // 5, 1))
@given(sizes=st.lists(STEP_SIZES, min_size=1, max_size=60))
@example(sizes=[0.01, 0.01, 1e-05, 0.01, 0.01])  # a step of the point's tolerance: the time follows the host's
def test_any_sequence_of_steps_keeps_the_tick_count_and_native_equals_python(fmu_dir, folders, reference, sizes):
    """After every step of a host that sums its time t, NACPG is at tick floor(t / 10 ms + tol)
    (its outputs are the reference run's there), in both flavours alike."""
    instances = [open_instance(fmu_dir, folders, flavour, "NACPG") for flavour in ("fmi2", "python")]
    names = outputs_of(instances[0])
    for size in sizes:
        if instances[0].time + size > TICKS * float(BASE):
            break
        rows = []
        for instance in instances:
            instance.step(size)
            rows.append(instance.get(*names))
        tick = math.floor(instances[0].time / float(BASE) + float(TOLERANCE))
        assert rows[0] == rows[1] == reference[tick], (instances[0].time, tick)
    for instance in instances:
        assert not [text for status, text in instance.messages if status >= FmiStatus.Error]
        instance.close()


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_a_step_of_more_ticks_than_an_int_holds_is_refused_unless_a_whole_multiple(fmu_dir, folders, flavour):
    """From t = 2 ms, a step of 3e7 s + 6 ms holds 3e9 ticks and ends 8 ms after the last."""
    instance = open_instance(fmu_dir, folders, flavour, "NACPG")
    instance.step(0.002)
    before = instance.get(*outputs_of(instance))
    with pytest.raises(FMICallException, match="status 3" if instance.native else "discard"):
        instance.slave.doStep(instance.time, 3e7 + 0.006)
    errors = [text for status, text in instance.messages if status >= FmiStatus.Error]
    assert len(errors) == 1 and errors[0].endswith(
        "communication step 30000000.006 s holds more than 2147483647 base steps and is not a whole multiple of the "
        "0.01 s base step; the step is refused"), errors
    assert instance.get(*outputs_of(instance)) == before
    instance.step(0.018)  # the instance goes on, and ticks at 20 ms
    assert instance.get(*outputs_of(instance)) != before
    instance.close()


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("name", ("NACPG", "RoboticFish"))
def test_a_state_saved_between_ticks_restores_the_time_and_the_tick_count(fmu_dir, folders, flavour, name):
    """Saved at t = 5 ms, between two ticks: restored, the same steps give the same outputs."""
    instance = open_instance(fmu_dir, folders, flavour, name, start={DRIVEN[name]: 0.3})
    names, (save, restore) = outputs_of(instance), (getattr(instance.slave, call) for call in instance.STATE_CALLS[::3])
    instance.step(0.005)
    saved, saved_at = save(), instance.time

    def go_on() -> list[list[float]]:
        rows = []
        for size in (0.01, 0.0035, 0.0215):
            instance.step(size)
            rows.append(instance.get(*names))
        return rows

    first = go_on()
    restore(saved)
    instance.time = saved_at
    assert go_on() == first
    instance.close()
