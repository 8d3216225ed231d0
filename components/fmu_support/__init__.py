"""What every slave of this project shares: checked inputs and a model clock of fixed ticks.

pythonfmu 0.7.0 turns a Python exception in any FMI call into fmi2Fatal, and its exception
path is unsafe: after two or three of them (or one, then a log message) the host process
crashes with a segmentation fault, seen here through fmpy. So no exception ever leaves a slave
built on :class:`CheckedSlave` (tests/fmus/test_nacpg_fmu.py refuses forty values in a row):

* a setter that refuses a value (NaN, out of range, ...) changes nothing, logs at fmi2Error a
  message naming the variable and the value, and remembers it; the next ``do_step`` reports the
  refusals again and returns False (fmi2Discard) without stepping. The host gets its non-OK
  status there, and can set good values and step again;
* a communication step <= 0, NaN or infinite, or from a communication point that is not the
  instance's time, is refused the same way (any positive step is taken: see :meth:`CheckedSlave.do_step`);
* an unexpected error inside a step is logged with its traceback and refuses the step;
* the call order is tracked as the native FMUs track it (:attr:`CheckedSlave.phase`): a step
  outside step-complete mode (before initialization ends, after terminate) is refused with
  fmi2Discard and a log line; a misplaced enter/exit initialization or terminate is logged at
  fmi2Error and does nothing (pythonfmu returns fmi2OK for it: it cannot say otherwise);
* setting an output, a value reference that is not a variable, or one of another type, is
  refused as a refused value is, never as an exception (pythonfmu's own set_real would raise).

pythonfmu forwards log messages only when the instance was created with logging on; the
fmi2Discard arrives either way.

It also completes the model description pythonfmu writes: units, minimum and maximum on each
Real (pythonfmu's ``Real`` takes only a start value; a Real without a unit is dimensionless and
declares ``1``), every start, minimum and maximum written as Python's ``repr`` (the shortest
text that reads back to the same float; pythonfmu's 16 digits need not), UnitDefinitions with
each unit's BaseUnit (its SI exponents, so that hosts can convert), and
``ModelStructure/InitialUnknowns``, which pythonfmu 0.7.0 leaves out and ``fmpy validate``
requires.

This package is shipped inside each FMU as a project file; the model packages stay free of FMI.
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Callable
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

BASE_UNITS = {"kg": {"kg": 1}, "m": {"m": 1}, "s": {"s": 1}, "rad": {"rad": 1},
              "N": {"kg": 1, "m": 1, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2}, "W": {"kg": 1, "m": 2, "s": -3}}
"""The SI exponents of the symbols the project's units are written with."""


def base_unit(unit: str) -> dict[str, int]:
    """The SI exponents of a unit written as symbols with optional powers, one ``/`` at most:
    ``"N s/m2"`` -> ``{"kg": 1, "m": -1, "s": -1}``; ``"1"`` is dimensionless (``{}``)."""
    numerator, _, denominator = unit.partition("/")
    exponents: dict[str, int] = {}
    for sign, part in ((1, numerator), (-1, denominator)):
        for token in part.split():
            if token == "1":
                continue
            symbol = token.rstrip("0123456789")
            if symbol not in BASE_UNITS:
                raise ValueError(f"unit {unit!r}: unknown symbol {symbol!r}; known: {', '.join(BASE_UNITS)}")
            power = int(token[len(symbol):] or 1)
            for base, exponent in BASE_UNITS[symbol].items():
                exponents[base] = exponents.get(base, 0) + sign * power * exponent
    return {base: exponent for base, exponent in exponents.items() if exponent}


TIME_TOLERANCE = 1e-3
"""How far, in base steps, a communication point may stray from the instance's time (float sums of
the step): far below a step, far above rounding; fmu_core.c's TIME_TOLERANCE."""


