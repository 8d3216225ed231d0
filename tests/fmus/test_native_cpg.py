"""The native NACPG.fmu and HopfCPG.fmu (C models behind the FMI wrapper) against the pure models.

Property tests: 60 s runs (6000 updates) that start anywhere in the documented ranges and change
every input abruptly at random times, with communication steps of 1 to 5 updates, through fmpy
(tests/fmi_host.py). The native FMUs must give the pure Python models' theta, x and y within
1e-12 (bit for bit, in fact); the Hopf FMU must refuse to step, with fmi2Discard, once its state
is no longer finite. ``pytest -s`` prints the largest difference seen.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from fmi_host import FMICallException, Instance
from fmpy import extract
from hypothesis import given, seed, settings
from hypothesis import strategies as st
from test_nacpg_fmu import JOINTS, OUTPUTS, apply_to_model, model_like, model_outputs

from nacpg_cosim.nacpg import RANGES, HopfCPG, chain, fully_connected, phases_from_lags
from nacpg_cosim.orchestration.errors import FmiStatus

pytestmark = pytest.mark.integration

STEPS = 6000  # 60 s of 10 ms updates
STEP_SIZES = (0.01, 0.02, 0.03, 0.05)  # a doStep of k x 10 ms runs k updates
TOLERANCE = 1e-12
LAGS = ("dphi_1", "dphi_2", "dphi_3")
RHYTHM = ("omega", *(f"A_{k}" for k in JOINTS))
NACPG_INPUTS = (*RHYTHM, *(f"b_{k}" for k in JOINTS), *(f"h_a_{k}" for k in JOINTS), *LAGS)
HOPF_INPUTS = (*RHYTHM, *LAGS)
KINDS = {"omega": "omega", "A": "amplitude", "b": "offset", "h_a": "asymmetry", "dphi": "lag"}
CALM = {"omega": (0.0, 12.0), "amplitude": (0.0, 0.5)}
"""Bounds by kind of the values of a calm Hopf run, which stays finite for 60 s ..."""
DRASTIC = {"amplitude": (1.5, RANGES["amplitude"].high)}
"""... and of the changes of a drastic one, after which it mostly diverges."""
TOPOLOGIES = {"chain": chain, "fully_connected": fully_connected}


def values(name: str, bounds: dict | None = None) -> st.SearchStrategy[float]:
    """Any valid value of input ``name`` (its range in nacpg.limits, open ends excluded), within
    ``bounds`` by kind if given."""
    kind = KINDS[name if name == "omega" else name.rpartition("_")[0]]
    valid = RANGES[kind]
    low, high = (bounds or {}).get(kind, (valid.low, valid.high))
    return st.floats(low, high, exclude_min=valid.low_open and low == valid.low,
                     exclude_max=valid.high_open and high == valid.high)


def starts(inputs: tuple[str, ...], bounds: dict | None = None) -> st.SearchStrategy[dict[str, float]]:
    return st.fixed_dictionaries({name: values(name, bounds) for name in inputs})


def schedules(inputs: tuple[str, ...], bounds: dict | None = None) -> st.SearchStrategy[list[tuple[int, str, float]]]:
    """(step, name, value), in time order: every input changes at least once, at any step."""
    per_input = st.fixed_dictionaries({
        name: st.lists(st.tuples(st.integers(0, STEPS - 1), values(name, bounds)), min_size=1, max_size=3)
        for name in inputs})
    return per_input.map(lambda changes: sorted(((step, name, value) for name, events in changes.items()
                                                 for step, value in events), key=lambda event: event[0]))


STEP_PATTERNS = st.lists(st.sampled_from(STEP_SIZES), min_size=1, max_size=6)


@pytest.fixture(scope="module")
def native(fmu_dir):
    """A function that starts an instance of a native FMU, each extracted once for the module."""
    folders = {name: extract(str(fmu_dir / f"{name}.fmu")) for name in ("NACPG", "HopfCPG")}

    def start(name: str, values: dict) -> Instance:
        instance = Instance(fmu_dir / f"{name}.fmu", values, unzipped=folders[name])
        assert instance.native, f"{name}.fmu is the pythonfmu flavour"
        return instance

    return start


@pytest.fixture(scope="module")
def largest():
    """The largest difference seen by each test (and how many Hopf runs diverged), printed at the end."""
    seen: dict[str, object] = {}
    yield seen
    for name, value in seen.items():
        print(f"\n{name}: {value}")


def difference(fmu: list[float], model: list[float]) -> float:
    """Largest |fmu - model|; equal infinities and NaN against NaN count as no difference."""
    a, b = np.asarray(fmu), np.asarray(model)
    with np.errstate(invalid="ignore"):
        gap = np.where((a == b) | (np.isnan(a) & np.isnan(b)), 0.0, np.abs(a - b))
    return float(np.max(gap, initial=0.0))


def advanced(model, count: int) -> bool:
    """Step the pure model as its FMU steps it: the Hopf CPG's slave refuses a step it diverges in."""
    if isinstance(model, HopfCPG):
        return model.step_while_finite(count)
    model.step(count)
    return True


