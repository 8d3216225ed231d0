"""The NA-CPG rhythm generator (paper sections 2.2-2.4), in pure Python.

Oscillator i has a normalized state z_i = x_i + j y_i on a unit limit cycle centred at (0, b_i);
its output is the joint angle theta_i = A_i * y_i (eq. 6, as we read the paper's garbled extraction). Two
integration schemes, one class each, share the inputs, the coupling graph and the constraint
function (docs/nacpg.md writes the equations out); ``NACPG(graph, settings)`` builds the class that
``settings.scheme`` names:

``"paper"`` (:class:`PaperNACPG`)
    Eqs. (2)-(5) as printed: explicit Euler on the Cartesian field
    z' = [alpha (1 - r^2) + j omega/zeta] u + sum_j h_ij R(dphi_ij) u_j,  u = z - j b,
    zeta from the sign of the previous x' (eq. 3), the derivative clamped per component to
    [z'_old - CF, z'_old + CF] (eq. 4), and on an amplitude change the state divided by the old
    amplitude and multiplied by the new one so that theta stays continuous (section 2.2). The
    coupling adds to the radial growth, so r settles near sqrt(1 + sum_j h_ij / alpha): the
    paper's few per cent of amplitude error.

``"precise"`` (:class:`PreciseNACPG`, the default)
    The same limit cycle in phase-amplitude form, stepped exactly. The radius follows the exact
    solution of r' = alpha r (1 - r^2). The uniform phase psi advances as
    psi_i' = omega_i + phase_i' + sum_j h_ij sin(psi_j - psi_i + dphi_ij): the coupling moves
    phases only, never the amplitude, and a moving set phase carries its oscillator along. The
    cycle angle is psi mapped piecewise, so that the half with x' > 0 runs at omega/(1 - h_a)
    and the other at omega/(1 + h_a) (eq. 3), the switch placed exactly; coupled oscillators
    with any h_a keep constant time lags. A, b and the set phases follow their inputs along
    bounded-speed transitions (:mod:`nacpg.shaping`), so theta is continuous with a bounded rate
    whatever the inputs do. The amplitude error is that of sampling a sinusoid, below 0.1 %.
    The same constraint function bounds what is left: off-cycle transients (a start off the
    cycle, a clamp after a drastic change).

The constraint function of eqs. (4)/(12) is :func:`constraint`.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .graph import Graph, phases_from_lags
from .limits import check
from .shaping import Transition

TWO_PI = 2.0 * math.pi
PAPER_RESCALE_MIN, PAPER_RESCALE_MAX = 1e-3, 1e3
"""The paper scheme rescales its state on an amplitude change only for ratios within these:
dividing by a near-zero amplitude would leave a state too far off the cycle to come back."""


def constraint(omega: float, asymmetry: float, dt: float, gain: float = 1.0, pull: float = 0.0) -> float:
    """CF(omega) of eqs. (4)/(12): the largest change of x' or y' allowed in one step.

    The paper fits CF to the largest x' and y' seen at each frequency. On the unit cycle these
    peak at the fastest turn rate s = (omega + pull) / (1 - |h_a|), where ``pull`` is the most
    the coupling (sum_j h_ij) and a moving set phase (its speed) add to the phase speed
    (``tests/nacpg/test_nacpg_model.py`` measures the peak). The steady
    derivative turns by about s^2 dt per step and jumps by less than s where zeta switches, so
    CF = gain * s * (1 + s dt) never touches the steady cycle, while it bounds off-cycle
    transients (where alpha (1 - r^2) alone can reach tens per step) to the scale of the rhythm.
    """
    fastest = (omega + pull) / (1.0 - abs(asymmetry))
    return gain * fastest * (1.0 + fastest * dt)


def angle_from_phase(phase: float, asymmetry: float) -> float:
    """Cycle angle for a uniform phase: the upper half (y > b) lasts pi (1 + h_a) of 2 pi."""
    phase %= TWO_PI
    upper = math.pi * (1.0 + asymmetry)
    if phase < upper:
        return phase / (1.0 + asymmetry)
    return math.pi + (phase - upper) / (1.0 - asymmetry)


def phase_from_angle(angle: float, asymmetry: float) -> float:
    """Inverse of :func:`angle_from_phase`."""
    angle %= TWO_PI
    if angle < math.pi:
        return angle * (1.0 + asymmetry)
    return math.pi * (1.0 + asymmetry) + (angle - math.pi) * (1.0 - asymmetry)


@dataclass(frozen=True)
class NacpgSettings:
    """The inherent parameters (section 2.4): fixed while the generator runs."""

    alpha: float = 30.0
    """Learning rate alpha [1/s]: how fast the radius returns to 1."""
    dt: float = 0.01
    """Control period [s] (the STM32 timer period of the paper)."""
    scheme: str = "precise"
    """"precise" (default) or "paper"; see the module docstring."""
    cf_gain: float = 1.0
    """Scale of the constraint function CF; values below 1 clamp the steady cycle too."""
    amplitude_rate: float = 0.5
    """Precise scheme: peak |A'| of an amplitude transition, per unit of omega * A."""
    offset_rate: float = 0.2
    """Precise scheme: peak |b'| of an offset transition, per unit of omega."""
    phase_rate: float = 0.2
    """Precise scheme: peak speed of a set-phase transition, per unit of omega."""

    def __post_init__(self) -> None:
        if self.scheme not in INTEGRATION_SCHEME_TYPES:
            raise ValueError(f"scheme = {self.scheme!r} is not one of {INTEGRATION_SCHEMES}")
        for name in ("alpha", "dt", "cf_gain", "amplitude_rate", "offset_rate", "phase_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r} must be finite and > 0")


