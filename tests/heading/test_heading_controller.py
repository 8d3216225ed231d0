"""The heading controller's law on input sequences whose answers are known: symmetry, limits,
anti-windup, the averaging window and the waypoints."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.heading.angles import wrap
from nacpg_cosim.heading.controller import PERIOD, TURN, Course, Gains, HeadingLaw

gains = st.builds(Gains, k_p=st.floats(0.0, 5.0), k_i=st.floats(0.0, 2.0), b_max=st.floats(0.05, 1.0),
                  weights=st.tuples(*[st.floats(-1.0, 1.0)] * 4), window=st.floats(0.01, 2.0))
headings = st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=150)


def outputs(law: HeadingLaw) -> tuple:
    return (law.u, law.integral, law.error, law.psi_mean, *law.offsets)


@given(gains=gains, psi=headings, command=st.floats(-4.0, 4.0))
def test_a_mirrored_run_gives_the_mirrored_outputs_bit_for_bit_within_the_limits(gains, psi, command):
    law, mirrored = HeadingLaw(gains), HeadingLaw(gains)
    for value in psi:
        law.tick(value, command)
        mirrored.tick(-value, -command)
        if abs(law.error) < math.pi and all(abs(wrap(s - value)) < math.pi for s in law.samples):
            assert outputs(mirrored) == tuple(-v for v in outputs(law))
        assert abs(law.u) <= gains.b_max
        assert all(abs(b) <= gains.b_max * abs(w) for b, w in zip(law.offsets, gains.weights))


def test_a_positive_error_turns_left_through_negative_offsets():
    law = HeadingLaw(Gains(k_p=1.0, k_i=0.0, b_max=1.0))
    law.tick(0.0, 0.2)
    assert law.u == pytest.approx(0.2) and law.offsets == [TURN * 0.2] * 4 and TURN == -1.0


@given(k_p=st.floats(0.1, 3.0), k_i=st.floats(1.0, 5.0), b_max=st.floats(0.05, 1.0), error=st.floats(0.2, 3.0))
def test_the_integral_does_not_wind_up_while_the_output_is_saturated(k_p, k_i, b_max, error):
    law = HeadingLaw(Gains(k_p=k_p, k_i=k_i, b_max=b_max, window=PERIOD))
    for _ in range(600):  # 6 s of a large error held: saturated after 5 s at most
        law.tick(0.0, error)
        # it integrates only until k_p e + I passes b_max, one tick's increment beyond at most
        assert law.integral <= max(0.0, b_max - k_p * error) + k_i * error * PERIOD + 1e-12
    assert law.u == b_max
    held = law.integral
    law.tick(0.0, -error)  # so the output leaves the limit as soon as the error turns
    assert law.u == max(-b_max, -k_p * error + held)


def test_without_saturation_the_integral_is_the_sum_of_the_errors():
    law = HeadingLaw(Gains(k_p=0.1, k_i=0.5, b_max=1.0))
    for _ in range(100):
        law.tick(0.0, 0.1)
    assert law.integral == pytest.approx(0.5 * 0.1 * 100 * PERIOD, rel=1e-12)


@settings(max_examples=20)
@given(amplitude=st.floats(0.0, 1.0), mean=st.floats(-20.0, 20.0), periods=st.integers(1, 3))
def test_the_window_average_removes_a_gait_period_ripple_and_keeps_the_turns(amplitude, mean, periods):
    law = HeadingLaw(Gains(window=1.0))
    for k in range(100 * periods):
        law.tick(mean + amplitude * math.sin(2 * math.pi * k * PERIOD), 0.0)
        assert len(law.samples) == min(k + 1, 100)
    assert law.psi_mean == pytest.approx(mean, abs=1e-9)
    assert law.error == pytest.approx(wrap(-mean), abs=1e-9)


SQUARE = ((2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (0.0, 0.0))


def test_waypoints_are_taken_in_order_within_the_acceptance_radius():
    law = HeadingLaw(course=Course(SQUARE, acceptance_radius=0.5))
    law.tick(0.0, 1.0, 0.0, 0.0)  # the command input is ignored in waypoint mode
    assert (law.reached, law.heading_cmd) == (0, 0.0)
    law.tick(0.0, 1.0, 1.75, 0.25)  # within 0.5 m of (2, 0): steer to (2, 2)
    assert law.reached == 1 and law.heading_cmd == math.atan2(1.75, 0.25)
    law.tick(0.0, 1.0, 1.75, 1.75)
    assert law.reached == 2 and law.heading_cmd == math.atan2(0.25, -1.75)
    law.tick(0.0, 1.0, 0.25, 2.0)
    assert law.reached == 3 and law.heading_cmd == math.atan2(-2.0, -0.25)
    law.tick(0.0, 1.0, 0.0, 0.25)  # the last: the heading to it is kept
    assert law.reached == 4 and law.heading_cmd == math.atan2(-2.0, -0.25)
    law.tick(0.0, 1.0, 5.0, 5.0)
    assert law.heading_cmd == math.atan2(-2.0, -0.25)


@pytest.mark.parametrize("make, message", [
    (lambda: Gains(k_p=-1.0), "k_p = -1.0 must be finite and >= 0"),
    (lambda: Gains(b_max=1.5), "b_max = 1.5 must be > 0 and <= 1"),
    (lambda: Gains(window=0.0), "window = 0.0 s must be within 0.01 .. 2 s"),
    (lambda: Gains(weights=(1.0, 2.0, 0.0, 0.0)), r"weights = \(1.0, 2.0, 0.0, 0.0\) must be 4 values in \[-1, 1\]"),
    (lambda: Course(((0.0, 0.0),) * 9), "9 waypoints given; at most 8"),
    (lambda: Course(acceptance_radius=0.0), "acceptance_radius = 0.0 m must be finite and > 0"),
])
def test_bad_parameters_are_named_with_their_value(make, message):
    with pytest.raises(ValueError, match=message):
        make()
