"""The swing definitions (frame and head point) on trajectories whose answers are known."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.fish import metrics
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.simulation import PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, simulate, sinusoidal_gait
from nacpg_cosim.rl.swim import SwingDefinition

STEP = 0.001
OMEGA = 2 * math.pi


def yawing_surge(surge, yaw_amplitude, duration=4.0):
    """The head's centre of mass moving along its own axis at ``surge`` while the head yaws
    psi = yaw_amplitude sin(2 pi t) about it: positions integrated by the trapezoid rule."""
    t = np.arange(round(duration / STEP) + 1) * STEP
    psi = yaw_amplitude * np.sin(OMEGA * t)
    r = yaw_amplitude * OMEGA * np.cos(OMEGA * t)
    vx, vy = surge * np.cos(psi), surge * np.sin(psi)
    x = np.concatenate([[0.0], np.cumsum((vx[1:] + vx[:-1]) / 2 * STEP)])
    y = np.concatenate([[0.0], np.cumsum((vy[1:] + vy[:-1]) / 2 * STEP)])
    return t, x, y, psi, vx, vy, r


def swing(trajectory, frame, offset=0.0, settle=1.0):
    return metrics.velocity_swing(*trajectory, period=1.0, settle=settle, frame=frame,
                                  point_offset=offset)


@settings(max_examples=25, deadline=None)
@given(surge=st.floats(0.0, 0.5), yaw=st.floats(0.01, 0.5))
def test_a_yaw_about_the_centre_of_mass_reads_no_head_frame_sway_there(surge, yaw):
    trajectory = yawing_surge(surge, yaw)
    assert swing(trajectory, "head") == pytest.approx(0.0, abs=1e-12)
    # a point on the head's axis sways with the yaw rate's lever: d * p-p(r) = 2 d yaw omega
    assert swing(trajectory, "head", offset=0.125) == pytest.approx(2 * 0.125 * yaw * OMEGA, rel=1e-6)
    if surge > 0.05:  # the world frame sees the surge turned sideways: p-p of surge sin(psi)
        world = swing(trajectory, "world")
        assert world == pytest.approx(2 * surge * math.sin(yaw), rel=2e-3)


@settings(max_examples=25, deadline=None)
@given(speed=st.floats(0.05, 1.0), heading=st.floats(-math.pi, math.pi), sway=st.floats(0.0, 0.3),
       offset=st.floats(-0.2, 0.2))
def test_a_sway_at_constant_heading_reads_the_same_in_both_frames(speed, heading, sway, offset):
    t = np.arange(4001) * STEP
    along = np.array([math.cos(heading), math.sin(heading)])
    normal = np.array([-along[1], along[0]])
    lateral = sway / 2 * np.cos(OMEGA * t)
    position = np.outer(speed * t, along) + np.outer(sway / 2 / OMEGA * np.sin(OMEGA * t), normal)
    velocity = np.outer(np.full_like(t, speed), along) + np.outer(lateral, normal)
    trajectory = (t, position[:, 0], position[:, 1], np.full_like(t, heading), velocity[:, 0],
                  velocity[:, 1], np.zeros_like(t))
    head, world = swing(trajectory, "head", offset), swing(trajectory, "world", offset)
    assert head == pytest.approx(sway, rel=1e-6, abs=1e-12)
    assert world == pytest.approx(head, rel=1e-6, abs=1e-12)


@settings(max_examples=20, deadline=None)
@given(angle=st.floats(-math.pi, math.pi), shift=st.tuples(st.floats(-5, 5), st.floats(-5, 5)),
       offset=st.sampled_from([0.0, 0.125, -0.125, -0.08]))
def test_both_frames_ignore_where_the_tank_is_and_how_it_is_turned(angle, shift, offset):
    t, x, y, psi, vx, vy, r = yawing_surge(0.3, 0.3)
    y = y + 0.02 * np.sin(OMEGA * t)  # and some sway of the centre of mass as well
    vy = vy + 0.02 * OMEGA * np.cos(OMEGA * t)
    c, s = math.cos(angle), math.sin(angle)
    turned = (t, c * x - s * y + shift[0], s * x + c * y + shift[1], psi + angle,
              c * vx - s * vy, s * vx + c * vy, r)
    for frame in metrics.SWING_FRAMES:
        assert swing(turned, frame, offset) == pytest.approx(swing((t, x, y, psi, vx, vy, r), frame, offset),
                                                             rel=1e-9, abs=1e-12)


def test_the_head_frame_reading_is_the_models_own_sway_output():
    params = FishParameters()
    gait = sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, frequency=1.0)
    trajectory = simulate(gait, 4.0, params)
    psi, vx, vy, r = (trajectory[name] for name in ("psi", "vx", "vy", "r"))
    assert metrics.head_frame_sway_velocity(psi, vx, vy, r) == pytest.approx(trajectory["v"], abs=1e-12)
    t, x, y = trajectory.time, trajectory["x"], trajectory["y"]
    head = metrics.velocity_swing(t, x, y, psi, vx, vy, r, 1.0, 2.0, "head")
    world = metrics.velocity_swing(t, x, y, psi, vx, vy, r, 1.0, 2.0, "world")
    # the initial gait's head yaws about 33 deg p-p: the head frame turns with it and reads less
    assert 0.07 < head < 0.8 * world


def test_swing_definitions_name_their_point_and_refuse_unknown_frames():
    assert SwingDefinition().label == "head frame, centre_of_mass"
    assert SwingDefinition("world", -0.08).label == "world frame, -0.08 m"
    assert SwingDefinition("head", "nose").offset(0.25, 0.125) == 0.125
    assert SwingDefinition("head", "joint_1").offset(0.25, 0.1) == -0.1
    assert SwingDefinition("world", -0.08).offset(0.25, 0.125) == -0.08
    t, x, y, psi, vx, vy, r = yawing_surge(0.3, 0.2)
    with pytest.raises(ValueError, match="unknown swing frame 'body'; known: \\['head', 'world'\\]"):
        metrics.velocity_swing(t, x, y, psi, vx, vy, r, 1.0, frame="body")