def run(instance: Instance, model, start: dict, schedule: list, sizes: list[float]) -> tuple[float, bool]:
    """Drive the FMU and the pure model alike; the largest difference, and whether a step was refused.

    The FMU ignores a value equal to the one it holds (hosts re-send inputs every step), so the
    model gets only the changes. A step in which the Hopf CPG's state would stop being finite
    must be refused by the FMU too, both staying at their last finite state.
    """
    current, lags = dict(start), [start[name] for name in LAGS]
    pending, worst, k, steps = iter(schedule), 0.0, 0, itertools.cycle(sizes)
    event = next(pending, None)
    while k < STEPS:
        while event is not None and event[0] <= k:
            _, name, value = event
            instance.set(name, value)
            if value != current[name]:
                apply_to_model(model, lags, name, value)
                current[name] = value
            event = next(pending, None)
        size = next(steps)
        count = round(size / 0.01)
        if not advanced(model, count):
            with pytest.raises(FMICallException) as refused:
                instance.step(size)
            assert refused.value.status == FmiStatus.Discard
            expected = (f"the Hopf CPG diverges (its state would not be finite) in the step from t = {model.time:g} s; "
                        "it stays at its last finite state and the step is refused")
            assert any(expected in text for _, text in instance.messages)
            outputs = instance.get(*OUTPUTS)
            assert np.all(np.isfinite(outputs))
            return max(worst, difference(outputs, model_outputs(model))), True
        instance.step(size)
        k += count
        worst = max(worst, difference(instance.get(*OUTPUTS), model_outputs(model)))
    return worst, False


@pytest.mark.parametrize("scheme", ["precise", "paper"])
@seed(20261212)
@settings(max_examples=25, deadline=None)
@given(start=starts(NACPG_INPUTS), schedule=schedules(NACPG_INPUTS), sizes=STEP_PATTERNS,
       topology=st.sampled_from(sorted(TOPOLOGIES)), h=st.sampled_from([2.0, 0.0]) | st.floats(0.0, 10.0),
       from_rest=st.booleans())
def test_native_nacpg_gives_the_pure_models_outputs(native, largest, scheme, start, schedule, sizes, topology, h,
                                                    from_rest):
    instance = native("NACPG", {**start, "scheme": scheme, "topology": topology, "h": h,
                                "start_from_rest": from_rest})
    model = model_like({**start, "start_from_rest": from_rest}, scheme, TOPOLOGIES[topology](4, h))
    try:
        assert difference(instance.get(*OUTPUTS), model_outputs(model)) == 0.0  # where both start
        worst, _ = run(instance, model, start, schedule, sizes)
    finally:
        instance.close()
    key = f"NACPG {scheme}: largest |difference| of theta, x, y"
    largest[key] = max(largest.get(key, 0.0), worst)
    assert worst <= TOLERANCE


@st.composite
def hopf_runs(draw, drastic: bool) -> tuple[dict, list, list[float]]:
    """Start values, parameters and schedule of a Hopf run: calm, or starting calm with drastic
    amplitude changes (the paper's Fig. 2(d)), after which it mostly diverges."""
    start = draw(starts(HOPF_INPUTS, CALM))
    start.update(alpha=draw(st.floats(50.0, 100.0) if drastic else st.floats(1.0, 30.0)), h=draw(st.floats(0.0, 5.0)))
    return start, draw(schedules(HOPF_INPUTS, DRASTIC if drastic else CALM)), draw(STEP_PATTERNS)


@pytest.mark.parametrize("drastic", [False, True])
@seed(20261213)
@settings(max_examples=20, deadline=None)
@given(data=st.data())
def test_native_hopf_gives_the_pure_models_outputs_and_refuses_once_diverged(native, largest, drastic, data):
    start, schedule, sizes = data.draw(hopf_runs(drastic))
    instance = native("HopfCPG", start)
    model = HopfCPG(chain(4, start["h"]), alpha=start["alpha"], omega=start["omega"],
                    amplitude=[start[f"A_{k}"] for k in JOINTS], phase=phases_from_lags([start[n] for n in LAGS]))
    try:
        assert difference(instance.get(*OUTPUTS), model_outputs(model)) == 0.0
        worst, refused = run(instance, model, start, schedule, sizes)
    finally:
        instance.close()
    key = "HopfCPG: largest |difference| of theta, x, y"
    largest[key] = max(largest.get(key, 0.0), worst)
    refusals, runs = largest.get("HopfCPG: runs refused once diverged, of", (0, 0))
    largest["HopfCPG: runs refused once diverged, of"] = (refusals + refused, runs + 1)
    assert worst <= TOLERANCE