class CoupledOscillators:
    """What the NA-CPG and the Hopf baseline share: inputs, graph, outputs and stepping.

    Inputs are per oscillator: the angular frequency omega_i [rad/s], the amplitude A_i [rad]
    and the set phase of each oscillator (dphi_ij = phase_i - phase_j; :meth:`set_lags` sets
    those of a chain). Every setter checks its value first and changes nothing when it refuses.
    """

    def __init__(self, graph: Graph, dt: float) -> None:
        self.graph = graph
        self.size = graph.size
        self.dt = dt
        self.time = 0.0
        """Seconds since the last reset."""
        self._steps = 0
        self._neighbours: list[list[tuple[int, float]]] = [[] for _ in range(graph.size)]
        for i, j, weight in graph.edges:
            self._neighbours[i].append((j, weight))
        self.x = [0.0] * graph.size
        """Normalized state x_i."""
        self.y = [0.0] * graph.size
        """Normalized state y_i (with the offset); theta_i = A_i y_i."""

    @property
    def theta(self) -> list[float]:
        """Joint angles theta_i [rad]."""
        raise NotImplementedError

    @property
    def amplitude(self) -> list[float]:
        """The gain A_i applied to y_i now [rad]."""
        raise NotImplementedError

    def step(self, count: int = 1) -> None:
        """Advance ``count`` control periods."""
        for _ in range(count):
            self._step()
        self._steps += count
        self.time = self._steps * self.dt

    def _step(self) -> None:
        raise NotImplementedError

    def set_lags(self, lags: Sequence[float]) -> None:
        """Chain convenience: joint k+1 lags joint k by ``lags[k]`` [rad]."""
        if len(lags) != self.size - 1:
            raise ValueError(f"{self.size} oscillators take {self.size - 1} lags, got {len(lags)}")
        for k, lag in enumerate(lags):
            check("lag", lag, f"lag[{k}]")
        for i, phase in enumerate(phases_from_lags(lags)):
            self.set_phase(i, phase)

    def set_phase(self, i: int, value: float) -> None:
        raise NotImplementedError

    def _index(self, i: int) -> int:
        if not 0 <= i < self.size:
            raise IndexError(f"oscillator index {i} is outside 0..{self.size - 1}")
        return i


