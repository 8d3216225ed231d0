"""Swimming metrics on synthetic trajectories whose answers are known in closed form."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.fish import metrics

STEP = 0.01


def weaving_swim(speed, heading, swing, frequency, duration=6.0):
    """Head moving at ``speed`` along ``heading`` with a sideways velocity swing (p-p) ``swing``."""
    t = np.arange(round(duration / STEP) + 1) * STEP
    along = np.array([math.cos(heading), math.sin(heading)])
    normal = np.array([-along[1], along[0]])
    omega = 2 * math.pi * frequency
    lateral_velocity = swing / 2 * np.cos(omega * t)
    lateral_position = swing / 2 / omega * np.sin(omega * t)
    position = np.outer(speed * t, along) + np.outer(lateral_position, normal)
    velocity = np.outer(np.full_like(t, speed), along) + np.outer(lateral_velocity, normal)
    return t, position[:, 0], position[:, 1], velocity[:, 0], velocity[:, 1]


@settings(max_examples=30, deadline=None)
@given(speed=st.floats(0.05, 1.0), heading=st.floats(-math.pi, math.pi),
       swing=st.floats(0.0, 0.3), frequency=st.sampled_from([0.5, 1.0, 2.0]))
def test_speed_and_swing_of_a_weaving_straight_swim(speed, heading, swing, frequency):
    t, x, y, vx, vy = weaving_swim(speed, heading, swing, frequency)
    period = 1 / frequency
    assert metrics.mean_speed(t, x, y, period, settle=1.0) == pytest.approx(speed, rel=1e-9)
    direction = metrics.mean_path_direction(t, x, y, period, settle=1.0)
    assert direction == pytest.approx([math.cos(heading), math.sin(heading)], abs=1e-9)
    zeros = np.zeros_like(t)
    measured = metrics.lateral_velocity_swing(t, x, y, zeros + heading, vx, vy, zeros, period, 1.0)
    assert measured == pytest.approx(swing, rel=2e-3, abs=1e-12)


def test_swing_at_a_head_point_adds_the_yaw_rate_lever():
    t = np.arange(401) * STEP
    psi = 0.1 * np.sin(2 * math.pi * t)
    r = 0.1 * 2 * math.pi * np.cos(2 * math.pi * t)
    x, y, vx, vy = 0.3 * t, 0 * t, 0.3 + 0 * t, 0 * t
    nose = metrics.head_point_offset("nose", head_length=0.25, head_joint_offset=0.125)
    assert nose == 0.125
    swing = metrics.lateral_velocity_swing(t, x, y, psi, vx, vy, r, 1.0, point_offset=nose)
    assert swing == pytest.approx(2 * 0.125 * 0.1 * 2 * math.pi, rel=1e-3)
    with pytest.raises(ValueError, match="unknown head point 'tail'"):
        metrics.head_point_offset("tail", 0.25, 0.125)


def test_yaw_strouhal_body_lengths_and_cost_of_transport():
    t = np.arange(501) * STEP
    psi = 0.2 * np.sin(2 * math.pi * t)
    assert metrics.yaw_peak_to_peak(t, psi, 1.0, settle=1.0) == pytest.approx(0.4, rel=1e-3)
    assert metrics.strouhal_number(1.0, 0.1, 0.3) == pytest.approx(1 / 3)
    assert metrics.body_lengths_per_second(0.3, 0.5) == pytest.approx(0.6)
    x, y = 0.3 * t, 0 * t
    shaft_energy = 2.0 * t  # 2 W for 4 s over 1.2 m
    cot = metrics.cost_of_transport(t, x, y, shaft_energy, mass=2.0, period=1.0, settle=1.0)
    assert cot == pytest.approx(2.0 * 4 / (2.0 * metrics.GRAVITY * 1.2))
    tip_y = 0.05 * np.sin(2 * math.pi * t)
    assert metrics.lateral_excursion(t, x, y, x - 0.5, tip_y, 1.0, 1.0) == pytest.approx(0.1, rel=1e-3)


def test_too_short_or_motionless_records_are_refused():
    t = np.arange(51) * STEP
    with pytest.raises(ValueError, match="less than one period"):
        metrics.mean_speed(t, t, t, period=1.0)
    still = np.arange(201) * STEP
    with pytest.raises(ValueError, match="did not move"):
        metrics.mean_path_direction(still, 0 * still, 0 * still, 1.0)
    with pytest.raises(ValueError, match="period = 0"):
        metrics.whole_periods(still, 0.0)


def circling_swim(radius, speed, centre, phase, left=True, duration=6.0):
    """The head on a circle of ``radius`` about ``centre`` at ``speed`` from the angle ``phase``,
    heading along it (counter-clockwise if ``left``)."""
    t = np.arange(round(duration / STEP) + 1) * STEP
    sense = 1.0 if left else -1.0
    angle = phase + sense * speed / radius * t
    x, y = centre[0] + radius * np.cos(angle), centre[1] + radius * np.sin(angle)
    return t, x, y, angle + sense * math.pi / 2


@settings(max_examples=60, deadline=None)
@given(radius=st.floats(0.05, 50.0), speed=st.floats(0.05, 1.0), phase=st.floats(-math.pi, math.pi),
       centre=st.tuples(st.floats(-100.0, 100.0), st.floats(-100.0, 100.0)), left=st.booleans())
def test_a_circle_gives_its_radius_centre_yaw_rate_and_speed(radius, speed, phase, centre, left):
    """To 1e-6 relative, from an arc of a degree and a half (a 50 m circle at 0.05 m/s for 5 s)
    to 16 turns (5 cm at 1 m/s), the path sampled every 10 ms."""
    t, x, y, psi = circling_swim(radius, speed, centre, phase, left)
    sense = 1.0 if left else -1.0
    assert metrics.mean_yaw_rate(t, psi, 1.0, settle=1.0) == pytest.approx(sense * speed / radius, rel=1e-9)
    curvature = metrics.path_curvature(t, x, y, psi, 1.0, settle=1.0)
    assert curvature == pytest.approx(sense / radius, rel=1e-6)
    assert metrics.turning_radius(curvature) == pytest.approx(radius, rel=1e-6)
    assert metrics.path_speed(t, x, y, psi, 1.0, settle=1.0) == pytest.approx(speed, rel=1e-6)
    A, B, C, _ = metrics.fit_circle(metrics.circle_moments(x - x[0], y - y[0]))
    assert [x[0] - B / (2 * A), y[0] - C / (2 * A)] == pytest.approx(list(centre), abs=1e-6 * radius)


def test_a_wrapped_heading_turns_as_the_unwrapped_one():
    t, x, y, psi = circling_swim(0.2, 0.3, (0.0, 0.0), 0.0)
    wrapped = np.angle(np.exp(1j * psi))
    assert np.ptp(wrapped) < 2 * math.pi < metrics.turned_angle(t, psi, 1.0)
    assert metrics.mean_yaw_rate(t, wrapped, 1.0) == pytest.approx(1.5, rel=1e-9)
    assert metrics.path_speed(t, x, y, wrapped, 1.0) == pytest.approx(0.3, rel=1e-6)


def test_a_straight_swim_has_no_curvature_and_its_mean_speed_along_the_path():
    """A weaving straight swim: the fit is a line (curvature within rounding of 0), the turning
    radius beyond 10^6 m, and the speed along the path the mean speed."""
    t, x, y, vx, vy = weaving_swim(0.3, 0.7, 0.1, 1.0)
    psi = np.full_like(t, 0.7) + 0.1 * np.sin(2 * math.pi * t)
    assert metrics.mean_yaw_rate(t, psi, 1.0, settle=1.0) == pytest.approx(0.0, abs=1e-12)
    curvature = metrics.path_curvature(t, x, y, psi, 1.0, settle=1.0)
    assert abs(curvature) < 1e-6
    assert metrics.turning_radius(curvature) > 1e6
    assert metrics.turning_radius(0.0) == math.inf
    assert metrics.path_speed(t, x, y, psi, 1.0, settle=1.0) == metrics.mean_speed(t, x, y, 1.0, settle=1.0)
    line = metrics.fit_circle(metrics.circle_moments(np.linspace(0.0, 3.0, 50), np.linspace(1.0, -2.0, 50)))
    assert abs(line[0]) < 1e-12  # A = 0: a line, B x + C y + D = 0
    with pytest.raises(ValueError, match="fewer than three points"):
        metrics.fit_circle(metrics.circle_moments([0.0, 1.0], [0.0, 1.0]))
