"""The paper's reward (eq. 18), at the paper's scale, with a guard against not swimming.

``reward = a Vx^2 - b s V_range``, with a = 200 s^2/m^2 and b = 100 s/m as in section 4.2 and
the swing scale ``s``. The paper found a and b "after several attempts" for its fish, whose
initial gait swims at 0.30 m/s with V_range 0.24 m/s; at that point its swing term costs 24
against a speed term of 18. This project's fish swims the same gait at about the same speed
but, depending on how V_range is read, swings 0.095 m/s (head frame, centre of mass) to
0.5 m/s (world frame, nose). Taken raw, a and b then weigh speed against swing quite
differently than they did for the paper. :meth:`GaitReward.at_paper_scale` sets
``s = 0.24 m/s / V_range(initial gait)``, so the swing term of the initial gait costs the
paper's 24 whatever the reading: the paper's balance at the paper's starting point. This is
an interpretation: it uses only the paper's two published initial figures, and nothing of
its result.

At that scale the initial gait scores ``a V0^2 - 24`` (the paper's -6 with V0 = 0.30 m/s),
below a fish that does not swim at all (0). The paper ends an episode with a large penalty
when the speed turns negative; a fish that stops drifts forward at a few mm/s, which that
rule does not catch. The guard here is a speed floor: a gait slower than ``speed_floor``
scores ``-penalty`` (100, below anything the initial gait can score at the paper's scale,
which is at least -24). :meth:`GaitReward.at_paper_scale` puts the floor at half the initial
gait's speed: far above a drifting fish, far below any gait worth keeping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PAPER_SPEED_WEIGHT = 200.0
"""a [s^2/m^2] (section 4.2)."""
PAPER_SWING_WEIGHT = 100.0
"""b [s/m] (section 4.2)."""
PAPER_INITIAL_SPEED = 0.30
"""The paper's fish on its initial gait [m/s] (section 4.2)."""
PAPER_INITIAL_SWING = 0.24
"""Its V_range on the initial gait [m/s] (section 4.2)."""
PAPER_SPEED_GAIN, PAPER_SWING_CHANGE = 0.32 / 0.30 - 1.0, 0.14 / 0.24 - 1.0
"""The paper's result relative to its initial gait: +6.7 % speed, -41.7 % V_range."""
SPEED_FLOOR_FRACTION = 0.5
"""The paper-scale guard: slower than this fraction of the initial speed is not swimming."""
NOT_SWIMMING_PENALTY = 100.0
"""The reward of a gait below the speed floor (the env's penalty for a negative speed)."""


def _check(name: str, value: float, positive: bool = False) -> float:
    value = float(value)
    if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
        raise ValueError(f"{name} = {value!r} must be a finite number {'>' if positive else '>='} 0")
    return value


@dataclass(frozen=True)
class GaitReward:
    """``speed_weight Vx^2 - swing_weight swing_scale V_range``, or ``-penalty`` below
    ``speed_floor``. Callable on floats or numpy arrays of speeds and swings [m/s]."""

    speed_weight: float = PAPER_SPEED_WEIGHT
    """a [s^2/m^2]."""
    swing_weight: float = PAPER_SWING_WEIGHT
    """b [s/m]."""
    swing_scale: float = 1.0
    """s: multiplies V_range (1 = raw)."""
    speed_floor: float = 0.0
    """A speed below this is not swimming [m/s]; 0 is the paper's literal rule."""
    penalty: float = NOT_SWIMMING_PENALTY
    """The reward is minus this below the floor."""

    def __post_init__(self) -> None:
        for name in ("speed_weight", "swing_weight", "speed_floor", "penalty"):
            _check(name, getattr(self, name))
        _check("swing_scale", self.swing_scale, positive=True)

    @classmethod
    def at_paper_scale(cls, initial_speed: float, initial_swing: float, **weights: float) -> GaitReward:
        """The reward whose swing term costs the paper's 24 on the initial gait (``initial_swing``,
        as this fish measures it, m/s) and whose floor is half its ``initial_speed`` [m/s]."""
        _check("initial_speed", initial_speed, positive=True)
        _check("initial_swing", initial_swing, positive=True)
        return cls(swing_scale=PAPER_INITIAL_SWING / initial_swing,
                   speed_floor=SPEED_FLOOR_FRACTION * initial_speed, **weights)

    def terms(self, speed, swing):
        """The speed term and the (negative) swing term, without the guard."""
        speed, swing = np.asarray(speed, dtype=float), np.asarray(swing, dtype=float)
        return self.speed_weight * speed ** 2, -self.swing_weight * self.swing_scale * swing

    def swims(self, speed):
        """Whether ``speed`` is at or above the floor."""
        return np.asarray(speed, dtype=float) >= self.speed_floor

    def __call__(self, speed, swing):
        speed_term, swing_term = self.terms(speed, swing)
        reward = np.where(self.swims(speed), speed_term + swing_term, -self.penalty)
        return float(reward) if reward.ndim == 0 else reward

    def iso_swing(self, reward: float, speed):
        """The V_range at which a gait of ``speed`` scores ``reward`` (an iso-line) [m/s]."""
        speed_term, _ = self.terms(speed, 0.0)
        return (speed_term - reward) / (self.swing_weight * self.swing_scale)
