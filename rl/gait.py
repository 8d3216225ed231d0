"""A gait [rad] as the run folder writes it: ``{"A_1": deg, ...}``."""

from __future__ import annotations

import math

import numpy as np

from nacpg_cosim.rl.swim import GAIT_VARIABLES


def parameters_by_name(parameters: np.ndarray) -> dict[str, float]:
    """``{"A_1": deg, ...}`` of a gait in rad."""
    return {name: round(math.degrees(v), 9) for name, v in zip(GAIT_VARIABLES, parameters)}


def gait_from_names(by_name: dict[str, float]) -> np.ndarray:
    """The gait [rad] of a ``{"A_1": deg, ...}`` mapping."""
    return np.radians([by_name[name] for name in GAIT_VARIABLES])
