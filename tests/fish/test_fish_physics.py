"""The fish's physics is right, not only running: conservation, balance, symmetry, calibration.

Long swims run on the C kernel through the pure API (``fish.simulation.simulate``); the numpy
reference is the ground truth for momentum, energy and the kernel itself.
"""

import dataclasses
import math
from functools import cache

import numpy as np
import pytest
from fish_physics_checks import assert_momentum_conserved, assert_work_balances_energy, momenta, record_states
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.fish import metrics, model
from nacpg_cosim.fish.bodies import build_layout
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.simulation import (
    PAPER_INITIAL_AMPLITUDES,
    PAPER_INITIAL_PHASE_LAGS,
    radians_from_degrees,
    simulate,
    sinusoidal_gait,
    summarize,
)
from nacpg_cosim.fish.swimmer import make_swimmer

DEFAULT = FishParameters()
IDEAL_FLUID = FishParameters(drag_surge_coefficient=0.0, drag_normal_coefficient=0.0,
                             drag_friction_coefficient=0.0, drag_linear_damping=0.0,
                             fin_lift_slope=0.0, fin_drag_minimum=0.0, fin_drag_crossflow=0.0)
"""Drag and lift off: only the inviscid added-mass forces remain."""


def paper_gait(frequency=1.0):
    return sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, frequency)


@cache
def swim(amplitudes_deg=(10, 15, 20, 25), lags_deg=(30, 15, 15), frequency=1.0, duration=10.0):
    gait = sinusoidal_gait(radians_from_degrees(amplitudes_deg), radians_from_degrees(lags_deg), frequency)
    return simulate(gait, duration, DEFAULT)


def test_momentum_of_body_plus_fluid_is_conserved_without_drag_and_lift():
    states, commands = record_states(IDEAL_FLUID, paper_gait(), steps=300, substeps=32)
    assert_momentum_conserved(IDEAL_FLUID, states, commands, tolerance=1e-8)  # from rest
    # With the water's resistance on, momentum is no longer conserved.
    with_drag, _ = record_states(DEFAULT, paper_gait(), steps=300, substeps=4)
    assert np.abs(momenta(DEFAULT, with_drag, commands)).max() > 1e-2


def test_shaft_power_equals_kinetic_energy_rate_plus_dissipation_at_every_state():
    states, commands = record_states(DEFAULT, paper_gait(), steps=300, substeps=4)
    layout = build_layout(DEFAULT)
    epsilon = 1e-6
    for state, command in zip(states[::20], commands[::20]):
        evaluation = model.evaluate(layout, state, command)
        ahead = model.evaluate(layout, state + epsilon * evaluation.derivative, command)
        behind = model.evaluate(layout, state - epsilon * evaluation.derivative, command)
        kinetic_rate = (ahead.kinetic_energy - behind.kinetic_energy) / (2 * epsilon)
        assert evaluation.power == pytest.approx(kinetic_rate + evaluation.dissipation, abs=1e-4)
    assert np.abs([model.evaluate(layout, s, c).power for s, c in zip(states, commands)]).max() > 1.0


def test_shaft_work_balances_kinetic_energy_and_losses_over_a_swim():
    states, commands = record_states(DEFAULT, paper_gait(), steps=300, substeps=32)
    assert_work_balances_energy(DEFAULT, states, commands, duration=3.0, tolerance=1e-4)


def test_symmetric_gait_has_no_mean_yaw_drift_over_20_s():
    trajectory = swim(duration=20.0)
    psi = trajectory["psi"]
    period_means = psi[500:2000].reshape(15, 100).mean(axis=1)
    assert np.ptp(period_means) < 1e-3  # rad, against a yaw swing of about 0.57 rad
    assert np.ptp(psi[500:]) > 0.3
    # A tail bent by 5 degrees on joint 4 does turn the fish: the check can see a drift.
    bent = simulate(sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, 1.0,
                                    offsets=radians_from_degrees([0, 0, 0, 5])), 20.0, DEFAULT)
    bent_means = bent["psi"][500:2000].reshape(15, 100).mean(axis=1)
    assert abs(bent_means[-1] - bent_means[0]) > 0.5


def test_zero_command_glides_to_rest_and_rest_stays_rest():
    glide = simulate(lambda t: [0.0] * 4, 60.0, FishParameters(initial_surge_speed=0.3))
    speed = np.hypot(glide["vx"], glide["vy"])
    assert np.all(np.diff(speed) <= 0.0)
    assert speed[-1] == pytest.approx(0.007, rel=0.1)  # the model page: 0.007 m/s after 60 s
    assert np.abs(glide["y"]).max() < 1e-12 and np.abs(glide["psi"]).max() < 1e-12
    rest = simulate(lambda t: [0.0] * 4, 5.0, DEFAULT)
    assert np.abs(rest.outputs).max() == 0.0


def test_mirrored_commands_mirror_the_trajectory():
    gait = paper_gait()
    original = simulate(gait, 4.0, DEFAULT)
    mirrored = simulate(lambda t: [-a for a in gait(t)], 4.0, DEFAULT)
    for name in ("x", "vx", "u", "power", "kinetic_energy", "shaft_energy"):
        assert mirrored[name] == pytest.approx(original[name], abs=1e-12)
    for name in ("y", "psi", "vy", "r", "v", "theta_1", "theta_4", "tau_1", "tau_4"):
        assert mirrored[name] == pytest.approx(-original[name], abs=1e-12)
    assert np.abs(original["y"]).max() > 1e-3


