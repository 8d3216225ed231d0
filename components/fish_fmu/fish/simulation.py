"""Swim the fish under a command function and record a trajectory; sinusoidal gaits.

This is the pure-Python counterpart of running RoboticFish.fmu: the command is sampled at each
communication point, limited exactly as the FMU limits it, and held over the step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .model import OUTPUT_NAMES
from .parameters import FishParameters
from .servo import limit_command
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
    params = swimmer.params
    count = round(duration / swimmer.step)
    time = np.arange(count + 1) * swimmer.step
    outputs = np.empty((count + 1, len(OUTPUT_NAMES)))
    commands = np.empty((count + 1, 4))
    outputs[0] = swimmer.output[:]
    for i in range(count):
        limited, _ = limit_command(command(time[i]), params.servo_angle_limit,
                                   params.servo_summed_angle_limit)
        swimmer.command[:] = limited
        commands[i] = limited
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


def degrees(values: Sequence[float]) -> list[float]:
    """Degrees to radians, for gaits written as in the paper."""
    return [math.radians(v) for v in values]
