"""The wrap of an angle to (-pi, pi], which the controller and the metrics share."""

from __future__ import annotations

import math

import numpy as np


def wrap(angle):
    """``angle`` [rad] wrapped to (-pi, pi]: the same direction, the shortest way round.

    Odd in ``angle`` bit for bit (``wrap(-a) == -wrap(a)``, but at odd multiples of pi, which all
    go to +pi), and ``angle`` itself when it is already in range, so that a mirrored error gives a
    mirrored output. The controller's C model computes the same operations. A float in, a float
    out; an array in, an array out.
    """
    if isinstance(angle, float) and -math.pi < angle <= math.pi:  # the controller's every sample, at once
        return angle
    angle = np.asarray(angle, dtype=float)
    turns = angle / (2 * np.pi)
    nearest = np.copysign(np.floor(np.abs(turns) + 0.5), turns)
    wrapped = np.where(np.abs(angle) <= np.pi, angle, angle - nearest * (2 * np.pi))
    wrapped = np.where(wrapped <= -np.pi, wrapped + 2 * np.pi, wrapped)
    return float(wrapped) if wrapped.ndim == 0 else wrapped