class NACPG(CoupledOscillators):
    """Normalized asymmetric CPG over any coupling graph (eqs. 2-12).

    Per oscillator inputs: omega_i [rad/s], A_i [rad], b_i [-] (offset ratio: theta is centred
    at A_i b_i), h_a,i [-] (asymmetry, |h_a| < 1) and the set phase. The generator starts on its
    limit cycle, phase-locked, at the given inputs; :meth:`reset` puts it there again.

    ``NACPG(graph, settings)`` builds the subclass of ``settings.scheme``: :class:`PreciseNACPG`
    or :class:`PaperNACPG`. They differ in how a step integrates and in how a changed input
    reaches the state; everything else is here.
    """

    scheme = ""
    """The name of the integration scheme, as in :attr:`NacpgSettings.scheme`."""

    def __new__(cls, graph: Graph | None = None, settings: NacpgSettings | None = None, **inputs):
        if cls is NACPG:
            cls = INTEGRATION_SCHEME_TYPES[(settings or NacpgSettings()).scheme]
        return super().__new__(cls)

    def __init__(
        self,
        graph: Graph,
        settings: NacpgSettings | None = None,
        *,
        omega: float = TWO_PI,
        amplitude: Sequence[float] | float = 1.0,
        offset: Sequence[float] | float = 0.0,
        asymmetry: Sequence[float] | float = 0.0,
        phase: Sequence[float] | float = 0.0,
    ) -> None:
        self.settings = settings or NacpgSettings(scheme=self.scheme)
        if self.settings.scheme != self.scheme:
            raise ValueError(f"{type(self).__name__} integrates the {self.scheme!r} scheme, "
                             f"not settings.scheme = {self.settings.scheme!r}")
        super().__init__(graph, self.settings.dt)
        n = self.size
        self._omega = [check("omega", omega)] * n
        self._asymmetry = [check("asymmetry", v, f"asymmetry[{i}]") for i, v in enumerate(_per(asymmetry, n))]
        self._amp = [Transition(check("amplitude", v, f"amplitude[{i}]")) for i, v in enumerate(_per(amplitude, n))]
        self._off = [Transition(check("offset", v, f"offset[{i}]")) for i, v in enumerate(_per(offset, n))]
        self._pha = [Transition(check("phase", v, f"phase[{i}]")) for i, v in enumerate(_per(phase, n))]
        self._moving: set[Transition] = set()
        # what the transitions hold now, as plain lists for the hot loop (see _sync)
        self._gain, self._centre, self._set_phase, self._phase_speed = [], [], [], []
        self._decay = math.exp(-2.0 * self.settings.alpha * self.dt)
        self._cf = [0.0] * n
        self._pull = [float(weight) for weight in graph.in_weight()]
        self._pairs = _pairs(graph)
        self._rate_x = [0.0] * n  # x' and y' of the previous step, for CF and zeta
        self._rate_y = [0.0] * n
        self._zeta = [1.0] * n  # eq. (3)
        self._radius = [1.0] * n  # precise scheme
        self._psi = [0.0] * n  # precise scheme: uniform phase
        self.constraint_hits = 0
        """How many oscillator updates the constraint function has clamped since the reset."""
        self.reset()

    # -- inputs ----------------------------------------------------------------------------
    def set_omega(self, value: float, i: int | None = None) -> None:
        """Angular frequency [rad/s] of oscillator ``i``, or of all when ``i`` is None."""
        value = check("omega", value)
        for k in range(self.size) if i is None else (self._index(i),):
            before = self._turn_rate(k)
            self._omega[k] = value
            self._rebase(k, before)

    def set_amplitude(self, i: int, value: float) -> None:
        """Amplitude A_i [rad]; theta stays continuous (see the module docstring)."""
        value = check("amplitude", value, f"amplitude[{i}]")
        self._apply_amplitude(self._index(i), value)

    def set_offset(self, i: int, value: float) -> None:
        """Offset ratio b_i [-]: the cycle is centred at y = b_i."""
        value = check("offset", value, f"offset[{i}]")
        self._apply_offset(self._index(i), value)

    def set_asymmetry(self, i: int, value: float) -> None:
        """Asymmetry h_a,i: the half with x' > 0 runs at omega/(1 - h_a), the other at omega/(1 + h_a)."""
        value = check("asymmetry", value, f"asymmetry[{i}]")
        i = self._index(i)
        before = self._turn_rate(i)
        self._keep_angle(i, value)
        self._asymmetry[i] = value
        self._zeta[i] = 1.0 - value * math.copysign(1.0, self._rate_x[i])
        self._rebase(i, before)

    def set_phase(self, i: int, value: float) -> None:
        """Set phase of oscillator i [rad]; the graph locks phase_i - phase_j = dphi_ij."""
        value = check("phase", value, f"phase[{i}]")
        self._apply_phase(self._index(i), value)

    # -- what each scheme does with a checked input ------------------------------------------
    def _apply_amplitude(self, i: int, value: float) -> None:
        raise NotImplementedError

    def _apply_offset(self, i: int, value: float) -> None:
        raise NotImplementedError

    def _apply_phase(self, i: int, value: float) -> None:
        raise NotImplementedError

    def _keep_angle(self, i: int, asymmetry: float) -> None:
        """Before h_a,i becomes ``asymmetry``: move what keeps theta continuous across it."""
        raise NotImplementedError

    def _turn_rate(self, i: int) -> float:
        """How fast oscillator i turns on its cycle now [rad/s]: omega/zeta of its current half."""
        raise NotImplementedError

    def _rebased_rates(self, i: int, u: complex, rate: float, rate_before: float) -> tuple[float, float]:
        """x' and y' of the new rhythm at u = z_i - j b_i, after the turn rate changed."""
        raise NotImplementedError

    def _rebase(self, i: int, rate_before: float) -> None:
        """After omega or h_a changed: remember the derivative the new rhythm has here.

        The constraint then bounds only what departs from the new rhythm; without this,
        CF(omega_new) after a large drop of omega would brake the old speed over many steps and
        overshoot the amplitude.
        """
        u = complex(self.x[i], self.y[i] - self._centre[i])
        self._rate_x[i], self._rate_y[i] = self._rebased_rates(i, u, self._turn_rate(i), rate_before)
        self._update_constraint(i)

    def _retarget(self, transition: Transition, value: float, rate: float) -> None:
        if value != transition.target:  # hosts re-send unchanged inputs every step
            transition.retarget(value, rate)
            self._moving.add(transition)

    def _update_constraint(self, i: int, phase_speed: float = 0.0, offset_speed: float = 0.0) -> None:
        """CF of oscillator i, allowing for set-phase and offset speeds up to the given ones.

        A moving set phase carries the oscillator along, so its speed adds to the fastest turn
        as the coupling does (after omega drops, a transition begun at the old omega can outrun
        omega itself), and a moving offset adds its speed to y'. A retarget can drop either
        speed at once, so the step that does it passes the speeds from before.
        """
        phase = max(phase_speed, abs(self._pha[i].speed))
        offset = max(offset_speed, abs(self._off[i].speed))
        self._cf[i] = constraint(self._omega[i], self._asymmetry[i], self.dt, self.settings.cf_gain,
                                 self._pull[i] + phase) + offset

    # -- state -----------------------------------------------------------------------------
    @property
    def amplitude(self) -> list[float]:
        return list(self._gain)

    @property
    def theta(self) -> list[float]:
        return [a * y for a, y in zip(self._gain, self.y)]

    @property
    def omega(self) -> list[float]:
        """Angular frequencies omega_i [rad/s]."""
        return list(self._omega)

    @property
    def offset(self) -> list[float]:
        """Offsets b_i in effect now."""
        return list(self._centre)

    @property
    def asymmetry(self) -> list[float]:
        """Asymmetries h_a,i."""
        return list(self._asymmetry)

    @property
    def phase(self) -> list[float]:
        """Set phases in effect now [rad]."""
        return list(self._set_phase)

    def reset(self, start_radius: float = 1.0, from_rest: bool = False) -> None:
        """Start phase-locked with all transitions done, at ``start_radius`` (1: on the cycle).

        ``from_rest``: the amplitudes start at 0 and rise to theirs along the usual transitions,
        so every joint angle starts at 0 (a straight tail) and no host sees a jump at t = 0.
        The precise scheme only: the paper scheme applies amplitude changes at once.
        """
        for transition in (*self._amp, *self._off, *self._pha):
            transition.jump(transition.target)
        self._moving.clear()
        self._sync()
        self._steps = 0
        self.time = 0.0
        self.constraint_hits = 0
        for i in range(self.size):
            h = self._asymmetry[i]
            phase = self._set_phase[i] % TWO_PI
            self._psi[i] = phase
            self._radius[i] = start_radius
            u = start_radius * cmath.exp(1j * angle_from_phase(phase, h))
            self.x[i], self.y[i] = u.real, u.imag + self._centre[i]
            rate = self._omega[i] / (1.0 + h if u.imag >= 0.0 else 1.0 - h)
            self._rate_x[i], self._rate_y[i] = -rate * u.imag, rate * u.real
            self._zeta[i] = 1.0 - h * math.copysign(1.0, self._rate_x[i])
            self._rebase(i, rate)

    def _sync(self) -> None:
        self._gain = [t.value for t in self._amp]
        self._centre = [t.value for t in self._off]
        self._set_phase = [t.value for t in self._pha]
        self._phase_speed = [t.speed for t in self._pha]

    def _clamped(self, i: int, rate_x: float, rate_y: float) -> tuple[float, float]:
        """Eq. (4): x' and y' each within CF of their previous values."""
        old_x, old_y, bound = self._rate_x[i], self._rate_y[i], self._cf[i]
        clamped_x = min(max(rate_x, old_x - bound), old_x + bound)
        clamped_y = min(max(rate_y, old_y - bound), old_y + bound)
        if clamped_x != rate_x or clamped_y != rate_y:
            self.constraint_hits += 1
        return clamped_x, clamped_y


