"""Measurements on recorded CPG outputs, shared by the model, FMU and benchmark tests."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

DT = 0.01


def record(model, steps: int, events: dict[int, Callable] | None = None) -> np.ndarray:
    """theta after each of ``steps`` steps (row 0 is the start); ``events[k]`` runs before step k."""
    events = events or {}
    rows = [model.theta]
    for k in range(1, steps + 1):
        if k in events:
            events[k](model)
        model.step()
        rows.append(model.theta)
    return np.array(rows)


def upward_crossings(signal: np.ndarray, level: float = 0.0, dt: float = DT) -> np.ndarray:
    """Times where ``signal`` crosses ``level`` upwards, linearly interpolated."""
    s = np.asarray(signal) - level
    idx = np.where((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    return (idx + s[idx] / (s[idx] - s[idx + 1])) * dt


def downward_crossings(signal: np.ndarray, level: float = 0.0, dt: float = DT) -> np.ndarray:
    return upward_crossings(-np.asarray(signal), -level, dt)


def lag_between(leader: np.ndarray, follower: np.ndarray, omega: float, level_leader: float = 0.0,
                level_follower: float = 0.0, after: float = 0.0) -> np.ndarray:
    """Phase lag [rad] of ``follower`` behind ``leader`` at each upward crossing of the leader."""
    lead = upward_crossings(leader, level_leader)
    follow = upward_crossings(follower, level_follower)
    lags = []
    for t in lead[lead >= after]:
        later = follow[follow >= t]
        if len(later):
            lags.append(math.remainder((later[0] - t) * omega, 2 * math.pi))
    return np.array(lags)


def amplitude_error(theta: np.ndarray, amplitude: float) -> float:
    """Relative error of the half peak-to-peak of ``theta`` against the set amplitude."""
    return float((theta.max() - theta.min()) / 2.0 / amplitude - 1.0)