def snap_tolerance(tick: float, tolerance: float) -> float:
    """How close [s] a step's end must be to the tick ``tick`` [s] to land on it: a few roundings of
    a float sum, far below the communication point's ``tolerance`` [s] (fmu_core.c's
    SNAP_TOLERANCE), so that the instance's time follows its host's."""
    return min(1e-12 * max(1.0, abs(tick)), 1e-3 * tolerance)


MAX_PARTIAL_TICKS = 2**31 - 1
"""The most ticks a step that is not a whole multiple may hold (the C models count them in an int)."""


INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED = (
    "instantiated", "initialization mode", "step complete", "terminated")
"""The phases of an instance, named as the native FMUs' FMI 2.0 messages name them."""
SETTABLE = (Fmi2Causality.parameter, Fmi2Causality.input)
"""The causalities a host may set (pythonfmu registers no setter for the others)."""


def steps_in(step_size: float, base_step: float) -> int | None:
    """How many base steps make ``step_size``; ``None`` unless it is a whole, positive multiple."""
    if not (math.isfinite(step_size) and step_size > 0.0):
        return None
    count = round(step_size / base_step)
    if count < 1 or abs(count * base_step - step_size) > 1e-9 * max(1.0, step_size):
        return None
    return count


class CheckedSlave(Fmi2Slave):
    """An Fmi2Slave whose real inputs and parameters are validated and whose model ticks on a
    fixed clock.

    Subclasses register variables with :meth:`register_real`, giving a getter and an optional
    setter that raises ValueError (naming what is wrong) before it changes anything, and
    implement :meth:`advance`, which runs a whole number of base steps, :meth:`advance_partial`,
    for any other step, and :meth:`initialize`, what leaving initialization mode does. The FMI
    calls that change the phase are this class's.
    """

    base_step: float = 0.01
    """The model's own update period [s]: its ticks are at ``start_time + k * base_step``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.real_attributes: dict[str, dict[str, Any]] = {}
        """unit, min and max of each registered Real, by name."""
        self.refusals: list[str] = []
        """Values refused since the last step, reported and cleared by the next ``do_step``."""
        self.start_time = 0.0
        """The experiment's start [s], from fmi2SetupExperiment."""
        self.ticks = 0
        """Base ticks run since :attr:`start_time`, counted, never summed in floats."""
        self.time = 0.0
        """The instance's time [s]: on the tick ``start_time + ticks * base_step`` whenever a step
        ends within rounding of it (:func:`snap_tolerance`), else the host's own sum."""
        self.phase = INSTANTIATED
        """Where the instance is in the call order; a saved FMU state keeps it."""

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description, with units, ranges and InitialUnknowns added."""
        root = super().to_xml(model_options or {})
        variables = root.find("ModelVariables")
        starts = {variable.name: variable.start for variable in self.vars.values() if isinstance(variable, Real)}
        units = set()
        for variable in variables.findall("ScalarVariable"):
            real = variable.find("Real")
            if real is None:
                continue
            name = variable.get("name")
            if real.get("start") is not None:  # pythonfmu writes 16 digits, which need not read back
                real.set("start", repr(float(starts[name])))
            for key, value in self.real_attributes.get(name, {}).items():
                real.set(key, value if key == "unit" else repr(float(value)))
                if key == "unit":
                    units.add(value)
        if units:
            definitions = Element("UnitDefinitions")
            for unit in sorted(units):
                exponents = {base: str(exponent) for base, exponent in base_unit(unit).items()}
                SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit", exponents)
            after = list(root).index(root.find("CoSimulation")) + 1  # the schema's order
            root.insert(after, definitions)
        structure = root.find("ModelStructure")
        unknowns = SubElement(structure, "InitialUnknowns")
        for index, variable in enumerate(variables.findall("ScalarVariable"), start=1):
            if variable.get("causality") == "output" and variable.get("initial") != "exact":
                SubElement(unknowns, "Unknown", index=str(index))
        return root

    def register_real(
        self,
        name: str,
        causality: Fmi2Causality,
        getter: Callable[[], float],
        setter: Callable[[float], Any] | None = None,
        variability: Fmi2Variability | None = None,
        unit: str = "1",
        minimum: float | None = None,
        maximum: float | None = None,
        **attributes: Any,
    ) -> None:
        """Register a Real whose setter refuses NaN, infinities and what ``setter`` rejects.

        ``unit`` (``1``: dimensionless), ``minimum`` and ``maximum`` go into the model description.
        """
        declared = {"unit": unit, "min": minimum, "max": maximum}
        self.real_attributes[name] = {key: value for key, value in declared.items() if value is not None}
        if variability is None:
            variability = (
                Fmi2Variability.tunable
                if causality == Fmi2Causality.parameter
                else Fmi2Variability.continuous
            )
        checked_setter = None
        if setter is not None:

            def checked_setter(value: float, _name=name, _setter=setter, _getter=getter) -> None:
                if value == _getter():  # hosts re-send unchanged inputs every step
                    return
                value = float(value)
                try:
                    if not math.isfinite(value):
                        raise ValueError("not finite")
                    _setter(value)
                except Exception as error:  # noqa: BLE001 - nothing may escape to pythonfmu
                    self.refuse(f"{_name} = {value!r} refused, nothing changed: {error}")

        self.register_variable(
            Real(name, causality=causality, variability=variability, getter=getter,
                 setter=checked_setter, **attributes)
        )

    def refuse(self, message: str) -> None:
        """Log ``message`` at fmi2Error; the next step reports it and is refused."""
        self.log(message, status=Fmi2Status.error)
        self.refusals.append(message)

    def _in_phase(self, function: str, *expected: str) -> bool:
        """Whether the instance is in one of ``expected``; logs why ``function`` is refused if not."""
        if self.phase in expected:
            return True
        self.log(f"{function}: called in {self.phase}; it belongs in {' or '.join(expected)}",
                 status=Fmi2Status.error)
        return False

    def enter_initialization_mode(self) -> None:
        if self._in_phase("fmi2EnterInitializationMode", INSTANTIATED):
            self.phase = INITIALIZATION

    def exit_initialization_mode(self) -> None:
        if not self._in_phase("fmi2ExitInitializationMode", INITIALIZATION):
            return
        try:
            self.initialize()
        except Exception:  # noqa: BLE001 - an exception here would reach pythonfmu
            self.log(f"fmi2ExitInitializationMode failed; the instance stays in initialization mode:\n"
                     f"{traceback.format_exc()}", status=Fmi2Status.error)
            return
        self.phase = STEP_COMPLETE

    def terminate(self) -> None:
        if self._in_phase("fmi2Terminate", INITIALIZATION, STEP_COMPLETE):
            self.phase = TERMINATED

    def initialize(self) -> None:
        """Build the running model from the values set so far (fmi2ExitInitializationMode)."""

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set_values("fmi2SetReal", Real, vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set_values("fmi2SetInteger", Integer, vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set_values("fmi2SetBoolean", Boolean, vrs, values)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._set_values("fmi2SetString", String, vrs, values)

    def _set_values(self, function: str, kind: type, vrs: list[int], values: list[Any]) -> None:
        """pythonfmu's setters, with what they would raise refused instead (see :meth:`refuse`)."""
        for vr, value in zip(vrs, values):
            variable = self.vars.get(vr)
            if variable is None or not isinstance(variable, kind):
                found = "not a variable" if variable is None else f"{variable.name}, not a {kind.__name__}"
                self.refuse(f"{function}: value reference {vr} is {found}")
            elif variable.causality not in SETTABLE or variable.setter is None:
                self.refuse(f"{function}: {variable.name} cannot be set: it is not an input or a parameter")
            elif self.phase == TERMINATED:
                self.refuse(f"{function}: {variable.name} cannot be set: the instance is terminated")
            else:
                try:
                    variable.setter(value)
                except Exception as error:  # noqa: BLE001 - nothing may escape to pythonfmu
                    self.refuse(f"{variable.name} = {value!r} refused, nothing changed: {error}")

    def setup_experiment(self, start_time: float, stop_time: float | None, tolerance: float | None) -> None:
        self.start_time = self.time = float(start_time)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance by any positive ``step_size``: a whole multiple of :attr:`base_step` runs
        :meth:`advance`, today's path; any other step :meth:`advance_partial` with the ticks that
        fall in it (those up to ``time + step_size`` and the tolerance)."""
        if not self._in_phase("fmi2DoStep", STEP_COMPLETE):
            return False
        tolerance = TIME_TOLERANCE * self.base_step
        if (self.refusals or not (math.isfinite(step_size) and step_size > 0.0)
                or not abs(current_time - self.time) <= tolerance):
            return self._refuse_step(current_time, step_size)
        count = 1 if step_size == self.base_step else steps_in(step_size, self.base_step)
        due = max(0, math.floor((self.time + step_size + tolerance - self.start_time) / self.base_step) - self.ticks)
        if count != due and due > MAX_PARTIAL_TICKS:
            self.log(f"communication step {step_size!r} s holds more than {MAX_PARTIAL_TICKS} base steps and is not "
                     f"a whole multiple of the {self.base_step:g} s base step; the step is refused",
                     status=Fmi2Status.error)
            return False
        try:
            done = self.advance(count) if count == due else self.advance_partial(due, step_size)
        except Exception:  # noqa: BLE001 - an exception here would reach pythonfmu
            self.log(f"step at t = {current_time!r} s failed:\n{traceback.format_exc()}",
                     status=Fmi2Status.error)
            return False
        if done:
            self.ticks += due
            end, tick = self.time + step_size, self.start_time + self.ticks * self.base_step
            self.time = tick if abs(end - tick) <= snap_tolerance(tick, tolerance) else end
        return done

    def _refuse_step(self, current_time: float, step_size: float) -> bool:
        if self.refusals:
            self.log(f"step at t = {current_time!r} s refused after refused values: "
                     + "; ".join(self.refusals), status=Fmi2Status.error)
            self.refusals.clear()
        elif not (math.isfinite(step_size) and step_size > 0.0):
            self.log(f"communication step {step_size!r} s at t = {current_time!r} s is not a positive, finite "
                     "duration; the step is refused", status=Fmi2Status.error)
        else:
            self.log(f"currentCommunicationPoint = {current_time!r} s, but the instance is at t = {self.time!r} s; "
                     "the step is refused", status=Fmi2Status.error)
        return False

    def advance(self, count: int) -> bool:
        """Run ``count`` base steps; return False (fmi2Discard) to refuse."""
        raise NotImplementedError

    def advance_partial(self, ticks: int, duration: float) -> bool:
        """A step of ``duration`` seconds that is not a whole multiple of :attr:`base_step`, in
        which ``ticks`` (0 or more) base ticks fall: a sampled-data model runs those ticks and
        holds its outputs in between, a continuous one integrates ``duration``. False refuses."""
        raise NotImplementedError

    def snapshot(self) -> Any:
        """Everything a later :meth:`restore` needs, sharing nothing mutable with the slave."""
        raise NotImplementedError

    def restore(self, snapshot: Any) -> None:
        """Go back to a :meth:`snapshot`, which stays usable for further restores."""
        raise NotImplementedError

    # fmi2GetFMUstate / fmi2SetFMUstate (the FMUs are built with canGetAndSetFMUstate): pythonfmu
    # keeps what _get_fmu_state returns as the state and hands it back to _set_fmu_state.
    def _get_fmu_state(self) -> Any:
        return {"phase": self.phase, "clock": (self.start_time, self.ticks, self.time), "slave": self.snapshot()}

    def _set_fmu_state(self, state: Any) -> None:
        try:
            self.restore(state["slave"])
            self.phase = state["phase"]
            self.start_time, self.ticks, self.time = state["clock"]
        except Exception:  # noqa: BLE001 - an exception here would reach pythonfmu
            self.log(f"fmi2SetFMUstate failed:\n{traceback.format_exc()}", status=Fmi2Status.error)
