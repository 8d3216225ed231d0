"""Swim the fish under a command function and record a trajectory; sinusoidal gaits.

This is the pure-Python counterpart of running RoboticFish.fmu: the command is sampled at each
communication point, limited exactly as the FMU limits it, and held over the step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import metrics
from .bodies import build_layout
from .model import OUTPUT_NAMES, trailing_edge
from .parameters import FishParameters
from .swimmer import Swimmer, make_swimmer

Command = Callable[[float], Sequence[float]]
"""Time [s] to the four commanded joint angles [rad]."""


@dataclass(frozen=True)
class Trajectory:
    """Outputs at every communication point, t = 0 included."""

    time: np.ndarray
    """Communication points [s], shape (n,)."""
    outputs: np.ndarray
    """Shape (n, len(OUTPUT_NAMES)); columns in the order of OUTPUT_NAMES."""
    commands: np.ndarray
    """The limited command held from each point to the next [rad], shape (n, 4); the last row
    repeats the one before."""

    def __getitem__(self, name: str) -> np.ndarray:
        """The column of output ``name``, e.g. ``trajectory["vx"]``."""
        return self.outputs[:, OUTPUT_NAMES.index(name)]

    @property
    def theta(self) -> np.ndarray:
        """Joint angles [rad], shape (n, 4)."""
        return self.outputs[:, OUTPUT_NAMES.index("theta_1"):OUTPUT_NAMES.index("theta_4") + 1]


def simulate(command: Command, duration: float, params: FishParameters | None = None, *,
             swimmer: Swimmer | None = None, step: float = 0.01, substeps: int = 4) -> Trajectory:
    """Swim for ``duration`` seconds from the parameters' initial state (or ``swimmer``'s state)."""
    if swimmer is None:
        swimmer = make_swimmer(params, step, substeps)
    count = round(duration / swimmer.step)
    time = np.arange(count + 1) * swimmer.step
    outputs = np.empty((count + 1, len(OUTPUT_NAMES)))
    commands = np.empty((count + 1, 4))
    outputs[0] = swimmer.output[:]
    for i in range(count):
        swimmer.set_command(command(time[i]))
        commands[i] = swimmer.command[:]
        swimmer.advance()
        outputs[i + 1] = swimmer.output[:]
    commands[-1] = commands[-2] if count else 0.0
    return Trajectory(time, outputs, commands)


def sinusoidal_gait(amplitudes: Sequence[float], phase_lags: Sequence[float], frequency: float,
                    offsets: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> Command:
    """theta_k(t) = offset_k + A_k sin(2 pi f t - sum_{j<k} dphi_j): a wave running to the tail.

    ``amplitudes`` [rad] per joint, ``phase_lags`` [rad] between joints k and k+1 (three values),
    ``frequency`` [Hz]; nonzero ``offsets`` [rad] bend the tail to turn.
    """
    phases = np.concatenate([[0.0], np.cumsum(phase_lags)])
    omega = 2 * math.pi * frequency

    def command(t: float) -> list[float]:
        return [o + a * math.sin(omega * t - p) for a, p, o in zip(amplitudes, phases, offsets)]

    return command


def radians_from_degrees(values: Sequence[float]) -> list[float]:
    """Degrees to radians, for gaits written as in the paper."""
    return [math.radians(v) for v in values]


PAPER_INITIAL_AMPLITUDES = tuple(radians_from_degrees([10, 15, 20, 25]))
"""The paper's initial gait: joint amplitudes [rad]."""
PAPER_INITIAL_PHASE_LAGS = tuple(radians_from_degrees([30, 15, 15]))
"""The paper's initial gait: phase lags between neighbouring joints [rad]."""


@dataclass(frozen=True)
class SwimMetrics:
    """The metrics of :mod:`fish.metrics` for one trajectory."""

    speed: float
    """Mean speed along the mean path [m/s]."""
    lateral_swing: float
    """Peak-to-peak head velocity perpendicular to the mean path, at the chosen point [m/s]."""
    yaw_peak_to_peak: float
    """[rad]"""
    strouhal: float
    """f A / U with A the trailing edge's peak-to-peak excursion [1]."""
    body_lengths_per_second: float
    """[1/s]"""
    cost_of_transport: float
    """Shaft work per weight and distance [1]."""
    yaw_rate: float
    """The heading's mean rate of change, positive turning left [rad/s]."""
    path_curvature: float
    """The signed curvature of the head's path, the inverse of its turning radius [1/m]."""
    path_speed: float
    """The speed along the head's path [m/s]."""

    @property
    def turning_radius(self) -> float:
        """[m], infinite on a straight line."""
        return metrics.turning_radius(self.path_curvature)


def summarize(trajectory: Trajectory, params: FishParameters, frequency: float,
              settle: float = 5.0, head_point: str = "centre_of_mass") -> SwimMetrics:
    """All swimming metrics over whole gait periods after ``settle`` seconds."""
    return summarize_arrays(trajectory.time, {**{name: trajectory[name] for name in ("x", "y", "psi", "vx", "vy", "r")},
                                              "theta": trajectory.theta, "energy": trajectory["shaft_energy"]},
                            params, frequency, settle, head_point)


def summarize_arrays(time: np.ndarray, arrays: Mapping[str, np.ndarray], params: FishParameters,
                     frequency: float, settle: float = 5.0, head_point: str = "centre_of_mass") -> SwimMetrics:
    """:func:`summarize` from recorded arrays: ``x``, ``y``, ``psi``, ``vx``, ``vy``, ``r``,
    ``theta`` (n x 4 joint angles) and ``energy`` (shaft work), as the FMU outputs them."""
    x, y, psi = arrays["x"], arrays["y"], arrays["psi"]
    period = 1.0 / frequency
    speed = metrics.mean_speed(time, x, y, period, settle)
    offset = metrics.head_point_offset(head_point, params.head_length, params.head_joint_offset)
    tip = trailing_edge(build_layout(params), x, y, psi, arrays["theta"])
    return SwimMetrics(
        speed=speed,
        lateral_swing=metrics.lateral_velocity_swing(
            time, x, y, psi, arrays["vx"], arrays["vy"], arrays["r"], period, settle, offset),
        yaw_peak_to_peak=metrics.yaw_peak_to_peak(time, psi, period, settle),
        strouhal=metrics.strouhal_number(
            frequency, metrics.lateral_excursion(time, x, y, *tip, period, settle), speed),
        body_lengths_per_second=metrics.body_lengths_per_second(speed, params.body_length),
        cost_of_transport=metrics.cost_of_transport(time, x, y, arrays["energy"], params.total_mass,
                                                    period, settle),
        yaw_rate=metrics.mean_yaw_rate(time, psi, period, settle),
        path_curvature=metrics.path_curvature(time, x, y, psi, period, settle),
        path_speed=metrics.path_speed(time, x, y, psi, period, settle),
    )
