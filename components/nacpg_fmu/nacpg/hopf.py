"""The original Hopf-based CPG of eq. (1): the baseline the NA-CPG is measured against.

z_i' = [alpha (A_i^2 - r_i^2) + j omega_i] z_i + sum_j h_ij R(dbeta_ij) z_j, explicit Euler,
output theta_i = y_i. The amplitude is not normalized, so the radial stiffness alpha A^2 grows
with A: large alpha and A oscillate or diverge, small ones converge slowly, and a drastic change
of A or omega spikes or diverges (Fig. 2). Nothing here prevents that; it is what it shows.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence

from .graph import Graph
from .limits import check
from .model import TWO_PI, CoupledOscillators, _per

ALPHA = 30.0
"""The learning rate alpha of eq. (1) by default [1/s]."""


class HopfCPG(CoupledOscillators):
    """Coupled Hopf oscillators of eq. (1) with the NA-CPG's interface (no offset, no asymmetry)."""

    def __init__(
        self,
        graph: Graph,
        *,
        alpha: float = ALPHA,
        dt: float = 0.01,
        omega: float = TWO_PI,
        amplitude: Sequence[float] | float = 1.0,
        phase: Sequence[float] | float = 0.0,
    ) -> None:
        if not (math.isfinite(alpha) and alpha > 0.0):
            raise ValueError(f"alpha = {alpha!r} must be finite and > 0")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt!r} must be finite and > 0")
        super().__init__(graph, dt)
        self.alpha = alpha
        n = self.size
        self._omega = [check("omega", omega)] * n
        self._amplitude = [check("amplitude", v, f"amplitude[{i}]") for i, v in enumerate(_per(amplitude, n))]
        self._phase = [check("phase", v, f"phase[{i}]") for i, v in enumerate(_per(phase, n))]
        self.reset()

    @property
    def amplitude(self) -> list[float]:
        return list(self._amplitude)

    @property
    def theta(self) -> list[float]:
        """Joint angles theta_i = y_i [rad] (eq. 1 is not normalized)."""
        return list(self.y)

    @property
    def diverged(self) -> bool:
        """True once any state is no longer finite."""
        return not all(math.isfinite(v) for v in (*self.x, *self.y))

    def step_while_finite(self, count: int = 1) -> bool:
        """Advance ``count`` control periods, or none if the state would stop being finite in them
        (the divergence of Fig. 2(d)): then it stays as it was and the answer is False."""
        x, y, steps = list(self.x), list(self.y), self._steps
        self.step(count)
        if not self.diverged:
            return True
        self.x[:], self.y[:] = x, y
        self._steps, self.time = steps, steps * self.dt
        return False

    def set_omega(self, value: float, i: int | None = None) -> None:
        """Angular frequency [rad/s] of oscillator ``i``, or of all when ``i`` is None."""
        value = check("omega", value)
        for k in range(self.size) if i is None else (self._index(i),):
            self._omega[k] = value

    def set_amplitude(self, i: int, value: float) -> None:
        """Amplitude A_i [rad], applied at once: this is what Fig. 2(c)/(d) change."""
        self._amplitude[self._index(i)] = check("amplitude", value, f"amplitude[{i}]")

    def set_phase(self, i: int, value: float) -> None:
        """Set phase [rad]; dbeta_ij = phase_i - phase_j."""
        self._phase[self._index(i)] = check("phase", value, f"phase[{i}]")

    def reset(self, start_radius: float = 1.0) -> None:
        """Start phase-locked at ``start_radius`` times the set amplitude (1: on the cycle)."""
        self._steps = 0
        self.time = 0.0
        for i in range(self.size):
            z = start_radius * self._amplitude[i] * cmath.exp(1j * self._phase[i])
            self.x[i], self.y[i] = z.real, z.imag

    def _step(self) -> None:
        dt, alpha = self.dt, self.alpha
        z = [complex(x, y) for x, y in zip(self.x, self.y)]
        rotated = [cmath.exp(-1j * p) * zi for p, zi in zip(self._phase, z)]
        for i, zi in enumerate(z):  # a diverging state overflows to inf/nan, never raises
            coupling = cmath.exp(1j * self._phase[i]) * sum(w * rotated[j] for j, w in self._neighbours[i])
            r2 = zi.real * zi.real + zi.imag * zi.imag
            a = self._amplitude[i]
            derivative = complex(alpha * (a * a - r2), self._omega[i]) * zi + coupling
            self.x[i] = zi.real + derivative.real * dt
            self.y[i] = zi.imag + derivative.imag * dt