class PreciseNACPG(NACPG):
    """The limit cycle in phase-amplitude form, stepped exactly; inputs follow bounded-speed
    transitions (the ``"precise"`` scheme of the module docstring)."""

    scheme = "precise"

    def _apply_amplitude(self, i: int, value: float) -> None:
        transition = self._amp[i]
        rate = self.settings.amplitude_rate * self._omega[i] * max(transition.value, value)
        self._retarget(transition, value, rate)

    def _apply_offset(self, i: int, value: float) -> None:
        self._retarget(self._off[i], value, self.settings.offset_rate * self._omega[i])

    def _apply_phase(self, i: int, value: float) -> None:
        """Only phases modulo 2 pi matter, so the set phase moves the short way."""
        transition = self._pha[i]
        value = transition.value + math.remainder(value - transition.value, TWO_PI)
        self._retarget(transition, value, self.settings.phase_rate * self._omega[i])

    def _keep_angle(self, i: int, asymmetry: float) -> None:
        # Keep the cycle angle, hence theta, continuous: the uniform phase moves, and so does
        # the set phase, so the coupling sees no error; the set phase then returns to its
        # target along a bounded-speed transition, carrying the oscillator with it.
        angle = angle_from_phase(self._psi[i], self._asymmetry[i])
        moved = math.remainder(phase_from_angle(angle, asymmetry) - self._psi[i], TWO_PI)
        self._psi[i] += moved
        transition = self._pha[i]
        transition.displace(moved, self.settings.phase_rate * self._omega[i])
        self._moving.add(transition)
        self._sync()

    def _turn_rate(self, i: int) -> float:
        upper = self.y[i] - self._centre[i] >= 0.0
        return self._omega[i] / (1.0 + self._asymmetry[i] if upper else 1.0 - self._asymmetry[i])

    def _rebased_rates(self, i: int, u: complex, rate: float, rate_before: float) -> tuple[float, float]:
        """The step is the chord of an exact turn by rate * dt."""
        turn = (cmath.exp(1j * rate * self.dt) - 1.0) / self.dt * u
        return turn.real, turn.imag + self._off[i].speed

    def reset(self, start_radius: float = 1.0, from_rest: bool = False) -> None:
        super().reset(start_radius)
        if from_rest:
            for i, transition in enumerate(self._amp):
                amplitude = transition.target
                transition.jump(0.0)
                self._retarget(transition, amplitude, self.settings.amplitude_rate * self._omega[i] * amplitude)
            self._sync()

    def _advance_transitions(self) -> None:
        before = [(abs(phase.speed), abs(offset.speed)) for phase, offset in zip(self._pha, self._off)]
        for transition in list(self._moving):
            transition.advance(self.dt)
            if not transition.active:
                self._moving.discard(transition)
        self._sync()
        for i, (phase_speed, offset_speed) in enumerate(before):
            self._update_constraint(i, phase_speed, offset_speed)

    def _step(self) -> None:
        # The hot loop of the FMU: plain floats, locals, no per-oscillator calls on the cycle.
        if self._moving:
            self._advance_transitions()
        dt, decay, sin, cos = self.dt, self._decay, math.sin, math.cos
        x, y, psi, radius, old_x, old_y = self.x, self.y, self._psi, self._radius, self._rate_x, self._rate_y
        omega, asymmetry, centre, bounds = self._omega, self._asymmetry, self._centre, self._cf
        set_phase, phase_speed = self._set_phase, self._phase_speed
        pull = [0.0] * self.size  # sum_j h_ij sin(psi_j - psi_i + dphi_ij), once per pair
        for i, j, weight_ij, weight_ji in self._pairs:
            pulled = sin((psi[j] - set_phase[j]) - (psi[i] - set_phase[i]))
            pull[i] += weight_ij * pulled
            pull[j] -= weight_ji * pulled
        for i in range(self.size):
            # a moving set phase carries its oscillator along (feed-forward)
            phase = psi[i] + dt * (omega[i] + phase_speed[i] + pull[i])
            if phase >= TWO_PI or phase < 0.0:
                phase %= TWO_PI
            r = radius[i]
            if r != 1.0:
                r /= math.sqrt(r * r + (1.0 - r * r) * decay)
            h = asymmetry[i]
            angle = phase if h == 0.0 else angle_from_phase(phase, h)
            b = centre[i]
            new_x = r * cos(angle)
            new_y = r * sin(angle) + b
            rate_x = (new_x - x[i]) / dt
            rate_y = (new_y - y[i]) / dt
            bound = bounds[i]
            if abs(rate_x - old_x[i]) > bound or abs(rate_y - old_y[i]) > bound:
                rate_x, rate_y = self._clamped(i, rate_x, rate_y)  # CF binds: the state is
                new_x, new_y = x[i] + rate_x * dt, y[i] + rate_y * dt  # where the clamp put it
                u = complex(new_x, new_y - b)
                r = abs(u)
                phase = phase_from_angle(cmath.phase(u), h)
            old_x[i] = rate_x
            old_y[i] = rate_y
            x[i] = new_x
            y[i] = new_y
            radius[i] = r
            psi[i] = phase


