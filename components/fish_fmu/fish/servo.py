"""The joint servos: command limits and a critically damped, rate-limited second-order response.

A servo turns a commanded angle into a smooth joint motion. Its velocity loop tracks a target rate
``sat(wn/2 (command - theta), rate_limit)`` with gain ``2 wn``; below the rate limit this is the
critically damped system ``theta_ddot = wn^2 (command - theta) - 2 wn theta_dot``, so theta and
theta_dot are continuous and theta_ddot bounded, and no 10 ms sample is ever differentiated.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def servo_acceleration(layout, theta: np.ndarray, theta_dot: np.ndarray,
                       command: np.ndarray) -> np.ndarray:
    """theta_ddot of the servos for a command already within the limits (see :func:`limit_command`)."""
    wn, rate = layout.servo_natural_frequency, layout.servo_rate_limit
    target_rate = np.clip(0.5 * wn * (command - theta), -rate, rate)
    return 2.0 * wn * (target_rate - theta_dot)


def limit_command(command: Sequence[float], angle_limit: float,
                  summed_angle_limit: float) -> tuple[list[float], bool]:
    """Clamp each angle to +-angle_limit, then scale all so |sum| <= summed_angle_limit.

    Scaling keeps the shape of the commanded tail curve. Returns the limited command and
    whether anything was changed. Plain floats: this runs once per step in the FMU.
    """
    if -angle_limit <= min(command) and max(command) <= angle_limit and abs(_total(command)) <= summed_angle_limit:
        return list(command), False  # the usual case, checked first: this runs every step
    limited = [min(max(angle, -angle_limit), angle_limit) for angle in command]
    total = abs(_total(limited))
    if total > summed_angle_limit:
        scale = summed_angle_limit / total
        limited = [angle * scale for angle in limited]
    return limited, limited != list(command)


def _total(angles: Sequence[float]) -> float:
    """The plain left-to-right sum, as the native model adds (Python 3.12's sum() compensates)."""
    total = 0.0
    for angle in angles:
        total += angle
    return total
