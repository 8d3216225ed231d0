"""The paper's prior knowledge of the gait (section 3.2), as a rule on the 7 gait parameters.

"The amplitude of each joint increases from front to back and the phase differences between
the joints are positive": A_1 <= A_2 <= A_3 <= A_4 (non-decreasing; the initial gait's
[10, 15, 20, 25] deg increases strictly, but equal neighbours are no reason to refuse) and
dphi_k >= 0 (a lag of 0, in the paper's [0, 60] deg range, is allowed). Gaits are in
``nacpg_cosim.rl.swim.GAIT_VARIABLES`` order, in rad.

An action that would break the rule leaves the gait unchanged (it is not clipped to the
nearest gait that keeps it): the action means "move this one parameter", and a clip would
move another one or none while looking taken. A gait that already breaks the rule (given by a
user) is not frozen: a step is taken if it breaks the rule by no more than before.
"""

from __future__ import annotations

import numpy as np

AMPLITUDES = 4
"""The first four gait parameters are amplitudes, the other three lags."""
TOLERANCE = 1e-12
"""Rounding allowed in the comparisons [rad]."""


def prior_violation(gait: np.ndarray) -> float:
    """How far ``gait`` is from the rule: the sum of the amplitude drops head to tail and of the
    negative lags [rad]; 0 when it keeps the rule."""
    gait = np.asarray(gait, dtype=float)
    amplitudes, lags = gait[:AMPLITUDES], gait[AMPLITUDES:]
    return float(np.sum(np.maximum(0.0, -np.diff(amplitudes))) + np.sum(np.maximum(0.0, -lags)))


def follows_prior(gait: np.ndarray) -> bool:
    """Amplitudes non-decreasing head to tail and lags non-negative."""
    return prior_violation(gait) <= TOLERANCE


def breaks_prior_more(stepped: np.ndarray, gait: np.ndarray) -> bool:
    """Whether ``stepped`` breaks the rule more than ``gait`` does."""
    return prior_violation(stepped) > prior_violation(gait) + TOLERANCE


def step_gait(gait: np.ndarray, index: int, change: float, low: float, high: float,
              prior: bool = True) -> np.ndarray:
    """``gait`` with parameter ``index`` changed by ``change`` and clipped to [low, high] [rad];
    with ``prior``, ``gait`` unchanged (a copy) if that would break the rule more than it does."""
    stepped = np.array(gait, dtype=float)
    stepped[index] = np.clip(stepped[index] + change, low, high)
    if prior and breaks_prior_more(stepped, gait):
        return np.array(gait, dtype=float)
    return stepped


def project_to_prior(gait: np.ndarray, low: float, high: float) -> np.ndarray:
    """``gait`` into the rule's part of the box [low, high]^7 [rad]: clipped, its amplitudes sorted
    head to tail and its lags raised to 0. A search's gait so keeps the amplitudes it chose, in
    the rule's order; a gait that keeps the rule is left as it is."""
    gait = np.clip(np.asarray(gait, dtype=float), low, high)
    gait[:AMPLITUDES] = np.sort(gait[:AMPLITUDES])
    gait[AMPLITUDES:] = np.maximum(gait[AMPLITUDES:], 0.0)
    return gait


def sample_prior_gaits(rng: np.random.Generator, count: int, low: float, high: float) -> np.ndarray:
    """``count`` gaits uniform over the rule's part of the box [low, high]^7 (sorted uniform
    amplitudes are uniform over the ordered ones), shape (count, 7) [rad]."""
    gaits = rng.uniform(low, high, size=(count, 7))
    gaits[:, :AMPLITUDES] = np.sort(gaits[:, :AMPLITUDES], axis=1)
    return gaits
