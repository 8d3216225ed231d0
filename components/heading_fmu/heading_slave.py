"""HeadingController.fmu: the heading controller as an FMI 2.0 co-simulation slave, a thin adapter
over :mod:`heading.controller`."""

from __future__ import annotations

import copy
import math

from fmu_support import CheckedSlave
from heading.controller import JOINTS, MAX_WAYPOINTS, Course, Gains, HeadingLaw
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Variability

INPUTS = (("psi", "rad", "heading of the fish (its psi)"),
          ("psi_cmd", "rad", "commanded heading, in heading mode (waypoints = 0)"),
          ("x", "m", "x of the head, world frame, in waypoint mode"),
          ("y", "m", "y of the head, world frame, in waypoint mode"))
"""Name, unit, description."""

_DEFAULTS, _COURSE = Gains(), Course()
PARAMETERS = (
    ("k_p", _DEFAULTS.k_p, "1/rad", 0.0, None, "proportional gain: offset ratio per radian of heading error"),
    ("k_i", _DEFAULTS.k_i, "1/rad s", 0.0, None, "integral gain"),
    ("b_max", _DEFAULTS.b_max, "1", 0.0, 1.0, "limit of the law's output u, > 0"),
    *((f"w_{k}", _DEFAULTS.weights[k - 1], "1", -1.0, 1.0, f"share of u in the offset b_{k}")
      for k in range(1, JOINTS + 1)),
    ("window", _DEFAULTS.window, "s", 0.01, 2.0,
     "the heading's averaging window, the gait period (rounded to whole 10 ms ticks)"),
    ("waypoints", 0.0, "1", 0.0, float(MAX_WAYPOINTS), "how many waypoints to follow, a whole number; 0: heading mode"),
    ("acceptance_radius", _COURSE.acceptance_radius, "m", 0.0, None,
     "a waypoint is reached within this distance of the head, > 0"),
    *((f"wp_{axis}_{k}", 0.0, "m", None, None, f"{axis} of waypoint {k}, world frame")
      for k in range(1, MAX_WAYPOINTS + 1) for axis in "xy"),
)
"""Name, start, unit, declared min and max (None: none), description; all fixed."""
OPEN_BELOW = ("b_max", "acceptance_radius")
"""The parameters that must be above their declared min."""


def _problem(name: str, value: float) -> str | None:
    """Why the parameter ``name`` cannot be ``value`` (declared min and max, open ends, whole
    counts), or None."""
    low, high = next((low, high) for n, _, _, low, high, _ in PARAMETERS if n == name)
    open_below = name in OPEN_BELOW
    if low is not None and (value < low or (open_below and value == low)):
        return f"must be {'>' if open_below else '>='} {low:g}"
    if high is not None and value > high:
        return f"must be <= {high:g}"
    if name == "waypoints" and value != math.floor(value):
        return "must be a whole number"
    return None


class HeadingController(CheckedSlave):
    """PI heading controller with anti-windup and waypoints, sampled every 10 ms (docs/heading.md).

    Each tick reads the inputs held since the last (a step of k x 10 ms runs k ticks; a step that is
    not a whole multiple runs the ticks that fall in it and holds the outputs between) and sets the
    NA-CPG's offsets b_1..b_4. Parameters are fixed: set them before initialization. A refused
    value changes nothing, is logged at fmi2Error with the variable's name and the value, and the
    next doStep is discarded (see ``fmu_support``).

    Its variables, with units, ranges and start values, are tabled in
    components/heading_fmu/README.md, generated from the model description (docs/tables.py).
    """

    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=0.01)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.inputs = {name: 0.0 for name, _, _ in INPUTS}
        self.values = {name: start for name, start, *_ in PARAMETERS}
        self.running = False
        self.law = HeadingLaw()
        for name, unit, description in INPUTS:
            self.register_real(name, Fmi2Causality.input, lambda name=name: self.inputs[name],
                               lambda value, name=name: self.inputs.__setitem__(name, value),
                               unit=unit, description=description)
        for name, _, unit, low, high, description in PARAMETERS:
            self.register_real(name, Fmi2Causality.parameter, lambda name=name: self.values[name],
                               lambda value, name=name: self._set_parameter(name, value),
                               variability=Fmi2Variability.fixed, unit=unit, minimum=low, maximum=high,
                               description=description)
        for k in range(JOINTS):
            self.register_real(f"b_{k + 1}", Fmi2Causality.output, lambda k=k: self.law.offsets[k],
                               description=f"offset ratio of joint {k + 1}, for the NA-CPG's b_{k + 1}")
        for name, unit, description in (
                ("u", "1", "the law's output, within -b_max .. b_max"),
                ("error", "rad", "heading error of the last tick: heading_cmd - psi_mean, wrapped to (-pi, pi]"),
                ("heading_cmd", "rad", "commanded heading of the last tick: psi_cmd, or towards the waypoint"),
                ("integral", "1", "the integral term I"),
                ("psi_mean", "rad", "heading averaged over the window at the last tick"),
                ("reached", "1", "waypoints reached so far")):
            self.register_real(name, Fmi2Causality.output, lambda name=name: float(getattr(self.law, name)),
                               unit=unit, description=description)

    def _set_parameter(self, name: str, value: float) -> None:
        if self.running:
            raise ValueError("it is fixed after initialization")
        problem = _problem(name, value)
        if problem is not None:
            raise ValueError(problem)
        self.values[name] = value

    def initialize(self) -> None:
        v = self.values
        gains = Gains(v["k_p"], v["k_i"], v["b_max"], tuple(v[f"w_{k}"] for k in range(1, JOINTS + 1)), v["window"])
        waypoints = tuple((v[f"wp_x_{k}"], v[f"wp_y_{k}"]) for k in range(1, int(v["waypoints"]) + 1))
        self.law = HeadingLaw(gains, Course(waypoints, v["acceptance_radius"]))
        self.running = True

    def advance(self, count: int) -> bool:
        psi, command, x, y = (self.inputs[name] for name, _, _ in INPUTS)
        for _ in range(count):
            self.law.tick(psi, command, x, y)
        return True

    def advance_partial(self, ticks: int, duration: float) -> bool:
        """A sampled-data controller: the ticks inside the step run, the outputs hold between."""
        return self.advance(ticks)

    def snapshot(self) -> dict:
        return copy.deepcopy({"inputs": self.inputs, "values": self.values, "running": self.running,
                              "law": self.law, "refusals": self.refusals})

    def restore(self, snapshot: dict) -> None:
        state = copy.deepcopy(snapshot)
        self.inputs, self.values, self.running, self.law = (
            state["inputs"], state["values"], state["running"], state["law"])
        self.refusals[:] = state["refusals"]

