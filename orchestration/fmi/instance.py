"""A running co-simulation slave, FMI 2.0 or 3.0: :class:`FmuInstance`, and the calls it makes.

An FMI 3.0 FMU runs as an FMI 2.0 one does: instantiated without event mode, early return or
intermediate update, which every co-simulation FMU must accept; what needs more (clocks) is
refused when the model description is read. A port reads or writes whole arrays, row-major, and
FMI 3's get and set are told the number of values as well as the number of value references.
Every FMI status above Warning becomes
:class:`~nacpg_cosim.orchestration.errors.FmuCallError`.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime, fmi2Terminated
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3InstanceEnvironment, fmi3IntermediateUpdateCallback

from nacpg_cosim.orchestration.errors import CosimError, FmiStatus, FmuCallError
from nacpg_cosim.orchestration.fmi.interface import (
    FMI2,
    FMI2_PLATFORM,
    FMI3,
    INTERFACES,
    LIBRARY_EXTENSION,
    FmiInterface,
)
from nacpg_cosim.orchestration.fmi.logs import FMI3_LOG_MESSAGE, InstanceLog, logging_callbacks, register, unregister
from nacpg_cosim.orchestration.fmi.ports import (
    SIGNAL_TYPES,
    VALUE_DTYPES,
    BinaryPort,
    Port,
    PortCall,
    StringPort,
    value_count,
)

if TYPE_CHECKING:
    from nacpg_cosim.orchestration.fmi.description import FmuModel, Variable

HotCalls = tuple[Callable[[float, float], None], Callable[[str], PortCall]]
"""doStep(time, step size), and what makes the get or set function (named) of a port; a status
above Warning raises FmuCallError."""
_NO_INTERMEDIATE_UPDATE = fmi3IntermediateUpdateCallback()
"""A NULL intermediateUpdate: the FMU must not call it."""


def _never(error: FMICallException) -> bool:
    return False


@contextlib.contextmanager
def fmu_call_errors(tolerated: Callable[[FMICallException], bool] = _never) -> Iterator[None]:
    """The one place where fmpy's FMICallException becomes FmuCallError: the function and the
    status it returned (the master adds the component, the time and the log). A failure that
    ``tolerated`` takes for none passes silently (a discarded step that ends the simulation)."""
    try:
        yield
    except FMICallException as error:
        if not tolerated(error):
            raise FmuCallError(error.function, error.status) from error


def _step_flags(interface: FmiInterface) -> tuple[tuple, ctypes.c_bool | None]:
    """doStep's arguments after the step size, and the flag an FMI 3 FMU sets to ask the master
    to end the simulation (None for FMI 2).

    Both say noSetFMUStatePriorToCurrentPoint; FMI 3 adds eventHandlingNeeded,
    terminateSimulation, earlyReturn and lastSuccessfulTime, which it writes.
    """
    if interface is FMI2:
        return (ctypes.c_int(1),), None
    event, terminate, early = fmi3Boolean(), fmi3Boolean(), fmi3Boolean()
    last_successful = fmi3Float64()
    return ((fmi3Boolean(True), ctypes.byref(event), ctypes.byref(terminate), ctypes.byref(early),
             ctypes.byref(last_successful)), terminate)


def _direct_calls(library: ctypes.CDLL, component: int, interface: FmiInterface,
                  step_flags: tuple, ended: Callable[[float, float], bool]) -> HotCalls:
    """The hot loop's calls, straight into the library with ready ctypes arguments.

    ``library[name]`` is a fresh function object without argtypes, so ctypes converts nothing:
    0.4 us a call here, against 0.9 us through the function fmpy declares and 2.4 us through its
    wrapper. Each is one Python frame around the C call: it runs every step.
    """
    do_step_c = library[interface.do_step]
    handle, double = ctypes.c_void_p(component), ctypes.c_double
    warning, discard = int(FmiStatus.Warning), int(FmiStatus.Discard)  # plain ints: compared every call

    def do_step(time: float, size: float) -> None:
        status = do_step_c(handle, double(time), double(size), *step_flags)
        if status > warning and not (status == discard and ended(time, size)):
            raise FmuCallError(interface.do_step, status)

    def port_call(function: str) -> PortCall:
        function_c = library[function]

        def call(port: Port) -> None:
            if port.size:
                status = function_c(handle, *port.arguments)
                if status > warning:
                    raise FmuCallError(function, status)
        return call

    return do_step, port_call


def _traced_calls(fmu: FMU2Slave | FMU3Slave, component: int, interface: FmiInterface,
                  step_flags: tuple, ended: Callable[[float, float], bool]) -> HotCalls:
    """The same through fmpy's wrappers, which trace every call (``--fmi-logging``)."""

    def checked(function: str, *args) -> None:
        def ending_the_simulation(error: FMICallException) -> bool:
            return function == interface.do_step and error.status == FmiStatus.Discard and ended(*args[1:3])

        with fmu_call_errors(ending_the_simulation):
            getattr(fmu, function)(*args)

    def port_call(function: str) -> PortCall:
        return lambda port: port.size and checked(function, component, *port.traced_arguments)

    return (lambda time, size: checked(interface.do_step, component, time, size, *step_flags),
            port_call)


