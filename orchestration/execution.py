"""The execution: time as an integer step counter, the FMUs, the algorithm, events and observers.

This is the Python API (the RL env uses it)::

    from nacpg_cosim.components.build import BuiltinLocator

    with Execution.from_scenario("scenarios/paper-initial-gait.yaml", BuiltinLocator()) as execution:
        execution.run()                       # to the scenario's stop time
        arrays = execution.recorder.arrays()  # {"time": ..., "fish.x": ...}
        execution.reset()                     # fmi2Reset: no re-extraction, no re-instantiation
        execution.set_values({"cpg.A_1": "12 deg"})
        execution.run_for(5.0)

Each master step runs, in this order, the scenario manager (events due at this step), the
algorithm's step, then every observer's ``step_complete`` (libcosim's ``execution``). The steps
between events run in C where the system allows it (:mod:`~nacpg_cosim.orchestration.stepper`),
with the same results to the bit.

An FMI 3.0 FMU may ask to end the simulation (doStep's terminateSimulation). That is not a
failure: the execution stops at the end of the step in which that FMU reached the time it asked
for, as if it were the stop time; :attr:`Execution.ended_by` names it, the run is complete there
and stepping further raises CosimError until :meth:`Execution.reset`.
"""

from __future__ import annotations

import logging
import signal
import threading
import time as clock
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from nacpg_cosim.orchestration.algorithm import FixedStepAlgorithm
from nacpg_cosim.orchestration.errors import ConfigError, CosimError, ErrorCode, FmiStatus, FmuCallError, Problem
from nacpg_cosim.orchestration.events import ScenarioManager
from nacpg_cosim.orchestration.fmi import FmuInstance, Variable
from nacpg_cosim.orchestration.handles import VariableGroup, VariableHandle, parse_settings
from nacpg_cosim.orchestration.observers import Observer, TimeSeriesRecorder
from nacpg_cosim.orchestration.scenario_file import (
    Scenario,
    VariableRef,
    load_scenario,
)
from nacpg_cosim.orchestration.stepper import END_REQUESTED, RECORDER_FULL, NativeLoop
from nacpg_cosim.orchestration.system import Locator, System, on_grid, resolve
from nacpg_cosim.orchestration.values import Assignment

logger = logging.getLogger(__name__)


class DeferredInterrupt:
    """Within the block, a SIGINT only sets :attr:`pending` (in the main thread, and only where
    Python's default handler is installed); the default handler is back after the first one.
    Where SIGINT is ignored (a background job of a shell script), it stays ignored, and
    :func:`interrupt` (SIGTERM's handler calls it) sets :attr:`pending` instead."""

    _ignoring: list[DeferredInterrupt] = []
    """The blocks in force, innermost last, that SIGINT's being ignored left uninstalled."""

    def __init__(self) -> None:
        self.pending = False
        self._installed = self._listed = False

    def __enter__(self) -> DeferredInterrupt:
        if threading.current_thread() is threading.main_thread():
            handler = signal.getsignal(signal.SIGINT)
            if handler is signal.default_int_handler:
                signal.signal(signal.SIGINT, self._handle)
                self._installed = True
            elif handler is signal.SIG_IGN:
                DeferredInterrupt._ignoring.append(self)
                self._listed = True
        return self

    def _handle(self, _signum, _frame) -> None:
        self.pending = True
        signal.signal(signal.SIGINT, signal.default_int_handler)

    def __exit__(self, *exc_info) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        if self._listed:
            DeferredInterrupt._ignoring.remove(self)


def interrupt(frame) -> None:
    """Interrupt as a SIGINT would: through SIGINT's handler if it has a Python one; else (SIGINT
    ignored or left to the system) as Python's default handler would, deferred within a
    :class:`DeferredInterrupt` block."""
    handler = signal.getsignal(signal.SIGINT)
    if callable(handler):
        handler(signal.SIGINT, frame)
    elif DeferredInterrupt._ignoring:
        DeferredInterrupt._ignoring[-1].pending = True
    else:
        raise KeyboardInterrupt


