"""The fish advanced in whole base steps or to any time, by the C kernel or the numpy reference.

A swimmer owns its state, the command held over a step and the outputs at the last
communication point (named by :data:`fish.model.OUTPUT_NAMES`). Both implementations expose
``command`` and ``output`` as indexable sequences of floats that stay the same objects for the
swimmer's life, so a caller in a hot loop can read them without allocating. Set commands with
:meth:`Swimmer.set_command`, which applies the servo limits; writing ``command`` bypasses them.
"""

from __future__ import annotations

import ctypes
import logging
from collections.abc import Sequence

import numpy as np

from . import model
from .bodies import JOINT_COUNT, STATE_SIZE, build_layout, initial_state
from .kernel import Kernel, load_kernel
from .parameters import FishParameters
from .servo import limit_command

logger = logging.getLogger(__name__)

OUTPUT_SIZE = len(model.OUTPUT_NAMES)


class KernelError(RuntimeError):
    """The kernel reported a layout it cannot handle or a singular mass matrix."""


class Swimmer:
    """Common part: parameters, layout, step and sub-step count."""

    def __init__(self, params: FishParameters, step: float = 0.01, substeps: int = 4):
        if substeps < 1:
            raise ValueError(f"substeps = {substeps!r} must be at least 1")
        self.step = step
        """Communication step [s]."""
        self.substeps = substeps
        """RK4 sub-steps per communication step."""
        self.set_parameters(params)

    def set_parameters(self, params: FishParameters) -> None:
        """Use ``params`` from now on and restart from their initial state."""
        self.params = params
        self.layout = build_layout(params)
        self.reset()

    def reset(self, state: Sequence[float] | None = None) -> None:
        """Restart from ``state`` (default: the parameters' initial state) with a zero command."""
        raise NotImplementedError

    def refresh(self) -> None:
        """Recompute the outputs at the current state under the current command."""
        raise NotImplementedError

    def set_command(self, angles: Sequence[float]) -> bool:
        """Hold the four joint angles ``angles`` [rad] from now on, limited as the servos limit
        commands (:func:`fish.servo.limit_command`); True if they had to be clamped."""
        limited, clamped = limit_command(angles, self.params.servo_angle_limit,
                                         self.params.servo_summed_angle_limit)
        command = self.command
        command[0], command[1], command[2], command[3] = limited
        return clamped

    def advance(self, steps: int = 1) -> None:
        """Integrate ``steps`` communication steps with the command held, then update outputs."""
        raise NotImplementedError

    def integrate(self, duration: float) -> None:
        """Integrate ``duration`` seconds with the command held, in RK4 sub-steps of
        ``step / substeps`` and a last, shorter one (:func:`fish.model.substeps`), then update
        the outputs."""
        raise NotImplementedError

    @property
    def state(self) -> np.ndarray:
        """A copy of the state (see :data:`fish.bodies.STATE_SIZE`)."""
        raise NotImplementedError


class CompiledSwimmer(Swimmer):
    """Advances through kernel.c: one foreign call per :meth:`advance`."""

    def __init__(self, params: FishParameters, kernel: Kernel, step: float = 0.01,
                 substeps: int = 4):
        self.kernel = kernel
        self.command = (ctypes.c_double * JOINT_COUNT)()
        self.output = (ctypes.c_double * OUTPUT_SIZE)()
        self._state = (ctypes.c_double * STATE_SIZE)()
        self._saved_state = (ctypes.c_double * STATE_SIZE)()
        """The state before the step in progress: a failing step puts it back."""
        super().__init__(params, step, substeps)

    def reset(self, state: Sequence[float] | None = None) -> None:
        packed = self.layout.packed()
        self._packed = (ctypes.c_double * len(packed))(*packed)
        self._state[:] = list(initial_state(self.params) if state is None else state)
        self.command[:] = [0.0] * JOINT_COUNT
        pointer = ctypes.c_void_p
        self._call_arguments = (pointer(ctypes.addressof(self._packed)), pointer(ctypes.addressof(self._state)),
                                pointer(ctypes.addressof(self.command)))
        self._output_address = pointer(ctypes.addressof(self.output))
        # ctypes objects made once: converting Python numbers costs a third of a microsecond a call
        self._one_step = (*self._call_arguments, ctypes.c_double(self.step / self.substeps), ctypes.c_int(1),
                          ctypes.c_int(self.substeps), self._output_address)
        self.refresh()

    def refresh(self) -> None:
        self._check(self.kernel.library.fish_outputs(*self._call_arguments, self._output_address))

    def advance(self, steps: int = 1) -> None:
        ctypes.memmove(self._saved_state, self._state, ctypes.sizeof(self._state))
        if steps == 1:
            status = self.kernel.library.fish_advance(*self._one_step)
        else:
            status = self.kernel.library.fish_advance(
                *self._call_arguments, self.step / self.substeps, steps, self.substeps, self._output_address)
        self._keep_or_restore(status)

    def integrate(self, duration: float) -> None:
        ctypes.memmove(self._saved_state, self._state, ctypes.sizeof(self._state))
        self._keep_or_restore(self.kernel.library.fish_integrate(
            *self._call_arguments, duration, self.step / self.substeps, self._output_address))

    def _keep_or_restore(self, status: int) -> None:
        """After a kernel call from the saved state: keep it, or put the saved state back and fail."""
        if status != 0:  # the step did not happen: the state is as it was
            ctypes.memmove(self._state, self._saved_state, ctypes.sizeof(self._state))
            self.refresh()
        self._check(status)

    @staticmethod
    def _check(status: int) -> None:
        if status != 0:
            raise KernelError("the fish kernel failed (too many strip points or a singular mass matrix)")

    @property
    def state(self) -> np.ndarray:
        return np.array(self._state[:])


class ReferenceSwimmer(Swimmer):
    """Advances through the numpy reference; slow (milliseconds per step), always available."""

    def __init__(self, params: FishParameters, step: float = 0.01, substeps: int = 4):
        self.command = [0.0] * JOINT_COUNT
        self.output = [0.0] * OUTPUT_SIZE
        super().__init__(params, step, substeps)

    def reset(self, state: Sequence[float] | None = None) -> None:
        self._state = np.array(initial_state(self.params) if state is None else state, dtype=float)
        self.command[:] = [0.0] * JOINT_COUNT
        self.refresh()

    def refresh(self) -> None:
        self.output[:] = model.outputs(self.layout, self._state, np.array(self.command)).tolist()

    def advance(self, steps: int = 1) -> None:
        command = np.array(self.command, dtype=float)
        self._state = model.rk4_step(self.layout, self._state, command, steps * self.step,
                                     steps * self.substeps)
        self.refresh()

    def integrate(self, duration: float) -> None:
        command = np.array(self.command, dtype=float)
        self._state = model.integrate(self.layout, self._state, command, duration, self.step / self.substeps)
        self.refresh()

    @property
    def state(self) -> np.ndarray:
        return self._state.copy()


def make_swimmer(params: FishParameters | None = None, step: float = 0.01, substeps: int = 4,
                 compiled: bool = True) -> Swimmer:
    """A compiled swimmer if the kernel loads (and ``compiled``), else the numpy reference."""
    params = FishParameters() if params is None else params
    kernel = load_kernel() if compiled else None
    if kernel is None:
        if compiled:
            logger.warning("falling back to the numpy reference swimmer (about 100x slower)")
        return ReferenceSwimmer(params, step, substeps)
    return CompiledSwimmer(params, kernel, step, substeps)