class FmuInstance:
    """One instantiated co-simulation slave (FMI 2.0 or 3.0), with logging on.

    An FMU may end the simulation, FMI 3 from doStep (terminateSimulation), FMI 2 by discarding
    a step and saying fmi2Terminated: that is no error; the instance appends ``(its name, the
    time it reached)`` to ``end_requests`` (a list the master shares between its instances, to
    look at after each step) and carries on.
    """

    def __init__(self, model: FmuModel, instance_name: str,
                 fmi_call_logger: Callable[[str], None] | None = None,
                 end_requests: list[tuple[str, float]] | None = None) -> None:
        self.model = model
        self.name = instance_name
        self.interface = INTERFACES[model.fmi_version]
        self.end_requests = [] if end_requests is None else end_requests
        self.log = InstanceLog(instance_name)
        """The FMU's log messages: to Python logging, the last few kept for error reports."""
        self._start_time, self._stop_time = 0.0, None
        instantiate = self._instantiate_fmi3 if self.interface is FMI3 else self._instantiate_fmi2
        try:
            instantiate(fmi_call_logger)
        except Exception as error:  # fmpy raises a plain Exception when instantiation fails
            function = "fmi3InstantiateCoSimulation" if self.interface is FMI3 else "fmi2Instantiate"
            raise FmuCallError(function, FmiStatus.Error, instance_name,
                               log=[*self.log.recent(), str(error)]) from error
        self._component = self._fmu.component
        self._freed = False
        step_flags, terminate = _step_flags(self.interface)
        self.traced = fmi_call_logger is not None
        """Whether every FMI call goes through fmpy's wrappers, which trace it."""
        self.do_step, self._port_call = (
            _traced_calls(self._fmu, self._component, self.interface, step_flags, self.ended_by_discard)
            if self.traced
            else _direct_calls(self._fmu.dll, self._component, self.interface, step_flags, self.ended_by_discard))
        self.read = self._port_call(self.interface.get_real)
        self.write = self._port_call(self.interface.set_real)
        self._typed_calls: dict[str, tuple[PortCall, PortCall]] = {}
        self._scalar_ports: dict[int, Port] = {}
        if terminate is not None:
            self.do_step = self._reporting_end_requests(self.do_step, terminate)

    def _instantiate_fmi2(self, fmi_call_logger: Callable[[str], None] | None) -> None:
        library = self.model.unzip_dir / "binaries" / FMI2_PLATFORM / (self.model.model_identifier + LIBRARY_EXTENSION)
        self._fmu = FMU2Slave(guid=self.model.guid, unzipDirectory=str(self.model.unzip_dir),
                              modelIdentifier=self.model.model_identifier, instanceName=self.name,
                              fmiCallLogger=fmi_call_logger, libraryPath=str(library))
        self._callbacks = logging_callbacks(self.log)
        self._environment = self._callbacks.componentEnvironment
        self._fmu.instantiate(callbacks=self._callbacks, loggingOn=True)

    def _instantiate_fmi3(self, fmi_call_logger: Callable[[str], None] | None) -> None:
        """fmi3InstantiateCoSimulation without event mode, early return or intermediate
        update, with the log routed by instanceEnvironment (fmpy's instantiate passes none)."""
        fmu = FMU3Slave(guid=self.model.guid, unzipDirectory=str(self.model.unzip_dir),
                        modelIdentifier=self.model.model_identifier, instanceName=self.name,
                        fmiCallLogger=fmi_call_logger)
        self._fmu = fmu
        self._environment = register(self.log)
        resources = os.path.join(fmu.unzipDirectory, "resources") + os.path.sep
        fmu.component = fmu.fmi3InstantiateCoSimulation(
            self.name.encode(), self.model.guid.encode(), resources.encode(), fmi3Boolean(False),
            fmi3Boolean(True), fmi3Boolean(False), fmi3Boolean(False), None, 0,
            fmi3InstanceEnvironment(self._environment), FMI3_LOG_MESSAGE, _NO_INTERMEDIATE_UPDATE)
        if not fmu.component:
            raise RuntimeError("fmi3InstantiateCoSimulation returned NULL")

    def ended_by_discard(self, time: float, size: float) -> bool:
        """After a discarded FMI 2 doStep: whether the FMU asks to end the simulation
        (fmi2Terminated), as fmpy and fmusim ask; if so its request joins ``end_requests``, at
        fmi2LastSuccessfulTime. An FMU that cannot say is taken as failed, and so is one whose
        last log message is an error: pythonfmu says fmi2Terminated after every discarded step,
        also the steps its slaves refuse (they log why at fmi2Error)."""
        if self.interface is not FMI2 or self.log.last_status >= FmiStatus.Error:
            return False
        try:
            if not self._fmu.getBooleanStatus(fmi2Terminated):
                return False
            reached = self._fmu.getRealStatus(fmi2LastSuccessfulTime)
        except FMICallException:
            return False
        end = time + size
        self.request_end(end if abs(reached - end) <= 1e-9 * max(1.0, abs(end)) else reached)
        return True

    def request_end(self, time: float) -> None:
        """The FMU asked to end the simulation at ``time``: say so in ``end_requests``."""
        self.end_requests.append((self.name, time))

    def _reporting_end_requests(self, do_step: Callable[[float, float], None],
                                terminate: ctypes.c_bool) -> Callable[[float, float], None]:
        def do_step_reporting(time: float, size: float) -> None:
            do_step(time, size)
            if terminate.value:
                self.request_end(time + size)
        return do_step_reporting

    def hot_functions(self) -> tuple[int, int, int, int]:
        """The instance's handle and the addresses of its library's doStep, get and set
        Real/Float64 functions, for a loop in C that calls them itself
        (:mod:`nacpg_cosim.orchestration.stepper`)."""
        self._require_live()
        library, interface = self._fmu.dll, self.interface
        return (self._component, *(ctypes.cast(library[name], ctypes.c_void_p).value
                                   for name in (interface.do_step, interface.get_real, interface.set_real)))

    def port(self, value_references: Sequence[int], values: np.ndarray | None = None,
             variable_type: str | None = None, sizes: Sequence[int] | None = None) -> Port:
        """A :class:`Port` for this instance's FMI version: of Real/Float64 variables over
        ``values``, or of another ``variable_type`` over a new buffer (a :class:`StringPort`
        for String); ``sizes`` gives each variable's element count (arrays)."""
        if variable_type is None or variable_type in SIGNAL_TYPES:
            return Port(value_references, values, self.interface, sizes=sizes)
        accessor = self.interface.accessor(variable_type)
        if accessor == "String":
            return StringPort(value_references, self.interface, sizes)
        if accessor == "Binary":
            return BinaryPort(value_references, self.interface, sizes)
        dtype = VALUE_DTYPES[(self.interface.version, accessor)]
        return Port(value_references, np.zeros(value_count(value_references, sizes), dtype), self.interface,
                    accessor, sizes)

    def _calls(self, accessor: str) -> tuple[PortCall, PortCall]:
        calls = self._typed_calls.get(accessor)
        if calls is None:
            prefix = self.interface.prefix
            calls = self._typed_calls[accessor] = (self._port_call(f"{prefix}Get{accessor}"),
                                                   self._port_call(f"{prefix}Set{accessor}"))
        return calls

    def read_port(self, port: Port) -> None:
        """Read a port of any type (:attr:`read` is the Real one's, for the hot loop)."""
        self._require_live()
        self._calls(port.accessor)[0](port)
        if isinstance(port, StringPort):
            port.decode()

    def write_port(self, port: Port) -> None:
        """Write a port of any type."""
        self._require_live()
        if isinstance(port, StringPort):
            port.encode()
        self._calls(port.accessor)[1](port)

    def recent_log(self, count: int = 3) -> list[str]:
        """The FMU's last ``count`` log messages, most recent last."""
        return self.log.recent(count)

    def _require_live(self) -> None:
        """Raise CosimError once the instance is freed: its library may be unloaded, and a call
        into it would crash the process."""
        if self._freed:
            raise CosimError(f"component '{self.name}': its FMU instance is freed")

    def _call(self, method: Callable, *args, **kwargs):
        self._require_live()
        with fmu_call_errors():
            return method(*args, **kwargs)

    def setup_experiment(self, start_time: float, stop_time: float | None = None) -> None:
        """fmi2SetupExperiment; FMI 3 takes the times in fmi3EnterInitializationMode."""
        if self.interface is FMI3:
            self._start_time, self._stop_time = start_time, stop_time
            return
        self._call(self._fmu.setupExperiment, startTime=start_time, stopTime=stop_time)

    def enter_initialization_mode(self) -> None:
        if self.interface is FMI3:
            self._call(self._fmu.enterInitializationMode, startTime=self._start_time,
                       stopTime=self._stop_time)
            return
        self._call(self._fmu.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        self._call(self._fmu.exitInitializationMode)

    def set_value(self, variable: Variable, value: float | int | bool | str | tuple) -> None:
        """Set one variable of any type (start values and events; not the hot loop); an array
        from a tuple of all its values, row-major.

        A value the FMU refuses raises FmuCallError, whether it says so by its status or only
        by logging at Error during the call (as the project's slaves do: pythonfmu makes
        raising unsafe, so they log, keep their state and discard the next step).
        """
        errors = self.log.errors
        accessor = self.interface.accessor(variable.type)
        if accessor in SIGNAL_TYPES and not variable.shape:
            port = self._scalar_port(variable.value_reference)
            port.values[0] = value
            self.write(port)
        else:
            convert = {"Real": float, "Integer": int, "Boolean": bool, "String": str,
                       "Binary": bytes}[variable.kind]
            values = [convert(v) for v in value] if variable.shape else [convert(value)]
            self._call(getattr(self._fmu, f"set{accessor}"), [variable.value_reference], values)
        if self.log.errors > errors:
            raise FmuCallError(f"{self.interface.prefix}Set{accessor}", FmiStatus.Error, self.name,
                               log=self.log.recent(self.log.errors - errors))

    def _scalar_port(self, value_reference: int) -> Port:
        """A port of one Real/Float64 variable, made once: a start value or an event's set
        through it takes 1.3 us, against 5.3 us through fmpy's setReal, which converts its
        lists at each call (a sweep's every point sets its start values again)."""
        self._require_live()
        port = self._scalar_ports.get(value_reference)
        if port is None:
            port = self._scalar_ports[value_reference] = self.port([value_reference], np.zeros(1))
        return port

    def get_value(self, variable: Variable) -> float | int | bool | str | bytes | list:
        """The value of one variable; an array's as a list of all its values, row-major."""
        accessor = self.interface.accessor(variable.type)
        getter = getattr(self._fmu, f"get{accessor}")
        if variable.shape:
            return self._call(getter, [variable.value_reference], variable.size)
        return self._call(getter, [variable.value_reference])[0]

    do_step: Callable[[float, float], None]
    """doStep(time, step size); a status above Warning raises FmuCallError."""
    read: PortCall
    """fmi2GetReal / fmi3GetFloat64 into ``port.values``."""
    write: PortCall
    """fmi2SetReal / fmi3SetFloat64 from ``port.values``."""

    def reset(self) -> None:
        """Reset: back to the state just after instantiation."""
        self._call(self._fmu.reset)

    def terminate(self) -> None:
        self._call(self._fmu.terminate)

    def free(self) -> None:
        """Free the instance and unload the library; safe to call twice."""
        if not self._freed:
            self._freed = True
            self._fmu.freeInstance()
            unregister(self._environment)
