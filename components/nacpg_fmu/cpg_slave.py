"""The FMU adapter both rhythm-generator FMUs share: 4 joints, inputs by name, checked values.

Inputs may be set at any communication point. Before initialization they are only checked and
stored; leaving initialization mode builds the model from them, on its limit cycle and
phase-locked. After that each input goes to the model's setter, which checks it again and
changes nothing when it refuses. Parameters are fixed once initialization is over.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable

from fmu_support import CheckedSlave
from nacpg.graph import Graph, chain
from nacpg.limits import RANGES, Range
from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Variability, String

JOINTS = 4
POSITIVE = Range(0.0, math.inf, low_open=True)
NON_NEGATIVE = Range(0.0, math.inf)


class CpgSlave(CheckedSlave):
    """Base of the NACPG and HopfCPG slaves; subclasses declare their inputs and model."""

    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=0.01)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.values: dict[str, float] = {}
        """Every input and real parameter by FMU variable name."""
        self.running = False
        self.model = None
        self.theta = [0.0] * JOINTS

    # -- registration helpers ------------------------------------------------------------------
    def add_input(self, name: str, kind: str, start: float, apply: Callable[[float], None],
                  description: str) -> None:
        """An input checked as ``kind`` (see nacpg.limits) and passed to ``apply`` while running."""
        self.values[name] = start

        def setter(value: float) -> None:
            problem = RANGES[kind].problem(value)
            if problem is not None:
                raise ValueError(problem)
            if self.running:
                apply(value)
            self.values[name] = value

        valid = RANGES[kind]
        self.register_real(name, Fmi2Causality.input, lambda: self.values[name], setter,
                           unit=valid.unit or "1", minimum=_finite_or_none(valid.low),
                           maximum=_finite_or_none(valid.high), description=description)

    def add_parameter(self, name: str, start: float, description: str, unit: str = "1",
                      valid: Range = POSITIVE) -> None:
        """A fixed real parameter within ``valid``, settable until initialization ends."""
        self.values[name] = start

        def setter(value: float) -> None:
            if self.running:
                raise ValueError("it is fixed after initialization")
            problem = valid.problem(value)
            if problem is not None:
                raise ValueError(problem)
            self.values[name] = value

        self.register_real(name, Fmi2Causality.parameter, lambda: self.values[name], setter,
                           variability=Fmi2Variability.fixed, unit=unit,
                           minimum=_finite_or_none(valid.low), description=description)

    def add_string_parameter(self, name: str, start: str, choices: tuple[str, ...], description: str) -> None:
        """A fixed string parameter with a closed set of values."""
        setattr(self, name, start)

        def setter(value: str) -> None:
            if self.running or value not in choices:
                self.refuse(f"{name} = {value!r} refused, nothing changed: "
                            + ("it is fixed after initialization" if self.running else f"choose one of {choices}"))
            else:
                setattr(self, name, value)

        self.register_variable(String(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                      setter=setter, description=description))

    def add_boolean_parameter(self, name: str, start: bool, description: str) -> None:
        """A fixed boolean parameter."""
        setattr(self, name, start)

        def setter(value: bool) -> None:
            if self.running:
                self.refuse(f"{name} = {value!r} refused, nothing changed: it is fixed after initialization")
            else:
                setattr(self, name, bool(value))

        self.register_variable(Boolean(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                       setter=setter, description=description))

    def add_rhythm_inputs(self) -> None:
        """omega and A_1..A_4, which both rhythm generators take."""
        self.add_input("omega", "omega", 2 * math.pi, lambda v: self.model.set_omega(v),
                       "angular frequency")
        for k in range(JOINTS):
            self.add_input(f"A_{k + 1}", "amplitude", math.radians(10.0),
                           lambda v, k=k: self.model.set_amplitude(k, v), f"amplitude of joint {k + 1}")

    def add_oscillator_parameters(self, alpha: float) -> None:
        """alpha, starting at ``alpha``, and h, which both rhythm generators take."""
        self.add_parameter("alpha", alpha, "learning rate", "1/s")
        self.add_parameter("h", 2.0, "coupling weight between neighbouring joints", "1/s", NON_NEGATIVE)

    def add_outputs(self, state: str) -> None:
        """theta_k, x_k and y_k for every joint; ``state`` ends the description of x and y."""
        for k in range(JOINTS):
            self.register_real(f"theta_{k + 1}", Fmi2Causality.output, lambda k=k: self.theta[k],
                               unit="rad", description=f"joint angle {k + 1}")
        for k in range(JOINTS):
            self.register_real(f"x_{k + 1}", Fmi2Causality.output, lambda k=k: self.model.x[k],
                               description=f"oscillator state x of joint {k + 1}, {state}")
        for k in range(JOINTS):
            self.register_real(f"y_{k + 1}", Fmi2Causality.output, lambda k=k: self.model.y[k],
                               description=f"oscillator state y of joint {k + 1}, {state}")

    # -- lifecycle -------------------------------------------------------------------------------
    def lags(self) -> list[float]:
        """dphi_1..dphi_3: joint k+1 lags joint k [rad]."""
        return [self.values[f"dphi_{k}"] for k in range(1, JOINTS)]

    def add_lag_inputs(self) -> None:
        """dphi_k, applied to the chain as a whole so that the other lags stay as they are."""
        for k in range(1, JOINTS):
            def apply(value: float, k=k) -> None:
                lags = self.lags()
                lags[k - 1] = value
                self.model.set_lags(lags)

            self.add_input(f"dphi_{k}", "lag", 0.0, apply, f"phase lag of joint {k + 1} behind joint {k}")

    def graph(self) -> Graph:
        """The coupling graph: neighbours in a chain (Fig. 3), unless a subclass offers others."""
        return chain(JOINTS, self.values["h"])

    def make_model(self):
        raise NotImplementedError

    def rebuild(self) -> None:
        self.model = self.make_model()
        self.theta = self.model.theta

    def initialize(self) -> None:
        self.rebuild()
        self.running = True

    def advance(self, count: int) -> bool:
        self.model.step(count)
        self.theta = self.model.theta
        return True

    def advance_partial(self, ticks: int, duration: float) -> bool:
        """A sampled-data controller: the ticks inside the step run, the outputs hold between."""
        return self.advance(ticks) if ticks > 0 else True

    def snapshot(self) -> dict:
        return copy.deepcopy({"values": self.values, "running": self.running, "model": self.model,
                              "theta": self.theta, "refusals": self.refusals})

    def restore(self, snapshot: dict) -> None:
        state = copy.deepcopy(snapshot)
        self.values, self.running, self.model, self.theta = (
            state["values"], state["running"], state["model"], state["theta"])
        self.refusals[:] = state["refusals"]


def _finite_or_none(bound: float) -> float | None:
    return bound if math.isfinite(bound) else None