def test_refining_the_rk4_substeps_converges_at_fourth_order():
    gait = paper_gait()

    def final_state(substeps):
        swimmer = make_swimmer(DEFAULT, substeps=substeps)
        for n in range(100):
            swimmer.set_command(gait(n * swimmer.step))
            swimmer.advance()
        return swimmer.state

    exact = final_state(256)
    errors = [np.abs(final_state(s) - exact)[:6].max() for s in (2, 4, 8)]
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    assert np.all((orders > 3.6) & (orders < 4.7)), orders


def test_paper_initial_gait_swims_at_0_30_m_s():
    summary = summarize(swim(), DEFAULT, frequency=1.0)
    assert summary.speed == pytest.approx(0.30, rel=0.05)
    assert summary.body_lengths_per_second == pytest.approx(0.56, rel=0.05)
    assert summary.lateral_swing == pytest.approx(0.127, rel=0.03)
    assert summary.cost_of_transport > 0.0


def test_swing_depends_on_the_head_point_as_on_the_model_page():
    trajectory = swim()
    swings = [summarize(trajectory, DEFAULT, 1.0, head_point=point).lateral_swing
              for point in ("centre_of_mass", "joint_1", "nose")]
    assert swings == pytest.approx([0.13, 0.41, 0.54], rel=0.05)


def test_optimized_gaits_beat_the_initial_one_on_speed_and_swing():
    initial = summarize(swim(), DEFAULT, 1.0)
    for amplitudes, lags, page_speed, page_swing in (((15, 29, 34, 57), (55, 59, 60), 0.307, 0.082),
                                                     ((16, 28, 38, 52), (59, 60, 60), 0.318, 0.088)):
        summary = summarize(swim(amplitudes, lags), DEFAULT, 1.0)
        assert summary.speed == pytest.approx(page_speed, rel=0.03)
        assert summary.lateral_swing == pytest.approx(page_swing, rel=0.03)
        assert summary.speed > initial.speed and summary.lateral_swing < initial.lateral_swing


def test_speed_rises_with_frequency_from_0_5_to_2_hz():
    speeds = [summarize(swim(frequency=f), DEFAULT, f).speed for f in (0.5, 1.0, 1.5, 2.0)]
    assert np.all(np.diff(speeds) > 0.05), speeds
    assert speeds[0] == pytest.approx(0.14, rel=0.05)


def test_larger_uniform_phase_lags_slow_the_fish():
    amplitudes = (10, 15, 20, 25)
    speeds = [summarize(swim(amplitudes, (lag,) * 3), DEFAULT, 1.0).speed for lag in (30, 60, 90)]
    assert speeds[0] > speeds[1] > speeds[2], speeds


def test_commanded_folding_is_limited_by_the_summed_angle():
    trajectory = simulate(lambda t: [math.radians(60)] * 4, 1.0, DEFAULT)
    assert trajectory.theta.sum(axis=1).max() <= DEFAULT.servo_summed_angle_limit + 1e-9
    assert trajectory.theta[-1].sum() == pytest.approx(DEFAULT.servo_summed_angle_limit, rel=1e-3)


def test_metrics_windows_use_whole_periods_only():
    trajectory = swim()
    window = metrics.whole_periods(trajectory.time, 1.0, settle=5.0)
    assert trajectory.time[window][[0, -1]] == pytest.approx([5.0, 10.0])
    shorter = dataclasses.replace(trajectory, time=trajectory.time[:-30],
                                  outputs=trajectory.outputs[:-30])
    assert metrics.whole_periods(shorter.time, 1.0, settle=5.0) == slice(500, 901)


@settings(max_examples=15, deadline=None)
@given(scales=st.lists(st.floats(0.6, 1.6), min_size=6, max_size=6),
       amplitude=st.floats(0.05, 0.6), lag=st.floats(0.0, 1.2), frequency=st.floats(0.5, 2.0))
def test_any_valid_fish_conserves_energy_and_stays_finite(scales, amplitude, lag, frequency):
    params = FishParameters(
        head_mass=1.41 * scales[0], head_length=0.25 * scales[1], fin_area=0.0065 * scales[2],
        link_length=tuple(length * scales[3] for length in DEFAULT.link_length),
        drag_surge_coefficient=0.99 * scales[4], fin_lift_slope=1.2 * scales[5],
        head_joint_offset=0.125 * scales[1])
    gait = sinusoidal_gait([amplitude] * 4, [lag] * 3, frequency)
    trajectory = simulate(gait, 1.0, swimmer=make_swimmer(params, substeps=16))
    assert np.all(np.isfinite(trajectory.outputs))
    kinetic = trajectory["kinetic_energy"]
    residual = trajectory["shaft_energy"] - trajectory["dissipated_energy"] - (kinetic - kinetic[0])
    assert np.abs(residual).max() < 1e-4 * max(1.0, trajectory["dissipated_energy"][-1])