class Execution:
    """Runs one :class:`~nacpg_cosim.orchestration.system.System`; create it once, reset it cheaply."""

    def __init__(self, system: System, record: bool = True, owns_system: bool = False,
                 fmi_call_logger: Callable[[str], None] | None = None,
                 native_loop: bool = True) -> None:
        """
        :param system: the resolved system (see :func:`nacpg_cosim.orchestration.system.resolve`).
        :param record: keep a :class:`TimeSeriesRecorder` of ``system.outputs``.
        :param owns_system: close the system (delete the extracted FMUs) on :meth:`close`.
        :param fmi_call_logger: receives a line per FMI call (tracing).
        :param native_loop: step in C where the system allows it (:mod:`~nacpg_cosim.orchestration.stepper`);
            False: always in Python, to compare.
        """
        self.system = system
        self._owns_system = owns_system
        self.instances: dict[str, FmuInstance] = {}
        self._end_requests: list[tuple[str, float]] = []
        """(component, time) of each FMU that asked to end the simulation."""
        try:
            for name, spec in system.components.items():
                self.instances[name] = spec.model.instantiate(name, fmi_call_logger,
                                                              self._end_requests)
        except FmuCallError:
            self._free()
            if owns_system:
                system.close()
            raise
        self.algorithm = FixedStepAlgorithm(
            self.instances, {n: c.decimation for n, c in system.components.items()},
            system.outputs, system.connections, system.step_size, system.time,
            system.scenario.algorithm, system.order)
        self.scenario_manager = ScenarioManager(system.events, self._apply)
        self._initialized = False
        self.recorder: TimeSeriesRecorder | None = None
        self.observers: list[Observer] = []
        if record:
            self.recorder = self.add_recorder(system.outputs)
        self.step_count = 0
        """Master steps completed since the start."""
        self.wall_time = 0.0
        """Seconds spent stepping since the last (re)start."""
        self.initialization_time = 0.0
        """Seconds the last (re)initialization took."""
        self.failure: FmuCallError | None = None
        self.ended_by: tuple[str, float] | None = None
        """(component, time) of the FMU that ended the simulation, if one did."""
        self._fatal: set[str] = set()
        self._errored: set[str] = set()
        """Components that answered fmi2Error or fmi2Fatal: FMI allows them no fmi2Terminate."""
        self._closed = False
        self._use_native_loop = native_loop
        self._native: NativeLoop | None = None
        self._native_key: tuple[int, ...] | None = None
        """The observers the loop in C was made for."""

    def add_recorder(self, variables: Sequence[str | tuple[str, Variable]],
                     sink: Callable[[TimeSeriesRecorder], None] | None = None,
                     record_every: int | None = None,
                     capacity: int | None = None) -> TimeSeriesRecorder:
        """A new observer recording ``variables`` (``component.variable`` names or (component,
        variable) pairs, that the algorithm reads: the system's outputs) every ``record_every``
        steps (default: the scenario's), in memory (``capacity`` rows preallocated, default the
        whole run's) or streamed to ``sink`` (see :class:`TimeSeriesRecorder`). Added after
        :meth:`initialize`, it records from the current step on."""
        system, algorithm = self.system, self.algorithm
        pairs = [self.system.variable(v) if isinstance(v, str) else v for v in variables]
        unread = [f"{c}.{v.name}" for c, v in pairs
                  if (c, v.name) not in algorithm.index and (c, v.name) not in algorithm.typed]
        if unread:
            raise ConfigError([Problem(f"{name} is not among the system's outputs: the master "
                                       "does not read it at each step") for name in unread])
        every = system.record_every if record_every is None else record_every
        real = [(c, v) for c, v in pairs if v.is_signal]
        typed = [(c, v, *algorithm.typed[(c, v.name)]) for c, v in pairs if not v.is_signal]
        recorder = TimeSeriesRecorder(
            algorithm.signals, [algorithm.index[(c, v.name)] + k for c, v in real for k in range(v.size)],
            [name for c, v in real for name in v.element_names(c)],
            capacity=system.steps // every + 1 if capacity is None else capacity,
            time=system.time, decimation=every,
            typed=[(name, port.values, first + k) for c, v, port, first in typed
                   for k, name in enumerate(v.element_names(c))],
            sink=sink, booleans=[name for c, v in pairs if v.kind == "Boolean"
                                 for name in v.element_names(c)],
            order=[name for c, v in pairs for name in v.element_names(c)])
        self.observers.append(recorder)
        if self._initialized:
            recorder.simulation_initialized(self.step_count, self.time)
        return recorder

    @classmethod
    def from_scenario(cls, scenario: Scenario | str | Path, locate: Locator | None = None,
                      **kwargs) -> Execution:
        """Load (if a path), resolve (``locate`` finds named components' FMUs, see
        :data:`~nacpg_cosim.orchestration.system.Locator`) and instantiate a scenario, then
        initialize it."""
        if not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        execution = cls(resolve(scenario, locate), owns_system=True, **kwargs)
        try:
            execution.initialize()
        except CosimError:
            execution.close()
            raise
        return execution

    # --- time ------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.system.time(self.step_count)

    @property
    def stop_time(self) -> float:
        return self.system.stop_time

    # --- lifecycle -------------------------------------------------------------------------
    def initialize(self, start: Sequence[Assignment] = ()) -> None:
        """Apply the start values (the system's, then ``start``), initialize the FMUs and settle
        the connected inputs.

        A start value an FMU refuses is a scenario problem: every refusal is collected, with
        the FMU's log line, into one ConfigError.
        """
        self.require_open()
        started = clock.perf_counter()
        self._initialized = False  # until this one succeeds: a failed one leaves nothing to terminate
        self.step_count = 0
        self.failure = None
        self.ended_by = None
        self._end_requests.clear()
        problems = self.apply_start_values(start)
        if problems:
            raise ConfigError(problems, self._source())
        for instance in self.instances.values():
            self._guarded(instance, instance.enter_initialization_mode)
        self.algorithm.initialize()
        for instance in self.instances.values():
            self._guarded(instance, instance.exit_initialization_mode)
        self.algorithm.read_outputs()
        self.scenario_manager.restart()
        for observer in self.observers:
            observer.simulation_initialized(0, self.time)
        self._initialized = True
        self.wall_time = 0.0
        self.initialization_time = clock.perf_counter() - started

    def apply_start_values(self, start: Sequence[Assignment] = ()) -> list[Problem]:
        """Set up the experiment and set the start values; return those the FMUs refuse. A
        system's start value that ``start`` overrides is not set (the override is: the FMU ends
        with the same values, and a sweep's point sets each varied variable once)."""
        problems = []
        overridden = {(a.component, a.variable.name) for a in start}
        for name, instance in self.instances.items():
            instance.setup_experiment(self.system.start_time, self.stop_time)
            kept = [a for a in self.system.components[name].start if (name, a.variable.name) not in overridden]
            extra = [a for a in start if a.component == name]
            for assignment in (*kept, *extra):
                try:
                    instance.set_value(assignment.variable, assignment.value)
                except FmuCallError as error:
                    log = "; ".join(error.log or instance.recent_log(1)) or "no log message"
                    problems.append(Problem(f"{name}: the FMU refused the start value "
                                            f"{assignment}: {log}", assignment.line))
        return problems

    def _source(self) -> str | None:
        source = self.system.scenario.source
        return str(source) if source else None

    def _guarded(self, instance: FmuInstance, call: Callable[[], None]) -> None:
        try:
            call()
        except FmuCallError as error:
            raise error.located(instance.name, self.time, instance.recent_log()) from error

    def reset(self, start: Mapping[str, float | str] | None = None) -> None:
        """Back to the start: fmi2Reset every FMU and initialize again (no re-extraction).

        ``start`` overrides start values for this run, ``{"cpg.A_1": "12 deg"}``: the FMUs start
        from them rather than change to them (a CPG starts on its new limit cycle).
        """
        self.require_open()
        self.restart(self.system.assignments(parse_settings((start or {}).items()), during_run=False))

    def restart(self, start: Sequence[Assignment] = ()) -> None:
        """:meth:`reset` with start values checked already (a sweep's are, once, when it is
        defined: its workers skip a check that took half of a reset)."""
        self.require_open()
        for name, instance in self.instances.items():
            if name in self._fatal:
                raise CosimError(f"component '{name}' failed fatally and cannot be reset",
                                 ErrorCode.MODEL_ERROR)
            self._guarded(instance, instance.reset)
        self._errored.clear()
        self.initialize(start)

    def require_open(self) -> None:
        """Raise CosimError if the execution is closed (its FMUs freed)."""
        if self._closed:
            raise CosimError("the execution is closed: its FMUs are freed; make a new one")

    def close(self) -> None:
        """Terminate (unless an FMU failed with an error) and free every FMU; safe to call twice."""
        self._closed = True
        for name, instance in self.instances.items():
            if self._initialized and name not in self._errored:
                try:
                    instance.terminate()
                except FmuCallError as error:
                    logger.warning("%s: %s", name, error)
        self._free()
        self._initialized = False
        if self._owns_system:
            self.system.close()

    def _free(self) -> None:
        for instance in self.instances.values():
            instance.free()

    def __enter__(self) -> Execution:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    # --- stepping --------------------------------------------------------------------------
    def step(self, count: int = 1) -> None:
        """Run ``count`` master steps. An FMU failure raises FmuCallError and is kept in
        :attr:`failure`; the recorder holds every step completed before it.

        Ctrl-C raises KeyboardInterrupt between two steps, never inside an FMU: the FMUs share
        this interpreter, and pythonfmu turns an exception in a slave into fmi2Fatal. That is
        after the step in progress in the Python loop, within :data:`~nacpg_cosim.orchestration.stepper.BUDGET`
        (0.02 s) in the loop in C. A second Ctrl-C interrupts at once (in the loop in C, as
        soon as Python code runs: a pythonfmu FMU's, or the loop's return).
        """
        self.require_open()
        if not self._initialized:
            raise CosimError("initialize() the execution before stepping")
        if self.failure is not None:
            raise CosimError(f"the execution failed earlier: {self.failure}",
                             ErrorCode.MODEL_ERROR)
        if self.ended_by is not None:
            raise CosimError(f"component '{self.ended_by[0]}' ended the simulation at "
                             f"t = {self.ended_by[1]:g} s; reset() to run again")
        started = clock.perf_counter()
        try:
            with DeferredInterrupt() as interrupt:
                end = self.step_count + count
                loop = self._native_loop()
                if loop is None:
                    self._python_steps(end, interrupt)
                else:
                    self._native_steps(loop, end, interrupt)
        except FmuCallError as error:
            self.failure = error
            if error.status >= FmiStatus.Error and error.component:
                self._errored.add(error.component)
            if error.status >= FmiStatus.Fatal and error.component:
                self._fatal.add(error.component)
            raise
        finally:
            self.wall_time += clock.perf_counter() - started

    def _native_loop(self) -> NativeLoop | None:
        """The loop in C for this execution's system and observers, made again when the
        observers change; None if it steps in Python."""
        key = tuple(map(id, self.observers))
        if self._native_key != key:
            self._native_key = key
            self._native = NativeLoop.of(self.algorithm, self.system.start_time, self.observers) \
                if self._use_native_loop else None
        return self._native

    def _python_steps(self, end: int, interrupt: DeferredInterrupt) -> None:
        """Step in Python up to master step ``end``, or to where an FMU ends the run."""
        manager, algorithm = self.scenario_manager, self.algorithm
        for step in range(self.step_count, end):
            manager.step_commencing(step)
            algorithm.do_step(step)
            if self._complete(step):
                break
            if interrupt.pending:
                raise KeyboardInterrupt

    def _native_steps(self, loop: NativeLoop, end: int, interrupt: DeferredInterrupt) -> None:
        """Step in C up to master step ``end``, or to where an FMU ends the run; the steps that
        need Python (an event's, one a recorder must grow or stream for, those after an FMU
        asked to end at a later time) step there."""
        manager = self.scenario_manager
        while self.step_count < end and self.ended_by is None:
            step = self.step_count
            due = manager.next_step
            until = end if due is None else min(end, max(due, step))
            if until == step or self._end_requests:
                self._python_steps(step + 1, interrupt)
                continue
            try:
                outcome = loop.run(step, until - step)
            finally:
                self.step_count = step + loop.completed
            if outcome == RECORDER_FULL:
                self._python_steps(self.step_count + 1, interrupt)
            elif outcome == END_REQUESTED:
                self._complete(self.step_count)
            if interrupt.pending:
                raise KeyboardInterrupt

    def _complete(self, step: int) -> bool:
        """After the algorithm's master step ``step``: count it and tell the observers, unless an
        FMU ended the run at its start; whether an FMU ended the run."""
        if self._end_requests and self._end_reached(step):
            return True  # an FMU ended at this step's start (FMI 2: it discarded it): not counted
        self.step_count = step + 1
        time = self.system.time(step + 1)
        for observer in self.observers:
            observer.step_complete(step + 1, time)
        return bool(self._end_requests) and self._end_reached(step + 1)

    def _end_reached(self, step: int) -> bool:
        """Whether the earliest time an FMU asked to end at is at or before master step ``step``
        (for an FMI 3 FMU the end of its step, later than the master step's if it is decimated;
        for an FMI 2 FMU that discarded a step, the time it reached); logs the end. Checked right
        after stepping, with the step's start (a step an FMU discarded does not count), and
        after recording, with its end."""
        component, time = min(self._end_requests, key=lambda request: request[1])
        if round((time - self.system.start_time) / self.system.step_size) > step:
            return False
        self.ended_by = (component, time)
        logger.warning("component '%s' ended the simulation at t = %g s; the run stops there",
                       component, time)
        return True

    def run_until(self, time: float) -> None:
        """Step until ``time`` (on the step grid, or the next step after it)."""
        target = on_grid(time, self.system.start_time, self.system.step_size)
        if target is None:
            target = int((time - self.system.start_time) / self.system.step_size) + 1
        if target > self.step_count:
            self.step(target - self.step_count)

    def run_for(self, duration: float) -> None:
        self.run_until(self.time + duration)

    def run(self) -> None:
        """Step to the scenario's stop time."""
        self.run_until(self.stop_time)

    # --- values ----------------------------------------------------------------------------
    def _apply(self, assignments: Sequence[Assignment]) -> None:
        for assignment in assignments:
            instance = self.instances[assignment.component]
            self._guarded(instance, lambda: instance.set_value(assignment.variable,
                                                               assignment.value))

    def set_values(self, values: Mapping[str, float | str]) -> None:
        """Set inputs or tunable parameters now: ``{"cpg.A_1": "12 deg", "cpg.omega": 6.28}``.

        Names, causality, units and declared ranges are checked first; nothing is set if any
        value is wrong (ConfigError lists them all).
        """
        self.require_open()
        self._apply(self.system.assignments(parse_settings(values.items())))

    def set_handle_values(self, handles: Sequence[VariableHandle],
                          values: Sequence[float | str]) -> None:
        """:meth:`set_values` for variables looked up already (what a handle's ``set`` calls)."""
        self.require_open()
        settings = parse_settings((VariableRef(h.component, h.variable.name), value)
                                  for h, value in zip(handles, values))
        self._apply(self.system.checked_values(
            (h.component, h.variable, setting) for h, setting in zip(handles, settings)))

    def variable(self, name: str) -> VariableHandle:
        """A handle on ``component.variable`` to read and set it without looking it up again;
        ConfigError if there is no such variable (naming the closest ones)."""
        self.require_open()
        return VariableHandle(self, *self.system.variable(name))

    def handles(self, names: Sequence[str]) -> VariableGroup:
        """A :class:`VariableGroup` reading the Real variables ``names`` into one float64 array,
        in that order; ConfigError lists every name that is unknown or not Real."""
        self.require_open()
        found, problems = [], []
        for name in names:
            try:
                found.append(self.variable(name))
            except ConfigError as error:
                problems.extend(error.problems)
        if problems:
            raise ConfigError(problems)
        return VariableGroup(self, found)

    def get(self, name: str) -> float | int | bool | str:
        """The current value of ``component.variable`` (a handle reads it without the lookup)."""
        return self.variable(name).get()

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of stepping, since the last (re)start."""
        simulated = self.step_count * self.system.step_size
        return simulated / self.wall_time if self.wall_time > 0 else float("nan")