class PaperNACPG(NACPG):
    """Eqs. (2)-(5) as printed: explicit Euler on the Cartesian field, inputs applied at once
    (the ``"paper"`` scheme of the module docstring)."""

    scheme = "paper"

    def _apply_amplitude(self, i: int, value: float) -> None:
        transition = self._amp[i]
        ratio = transition.value / value if value > 0.0 else 0.0
        if PAPER_RESCALE_MIN <= ratio <= PAPER_RESCALE_MAX:  # section 2.2: theta unchanged
            self._rate_x[i] *= ratio
            self._rate_y[i] *= ratio
            self.x[i] *= ratio
            self.y[i] *= ratio
        self._jump(transition, value)

    def _apply_offset(self, i: int, value: float) -> None:
        self._jump(self._off[i], value)

    def _apply_phase(self, i: int, value: float) -> None:
        self._jump(self._pha[i], value)

    def _jump(self, transition: Transition, value: float) -> None:
        transition.jump(value)
        self._sync()

    def _keep_angle(self, i: int, asymmetry: float) -> None:
        """Nothing moves: the state stays where it is and eq. (3) takes the new h_a."""

    def _turn_rate(self, i: int) -> float:
        return self._omega[i] / self._zeta[i]

    def _rebased_rates(self, i: int, u: complex, rate: float, rate_before: float) -> tuple[float, float]:
        """The field of eq. (2) changes by j (rate - rate_before) u."""
        return (self._rate_x[i] - (rate - rate_before) * u.imag,
                self._rate_y[i] + (rate - rate_before) * u.real)

    def reset(self, start_radius: float = 1.0, from_rest: bool = False) -> None:
        if from_rest:
            raise ValueError("starting from rest needs the precise scheme; the paper scheme applies "
                             "amplitude changes at once")
        super().reset(start_radius)

    def _step(self) -> None:
        dt, alpha = self.dt, self.settings.alpha
        x, y = self.x, self.y
        u = [complex(xi, yi - b) for xi, yi, b in zip(x, y, self._centre)]
        rotated = [cmath.exp(-1j * p) * ui for p, ui in zip(self._set_phase, u)]
        for i in range(self.size):
            ui = u[i]
            coupling = cmath.exp(1j * self._set_phase[i]) * sum(w * rotated[j] for j, w in self._neighbours[i])
            if self._rate_x[i] != 0.0:
                self._zeta[i] = 1.0 - self._asymmetry[i] * math.copysign(1.0, self._rate_x[i])
            r2 = ui.real * ui.real + ui.imag * ui.imag
            derivative = complex(alpha * (1.0 - r2), self._omega[i] / self._zeta[i]) * ui + coupling
            rate_x, rate_y = self._clamped(i, derivative.real, derivative.imag)
            self._rate_x[i], self._rate_y[i] = rate_x, rate_y
            x[i] += rate_x * dt
            y[i] += rate_y * dt

    def system_matrix(self) -> np.ndarray:
        """The 2n x 2n matrix of eq. (11) at the current state.

        Diagonal blocks K_ii (eq. 8), off-diagonal blocks h_ij R(dphi_ij) (eq. 9); multiplied by
        the stacked [x_i; y_i - b_i] it gives the unclamped derivative of eq. (2).
        """
        n = self.size
        matrix = np.zeros((2 * n, 2 * n))
        for i in range(n):
            r2 = self.x[i] ** 2 + (self.y[i] - self._centre[i]) ** 2
            radial, turn = self.settings.alpha * (1.0 - r2), self._omega[i] / self._zeta[i]
            matrix[2 * i : 2 * i + 2, 2 * i : 2 * i + 2] = [[radial, -turn], [turn, radial]]
            for j, weight in self._neighbours[i]:
                angle = self._set_phase[i] - self._set_phase[j]
                c, s = math.cos(angle), math.sin(angle)
                matrix[2 * i : 2 * i + 2, 2 * j : 2 * j + 2] = [[weight * c, -weight * s], [weight * s, weight * c]]
        return matrix




INTEGRATION_SCHEME_TYPES: dict[str, type[NACPG]] = {cls.scheme: cls for cls in (PreciseNACPG, PaperNACPG)}
"""The NA-CPG class of each integration scheme, by name."""
INTEGRATION_SCHEMES = tuple(INTEGRATION_SCHEME_TYPES)
"""The scheme names, the default first."""


def _pairs(graph: Graph) -> list[tuple[int, int, float, float]]:
    """Each coupled pair once, (i, j, h_ij, h_ji) with i < j: sin is odd, so one call serves both."""
    weights: dict[tuple[int, int], list[float]] = {}
    for i, j, weight in graph.edges:
        pair = weights.setdefault((min(i, j), max(i, j)), [0.0, 0.0])
        pair[0 if i < j else 1] = weight
    return [(i, j, w_ij, w_ji) for (i, j), (w_ij, w_ji) in sorted(weights.items())]


def _per(value: Sequence[float] | float, size: int) -> list[float]:
    """A per-oscillator list from a scalar or a sequence of the right length."""
    if isinstance(value, (int, float)):
        return [float(value)] * size
    values = [float(v) for v in value]
    if len(values) != size:
        raise ValueError(f"expected {size} values, got {len(values)}")
    return values
