"""The fish's parameters, body layout, servo model, and the C kernel against the numpy reference."""

import ctypes
import dataclasses
import logging
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.fish import kernel, model
from nacpg_cosim.fish.bodies import STATE_SIZE, build_layout, initial_state
from nacpg_cosim.fish.parameters import FishParameters, ParameterError, get_scalar, scalar_parameters, with_scalar
from nacpg_cosim.fish.servo import limit_command
from nacpg_cosim.fish.swimmer import CompiledSwimmer, ReferenceSwimmer, make_swimmer

DEFAULT = FishParameters()
LAYOUT = build_layout(DEFAULT)


def random_states(count, seed=0):
    """States and commands spread over what a swimming fish visits, and beyond."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        state = np.concatenate([rng.normal(0, 1, 3), rng.normal(0, 0.5, 3),
                                rng.uniform(-0.8, 0.8, 4), rng.normal(0, 3, 4), rng.normal(0, 1, 2)])
        yield state, rng.uniform(-0.8, 0.8, 4)


def test_defaults_give_the_totals_of_the_model_page():
    assert DEFAULT.total_mass == pytest.approx(2.115, abs=0.005)  # the page rounds to 2.12
    assert DEFAULT.body_length == pytest.approx(0.533, abs=0.0005)
    # The head is the neutrally buoyant ellipsoid of its axes: rho pi/6 L W H = 1.414 kg.
    assert math.pi / 6 * 0.25 * 0.09 * 0.12 * 1000 == pytest.approx(DEFAULT.head_mass, rel=0.005)


def test_added_mass_ratios_match_the_model_page():
    ratio = LAYOUT.m22 / LAYOUT.mass
    assert ratio[1:5] == pytest.approx([1.67] * 4, abs=0.15)
    assert ratio[5] == pytest.approx(11.8, abs=0.1)


def test_every_field_is_flattened_with_a_unit_and_round_trips():
    specs = scalar_parameters()
    assert len(specs) == len(dataclasses.fields(FishParameters)) + 3 * 3  # three 4-tuples
    assert {"head.length", "link_3.width", "fin.area", "servo.rate_limit"} <= {s.name for s in specs}
    for spec in specs:
        assert spec.unit and spec.description
        value = get_scalar(DEFAULT, spec.name)
        changed = with_scalar(DEFAULT, spec.name, value * 0.9 if value else 0.01)
        assert get_scalar(changed, spec.name) == pytest.approx(value * 0.9 if value else 0.01)


PHYSICAL = [s.name for s in scalar_parameters()
            if s.unit in ("m", "m2", "kg", "kg/m3") and not s.name.startswith("initial.")]
"""Lengths, areas, masses and the density: each must be > 0."""


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(PHYSICAL), value=st.floats(max_value=0.0) | st.just(math.nan))
def test_non_positive_dimensions_and_masses_are_refused_by_name(name, value):
    with pytest.raises(ParameterError) as caught:
        with_scalar(DEFAULT, name, value)
    assert caught.value.name == name
    assert name in str(caught.value) and repr(value) in str(caught.value)


@settings(max_examples=40, deadline=None)
@given(name=st.sampled_from([s.name for s in scalar_parameters()]),
       scale=st.floats(min_value=0.5, max_value=1.5))
def test_moderate_changes_are_accepted_and_give_a_positive_definite_mass_matrix(name, scale):
    try:
        params = with_scalar(DEFAULT, name, get_scalar(DEFAULT, name) * scale)
    except ParameterError as error:  # only the cross-checks may refuse a moderate change
        assert error.name in ("head.joint_offset", "servo.summed_angle_limit")
        return
    layout = build_layout(params)
    assert np.all(layout.mass > 0) and np.all(layout.inertia > 0)
    evaluation = model.evaluate(layout, initial_state(params), np.zeros(4))
    assert np.all(np.isfinite(evaluation.derivative))


def test_cross_checks_name_the_parameter():
    with pytest.raises(ParameterError, match=r"head.joint_offset = 0.3 must be shorter"):
        FishParameters(head_joint_offset=0.3)
    with pytest.raises(ParameterError, match="link_length"):
        FishParameters(link_length=(0.1, 0.1))


def test_command_limits_clamp_each_joint_then_scale_the_sum():
    limit, summed = DEFAULT.servo_angle_limit, DEFAULT.servo_summed_angle_limit
    inside = [0.1, -0.2, 0.3, 0.4]
    assert limit_command(inside, limit, summed) == (inside, False)
    limited, changed = limit_command([2.0, 0.0, 0.0, 0.0], limit, summed)
    assert changed and limited == [limit, 0.0, 0.0, 0.0]
    limited, changed = limit_command([1.0] * 4, limit, summed)
    assert changed and sum(limited) == pytest.approx(summed)
    assert limited == pytest.approx([summed / 4] * 4)


def servo_response(command, duration, params=DEFAULT):
    swimmer = make_swimmer(params)
    swimmer.command[:] = command
    thetas, rates = [], []
    for _ in range(round(duration / swimmer.step)):
        swimmer.advance()
        thetas.append(swimmer.state[6:10])
        rates.append(swimmer.state[10:14])
    return np.array(thetas), np.array(rates)


def test_servo_step_is_critically_damped_and_rate_limited():
    # A small step: linear, critically damped: no overshoot, 1 - (1 + wn t) e^(-wn t) at 50 ms.
    theta, _ = servo_response([0.05, 0.0, 0.0, 0.0], 0.3)
    wn, t = DEFAULT.servo_natural_frequency, 0.05
    assert theta[4, 0] == pytest.approx(0.05 * (1 - (1 + wn * t) * math.exp(-wn * t)), rel=1e-5)
    assert theta[:, 0].max() <= 0.05 + 1e-12
    # A large step: the rate limit holds, and the joint still settles without overshoot.
    theta, rate = servo_response([1.0, -1.0, 0.5, 0.0], 0.5)
    assert np.abs(rate).max() <= DEFAULT.servo_rate_limit * (1 + 1e-9)
    assert np.abs(rate).max() > 0.95 * DEFAULT.servo_rate_limit
    assert theta[-1] == pytest.approx([1.0, -1.0, 0.5, 0.0], abs=1e-3)
    assert theta[:, 0].max() <= 1.0 + 1e-9


def call_kernel(function, *arrays):
    buffers = [(ctypes.c_double * len(a))(*a) for a in arrays]
    status = function(*(ctypes.addressof(b) for b in buffers))
    assert status == 0
    return [np.array(b[:]) for b in buffers]


@pytest.fixture(scope="module")
def library():
    loaded = kernel.load_kernel()
    if loaded is None:
        pytest.skip("no C compiler: the kernel cannot be built here")
    return loaded.library


def test_kernel_equals_the_reference_evaluation(library):
    packed = LAYOUT.packed()
    for state, command in random_states(25):
        reference = model.evaluate(LAYOUT, state, command)
        *_, derivative, extra = call_kernel(library.fish_evaluate, packed, state, command,
                                            np.zeros(STATE_SIZE), np.zeros(10))
        expected = np.concatenate([reference.derivative, reference.torques,
                                   [reference.power, reference.dissipation,
                                    reference.kinetic_energy], reference.momentum])
        got = np.concatenate([derivative, extra])
        assert np.abs(got - expected).max() <= 1e-12 * (1 + np.abs(expected).max())


def test_kernel_step_equals_the_reference_step():
    compiled = make_swimmer(DEFAULT)
    assert isinstance(compiled, CompiledSwimmer)
    reference = ReferenceSwimmer(DEFAULT)
    for state, command in random_states(3, seed=1):
        for swimmer in (compiled, reference):
            swimmer.reset(state)
            swimmer.command[:] = command
            swimmer.advance(2)
        assert compiled.state == pytest.approx(reference.state, rel=1e-12, abs=1e-12)
        assert np.array(compiled.output[:]) == pytest.approx(reference.output, rel=1e-11, abs=1e-12)


@pytest.mark.parametrize("duration, expected", [
    (0.01, [0.0025] * 4), (0.015, [0.0025] * 6), (0.001, [0.001]), (1e-12, [1e-12]),
    (0.0065, [0.0025, 0.0025, 0.0065 - 0.005]), (0.0025 * (1 - 1e-12), [0.0025])])
def test_a_duration_is_whole_substeps_then_one_shortened(duration, expected):
    assert model.substeps(duration, 0.0025) == pytest.approx(expected, rel=1e-15, abs=0.0)
    assert math.fsum(model.substeps(duration, 0.0025)) == pytest.approx(duration, rel=1e-11)


@given(duration=st.floats(min_value=1e-12, max_value=0.05))
@settings(max_examples=20)
def test_kernel_integrate_equals_the_reference_and_a_whole_step_equals_advance(duration):
    compiled, reference, whole = make_swimmer(DEFAULT), ReferenceSwimmer(DEFAULT), make_swimmer(DEFAULT)
    state, command = next(random_states(1, seed=2))
    for swimmer in (compiled, reference, whole):
        swimmer.reset(state)
        swimmer.command[:] = command
    compiled.integrate(duration)
    reference.integrate(duration)
    assert compiled.state == pytest.approx(reference.state, rel=1e-12, abs=1e-12)
    assert np.array(compiled.output[:]) == pytest.approx(reference.output, rel=1e-11, abs=1e-12)
    compiled.reset(state)
    compiled.command[:] = command
    compiled.integrate(0.02)
    whole.advance(2)  # the same sub-steps, bit for bit
    assert compiled.state.tolist() == whole.state.tolist() and compiled.output[:] == whole.output[:]


def test_kernel_is_cached_by_source_hash(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = kernel.locate_kernel()
    second = kernel.locate_kernel()
    if first is None:
        pytest.skip("no C compiler")
    expected = tmp_path / "nacpg-cosim" / kernel.library_name()
    assert (first.origin, first.path) == ("compiled", expected) and first.compile_seconds > 0
    assert (second.origin, second.path) == ("cache", expected)


@pytest.fixture
def fresh_process_kernel():
    """load_kernel as in a new process; the real one is restored afterwards."""
    kernel.load_kernel.cache_clear()
    yield
    kernel.load_kernel.cache_clear()


def test_without_a_compiler_the_reference_runs_with_a_warning(tmp_path, monkeypatch, caplog,
                                                               fresh_process_kernel):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    with caplog.at_level(logging.WARNING):
        swimmer = make_swimmer(DEFAULT)
    assert isinstance(swimmer, ReferenceSwimmer)
    assert "numpy reference" in caplog.text
