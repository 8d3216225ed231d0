"""Heading and course metrics on signals whose answers are known in closed form."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.heading import metrics

STEP = 0.01
angles = st.floats(-50.0, 50.0, allow_nan=False)


@given(angle=angles)
def test_wrap_is_in_range_the_same_direction_and_odd(angle):
    wrapped = metrics.wrap(angle)
    assert -math.pi < wrapped <= math.pi
    assert math.cos(wrapped) == pytest.approx(math.cos(angle), abs=1e-12)
    assert math.sin(wrapped) == pytest.approx(math.sin(angle), abs=1e-12)
    if abs(wrapped) < math.pi:
        assert metrics.wrap(-angle) == -wrapped


def test_wrap_keeps_angles_in_range_and_sends_minus_pi_to_pi():
    inside = np.linspace(-3.14, 3.14, 101)
    assert np.array_equal(metrics.wrap(inside), inside)
    assert metrics.wrap(-math.pi) == math.pi == metrics.wrap(3 * math.pi)


def first_order_step(target, tau, since=2.0, duration=20.0, turns=0):
    """psi holds 0, then follows target (1 - exp(-(t - since)/tau)); ``turns`` whole circles added."""
    t = np.arange(round(duration / STEP) + 1) * STEP
    command = np.where(t >= since - 1e-9, target, 0.0)
    psi = np.where(t >= since - 1e-9, target * (1 - np.exp(-(t - since) / tau)), 0.0) + 2 * math.pi * turns
    return t, psi, command


@settings(max_examples=40)
@given(target=st.floats(0.2, 3.0).flatmap(lambda v: st.sampled_from([v, -v])), tau=st.floats(0.2, 2.0),
       band_deg=st.floats(1.0, 8.0), turns=st.integers(-3, 3))
def test_a_first_order_step_reaches_and_settles_in_the_band_at_tau_log_ratio(target, tau, band_deg, turns):
    band = math.radians(band_deg)
    t, psi, command = first_order_step(target, tau, turns=turns)
    expected = tau * math.log(abs(target) / band)  # |target| exp(-t/tau) = band
    if expected <= 0:
        expected = 0.0
    assert metrics.last_command_change(t, command) == pytest.approx(2.0)
    for measured in (metrics.time_to_within(t, psi, command, band), metrics.settling_time(t, psi, command, band)):
        assert expected <= measured + 1e-9 <= expected + STEP + 1e-9
    assert metrics.overshoot(t, psi, command) < 1e-15


@settings(max_examples=40)
@given(target=st.floats(0.3, 3.0), zeta=st.floats(0.1, 0.8), natural=st.floats(1.0, 4.0), sign=st.sampled_from([1, -1]))
def test_overshoot_of_an_underdamped_second_order_step(target, zeta, natural, sign):
    t = np.arange(3001) * STEP
    damped = natural * math.sqrt(1 - zeta**2)
    decay = np.exp(-zeta * natural * t)
    response = 1 - decay * (np.cos(damped * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(damped * t))
    psi, command = sign * target * response, np.full_like(t, sign * target)
    expected = target * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert metrics.overshoot(t, psi, command) == pytest.approx(expected, rel=1e-3)
    mirrored = metrics.overshoot(t, -psi, -command)
    assert mirrored == metrics.overshoot(t, psi, command)


def test_a_signal_that_leaves_the_band_at_the_end_never_settles():
    t = np.arange(1001) * STEP
    psi = np.where(t < 9.0, 1.0, 0.5)
    command = np.ones_like(t)
    assert metrics.time_to_within(t, psi, command) == 0.0
    assert metrics.settling_time(t, psi, command) == math.inf
    assert metrics.time_to_within(t, psi * 0, command) == math.inf


def test_settling_time_counts_from_the_last_excursion():
    t = np.arange(1001) * STEP
    psi = np.where((t > 3.0) & (t < 4.0), 0.2, 0.0)
    command = np.zeros_like(t)
    assert metrics.settling_time(t, psi, command, since=0.0) == pytest.approx(4.0)
    assert metrics.time_to_within(t, psi, command, since=3.5) == pytest.approx(0.5)


@given(error=st.floats(-3.0, 3.0), turns=st.integers(-5, 5))
def test_rms_of_a_constant_error_is_its_size_whatever_the_turns(error, turns):
    t = np.arange(101) * STEP
    psi = np.full_like(t, 0.3 + 2 * math.pi * turns)
    assert metrics.rms_heading_error(t, psi, psi - 2 * math.pi * turns + error) == pytest.approx(abs(error), abs=1e-12)


def test_rms_of_a_sine_error_over_a_window():
    t = np.arange(1001) * STEP
    psi = 0.4 * np.sin(2 * math.pi * t)
    assert metrics.rms_heading_error(t, psi, 0 * t, since=1.0, until=9.0) == pytest.approx(0.4 / math.sqrt(2), rel=1e-3)
    with pytest.raises(ValueError, match="no samples between 11"):
        metrics.rms_heading_error(t, psi, 0 * t, since=11.0)


def test_bad_band_and_late_since_are_named():
    t = np.arange(11) * STEP
    with pytest.raises(ValueError, match="band = 0.0 rad must be > 0"):
        metrics.settling_time(t, t, t, band=0.0)
    with pytest.raises(ValueError, match="since = 5.0 s"):
        metrics.overshoot(t, t, t, since=5.0)


SQUARE = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0)]


@given(along=st.floats(0.0, 2.0), offset=st.floats(-0.9, 0.9), side=st.integers(0, 3))
def test_course_distance_is_the_offset_from_the_nearest_leg_of_a_square(along, offset, side):
    # ``offset`` to the left of leg ``side`` (inside the square when > 0), ``along`` it: outside, the
    # leg is nearest; inside, the leg or one of the two legs through its ends
    start, end = np.array(SQUARE[side]), np.array(SQUARE[side + 1])
    direction = (end - start) / 2.0
    x, y = start + along * direction + offset * np.array([-direction[1], direction[0]])
    expected = min(offset, along, 2.0 - along) if offset > 0 else -offset
    assert metrics.course_distance([x], [y], SQUARE)[0] == pytest.approx(expected, abs=1e-12)


def test_course_error_of_a_path_parallel_to_a_leg():
    x = np.linspace(0.5, 1.5, 11)
    assert metrics.course_error(x, np.full_like(x, 0.1), SQUARE) == pytest.approx(0.1)
    assert metrics.course_error([3.0], [1.0], [(0.0, 0.0), (2.0, 0.0)]) == pytest.approx(math.sqrt(2))
    with pytest.raises(ValueError, match=r"two or more \(x, y\) pairs, not an array of shape \(1, 2\)"):
        metrics.course_distance([0.0], [0.0], [(1.0, 2.0)])
