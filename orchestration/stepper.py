"""The fixed-step loop in C (stepper.c): master steps without Python between the FMUs' calls.

:class:`NativeLoop` hands stepper.c a plan of an execution, built once: per FMU its library's
doStep and get/set Real (FMI 2) or Float64 (FMI 3) functions and its instance, its ports' value
references and values (the connected inputs, its slice of the signals), its inputs' sources in
the signals; the calls of each phase of the decimation cycle in :meth:`FixedStepAlgorithm.operations`'
order (Jacobi or Gauss-Seidel); and each recorder's buffers. It makes the same calls, with the
same arguments, as the Python loop, so the results are the same to the bit. A run of it stops
where Python must act (:class:`~nacpg_cosim.orchestration.execution.Execution` does): at the next
event, a recorder's full buffer, an FMU's failure, discarded step or end request, and after
:data:`BUDGET` seconds, so that a Ctrl-C or SIGTERM is answered within it.

It is called through ``ctypes.CDLL``, which releases the GIL for the call. pythonfmu's FMUs take
the GIL themselves in every FMI function (``PyGILState_Ensure``), as they must already for the
master's direct ctypes calls, so they run in the loop too; their log callbacks are ctypes
callbacks, which also take it.

Systems fall back to the Python loop (:meth:`NativeLoop.of` says None) when they have variables
of other types than float64 recorded or connected (integers, Booleans, strings, Float32, Binary:
ports of their own type, copied with numpy's conversions), when the FMI calls are traced
(``--fmi-logging``), when an observer is not a float64 :class:`TimeSeriesRecorder`, and when
there is no C compiler; so do the steps after an FMU asked to end the simulation at a later
time (a decimated FMI 3 FMU, at the end of its step), up to that time. Setting
:data:`PYTHON_LOOP` in the environment (or ``Execution(..., native_loop=False)``) selects the
Python loop, to compare.

The library is compiled on first use into the per-user cache (``~/.cache/nacpg-cosim/`` on
Linux), its file named by a hash of the source and flags, as the fish's kernel is.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import platformdirs

from nacpg_cosim.orchestration.algorithm import FEED, READ, STEP, FixedStepAlgorithm
from nacpg_cosim.orchestration.errors import FmuCallError
from nacpg_cosim.orchestration.fmi import FmuInstance
from nacpg_cosim.orchestration.observers import TimeSeriesRecorder

logger = logging.getLogger(__name__)

SOURCE = Path(__file__).with_name("stepper.c")
FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fPIC", "-shared")
"""The project's portable code-generation flags (the fish kernel's and the native FMUs'), as a
shared library."""
BUDGET = 0.02
"""Seconds a run of the loop takes at most (give or take a step): Ctrl-C answers within it."""
PYTHON_LOOP = "ORCHESTRATE_PYTHON_LOOP"
"""An environment variable: set to 1, executions step in the Python loop."""
DONE, BUDGET_SPENT, RECORDER_FULL, FAILED, DISCARDED, END_REQUESTED = range(6)
"""Why a run stopped (stepper.c's outcome)."""


class _Port(ctypes.Structure):
    _fields_ = [("references", ctypes.c_void_p), ("reference_count", ctypes.c_size_t),
                ("values", ctypes.c_void_p), ("value_count", ctypes.c_size_t)]


class _Slot(ctypes.Structure):
    _fields_ = [("version", ctypes.c_int32), ("ended", ctypes.c_int32), ("instance", ctypes.c_void_p),
                ("do_step", ctypes.c_void_p), ("get", ctypes.c_void_p), ("set", ctypes.c_void_p),
                ("step_size", ctypes.c_double), ("inputs", _Port), ("outputs", _Port),
                ("sources", ctypes.c_void_p)]


class _Operation(ctypes.Structure):
    _fields_ = [("kind", ctypes.c_int32), ("slot", ctypes.c_int32)]


class _Recorder(ctypes.Structure):
    _fields_ = [("rows", ctypes.c_void_p), ("steps", ctypes.c_void_p), ("capacity", ctypes.c_int64),
                ("held", ctypes.c_int64), ("column_count", ctypes.c_int64), ("every", ctypes.c_int64),
                ("columns", ctypes.c_void_p)]


class _Plan(ctypes.Structure):
    _fields_ = [("signals", ctypes.c_void_p), ("start_time", ctypes.c_double), ("step_size", ctypes.c_double),
                ("budget", ctypes.c_double), ("slots", ctypes.POINTER(_Slot)),
                ("operations", ctypes.POINTER(_Operation)), ("phase_starts", ctypes.POINTER(ctypes.c_int64)),
                ("phase_count", ctypes.c_int64), ("recorders", ctypes.POINTER(_Recorder)),
                ("recorder_count", ctypes.c_int64)]


class _Result(ctypes.Structure):
    _fields_ = [("done", ctypes.c_int64), ("operation", ctypes.c_int32), ("status", ctypes.c_int32)]


def library_name() -> str:
    """The library's file name for the current source and flags."""
    digest = hashlib.sha256(SOURCE.read_bytes() + " ".join(FLAGS).encode()).hexdigest()[:16]
    return f"stepper_{digest}.so"


def _compile(target: Path) -> None:
    """Compile stepper.c into ``target``, atomically (beside it, then renamed)."""
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise OSError("no C compiler found ($CC, cc or gcc)")
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, scratch = tempfile.mkstemp(suffix=".so", dir=target.parent)
    os.close(handle)
    try:
        result = subprocess.run([compiler, *FLAGS, "-o", scratch, str(SOURCE)], capture_output=True, text=True)
        if result.returncode != 0:
            raise OSError(f"{compiler} failed on {SOURCE}:\n{result.stderr}")
        os.replace(scratch, target)
    finally:
        Path(scratch).unlink(missing_ok=True)


@functools.cache
def load_library() -> ctypes.CDLL | None:
    """stepper.c's library, compiled into the per-user cache on first use; None (logged once)
    if it cannot be had: executions then step in Python."""
    path = Path(platformdirs.user_cache_dir("nacpg-cosim")) / library_name()
    try:
        if not path.exists():
            _compile(path)
        library = ctypes.CDLL(str(path))
    except OSError as error:
        logger.warning("the loop in C is unavailable, stepping in Python: %s", error)
        return None
    library.stepper_run.argtypes = (ctypes.POINTER(_Plan), ctypes.c_int64, ctypes.c_int64, ctypes.POINTER(_Result))
    library.stepper_run.restype = ctypes.c_int
    return library


def _address(array: np.ndarray | ctypes.Array) -> int:
    return array.ctypes.data if isinstance(array, np.ndarray) else ctypes.addressof(array)


def _port(port) -> _Port:
    return _Port(_address(port.value_references), port.size, _address(port.values), port.value_count)


class NativeLoop:
    """An execution's plan for stepper.c, and runs of it."""

    def __init__(self, library: ctypes.CDLL, algorithm: FixedStepAlgorithm, start_time: float,
                 recorders: Sequence[TimeSeriesRecorder]) -> None:
        self._run = library.stepper_run
        self.algorithm = algorithm
        slots = algorithm.slots
        self._slots = (_Slot * max(len(slots), 1))()
        for place, slot in zip(self._slots, slots):
            handle, do_step, get, set_ = slot.instance.hot_functions()
            place.version = int(slot.instance.interface.version[0])
            place.instance, place.do_step, place.get, place.set = handle, do_step, get, set_
            place.step_size = slot.step_size
            place.inputs, place.outputs = _port(slot.inputs), _port(slot.outputs)
            place.sources = slot.sources.ctypes.data
        self.phases = [algorithm.operations(phase) for phase in range(algorithm.cycle)]
        """Per phase of the cycle, its calls: what :attr:`FixedStepAlgorithm.operations` says."""
        numbers = {id(slot): number for number, slot in enumerate(slots)}
        calls = [(kind, numbers[id(slot)]) for phase in self.phases for kind, slot in phase]
        self._operations = (_Operation * max(len(calls), 1))(*calls)
        starts = np.cumsum([0] + [len(phase) for phase in self.phases])
        self._phase_starts = (ctypes.c_int64 * len(starts))(*starts.tolist())
        self.recorders = list(recorders)
        self._recorders = (_Recorder * max(len(recorders), 1))()
        for place, recorder in zip(self._recorders, recorders):
            _, _, columns, place.every = recorder.buffers()
            place.column_count, place.columns = len(columns), columns.ctypes.data
        self._bound: list[np.ndarray | None] = [None] * len(recorders)
        """The row buffer of each recorder that the plan points to (a full one is replaced)."""
        self._plan = _Plan(algorithm.signals.ctypes.data, start_time, algorithm.step_size, BUDGET, self._slots,
                           self._operations, self._phase_starts, len(self.phases), self._recorders, len(recorders))
        self._result = _Result()

    @classmethod
    def of(cls, algorithm: FixedStepAlgorithm, start_time: float, observers: Sequence) -> NativeLoop | None:
        """The loop for ``algorithm`` observed by ``observers``; None if the system falls back
        to the Python loop (see the module's docstring)."""
        library = None if os.environ.get(PYTHON_LOOP) == "1" else load_library()
        if (library is None
                or not all(isinstance(s.instance, FmuInstance) and not s.instance.traced
                           and not s.typed_inputs and not s.typed_outputs for s in algorithm.slots)
                or not all(type(o) is TimeSeriesRecorder and o.float64_only for o in observers)):
            return None
        return cls(library, algorithm, start_time, observers)

    def run(self, first: int, count: int) -> int:
        """Run up to ``count`` master steps from step ``first``; why it stopped (:attr:`completed`
        says how many steps it completed).

        A failure raises FmuCallError as the Python loop does (the component, the time of the
        step and the log). A step an FMU discarded to end the simulation is finished in Python,
        and the run stops there, with the end requests of that step's FMUs made, as at an FMI 3
        FMU's request: the caller completes that step. The recorders hold every row of the steps
        completed.
        """
        self._result.done = 0
        for number, (place, recorder) in enumerate(zip(self._recorders, self.recorders)):
            rows, steps, _, _ = recorder.buffers()
            if rows is not self._bound[number]:
                place.rows, place.steps, place.capacity = rows.ctypes.data, steps.ctypes.data, len(steps)
                self._bound[number] = rows
            place.held = len(recorder)
        result = self._result
        outcome = self._run(self._plan, first, count, result)
        for place, recorder in zip(self._recorders, self.recorders):
            recorder.hold(place.held)
        step = first + result.done
        if outcome in (FAILED, DISCARDED):
            kind, slot = self.phases[step % len(self.phases)][result.operation]
            self._report_end_requests(step)
            if outcome == DISCARDED and slot.instance.ended_by_discard(self.algorithm.time(step), slot.step_size):
                self.algorithm.finish_step(step, result.operation + 1)
                return END_REQUESTED
            interface = slot.instance.interface
            function = {FEED: interface.set_real, STEP: interface.do_step, READ: interface.get_real}[kind]
            raise self.algorithm.located(FmuCallError(function, result.status), slot, step)
        if outcome == END_REQUESTED:
            self._report_end_requests(step)
        return outcome

    @property
    def completed(self) -> int:
        """How many steps the last :meth:`run` completed."""
        return self._result.done

    def _report_end_requests(self, step: int) -> None:
        """Each FMI 3 FMU that asked to end the simulation in master step ``step`` says so, in
        the order they stepped (as the Python loop's instances do), and its flag is cleared."""
        for kind, slot in self.phases[step % len(self.phases)]:
            place = self._slots[self.algorithm.slots.index(slot)]
            if kind == STEP and place.ended:
                slot.instance.request_end(self.algorithm.time(step) + slot.step_size)
                place.ended = 0
