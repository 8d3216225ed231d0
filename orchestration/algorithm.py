"""The fixed-step master algorithm: Jacobi or Gauss-Seidel, with per-FMU decimation.

Call order, as libcosim's ``algorithm``: construct, :meth:`FixedStepAlgorithm.initialize` (while
the FMUs are in initialization mode), then :meth:`FixedStepAlgorithm.do_step` once per master
step, numbered from 0.

What the algorithm needs of an instance is the :class:`Slave` protocol: an FMU instance is one,
and the unit tests (tests/orchestration/test_algorithm_unit.py) step fake ones, without FMUs.

Every Real (FMI 2) or Float64 (FMI 3) value the master reads (connected outputs and recorded
variables) lives in one array, :attr:`FixedStepAlgorithm.signals`: each FMU's fmi2GetReal or
fmi3GetFloat64 writes straight into its slice, connections gather from it and observers copy
from it. FMUs of either version connect to each other through it.

Values of the other types (integers, Booleans, strings, Float32) live in :class:`~nacpg_cosim.orchestration.fmi.Port`
buffers of their own type, one per FMU and type (:attr:`FixedStepAlgorithm.typed`), read when the
FMU publishes and copied into the inputs they drive: only FMUs that have such recorded or connected
variables pay for them.

An FMI 3.0 array takes as many consecutive places as it has elements, row-major, in the signals
or its port; a connection copies every element of a whole array, or one element into a scalar.

* **Jacobi** (default): the FMUs due at a step all get their inputs from the signals as they
  were before the step, then all step, then all outputs are read.
* **Gauss-Seidel**: in the given order, each FMU gets its inputs, steps and publishes its
  outputs before the next one, so later FMUs see this step's outputs of earlier ones.

An FMU with decimation ``k`` steps at master steps 0, k, 2k, ... with a step of ``k * h``. Its
outputs are published when the master reaches the end of that step (after master step
``n + k - 1``), as libcosim does, and hold until the next publication.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from nacpg_cosim.orchestration.errors import FmuCallError
from nacpg_cosim.orchestration.fmi import Port, Variable
from nacpg_cosim.orchestration.scenario_file import ALGORITHMS
from nacpg_cosim.orchestration.system import Connection

FEED, STEP, READ = 0, 1, 2
"""The kinds of call in :meth:`FixedStepAlgorithm.operations`: write a slot's connected inputs,
step it, read its outputs."""


@dataclass
class Slot:
    """One FMU as the algorithm sees it."""

    name: str
    instance: Slave
    decimation: int
    inputs: Port
    """Connected inputs, written before each of this FMU's steps."""
    sources: np.ndarray
    """For each value of the connected inputs (an array's every element), the index of its
    source in the signals."""
    outputs: Port
    """This FMU's slice of the signals."""
    step_size: float = 0.0
    """Its communication step: decimation x the master step."""
    typed_outputs: list[Port] = field(default_factory=list)
    """Its recorded or connected variables of other types, a port per type."""
    typed_inputs: list[tuple[Port, list[tuple[Port, int]]]] = field(default_factory=list)
    """Its inputs driven by connections that are not float64 to float64 (their sources are of
    other types: the lossless ones are), a port per type, with the (port, position) of each
    of its values' source."""

    def publish_typed(self) -> None:
        for port in self.typed_outputs:
            self.instance.read_port(port)

    def feed_typed(self) -> None:
        for port, sources in self.typed_inputs:
            for position, (source, index) in enumerate(sources):
                port.values[position] = source.values[index]
            self.instance.write_port(port)


class Slave(Protocol):
    """What the algorithm needs of an instance: ports over its variables, reading and writing
    them, stepping it and its recent log (for errors). :class:`~nacpg_cosim.orchestration.fmi.FmuInstance`
    is one; the algorithm's unit tests use a pure Python one."""

    def port(self, value_references: Sequence[int], values: np.ndarray | None = None,
             variable_type: str | None = None, sizes: Sequence[int] | None = None) -> Port:
        """A port over float64 ``values`` (a view into the signals), or over a buffer of its own
        of ``variable_type``."""

    def read(self, port: Port) -> None:
        """Read a float64 port's values from the slave."""

    def write(self, port: Port) -> None:
        """Write a float64 port's values into the slave."""

    def read_port(self, port: Port) -> None:
        """Read a port of any type."""

    def write_port(self, port: Port) -> None:
        """Write a port of any type."""

    def do_step(self, time: float, step_size: float) -> None:
        """Step from ``time`` by ``step_size``; raises FmuCallError if the slave fails."""

    def recent_log(self, count: int = 3) -> list[str]:
        """The last log messages, most recent last."""


class FixedStepAlgorithm:
    def __init__(self, instances: dict[str, Slave], decimations: dict[str, int],
                 read: Sequence[tuple[str, Variable]], connections: Sequence[Connection],
                 step_size: float, time: Callable[[int], float], algorithm: str = "jacobi",
                 order: Sequence[str] | None = None) -> None:
        """
        :param instances: the slaves by component name.
        :param decimations: each component's decimation (it steps every that many master steps).
        :param read: the (component, variable) pairs read after each step (recorded).
        :param connections: the outputs that drive inputs.
        :param step_size: the master step [s].
        :param time: the time of a master step (the system's :meth:`~nacpg_cosim.orchestration.system.System.time`).
        :param algorithm: how the slaves are coupled, one of
            :data:`~nacpg_cosim.orchestration.scenario_file.ALGORITHMS` (the scenario's ``algorithm``).
        :param order: the components in stepping order (default: as ``instances`` lists them).
        """
        if algorithm not in ALGORITHMS:
            raise ValueError(f"unknown algorithm {algorithm!r}; known: {ALGORITHMS}")
        self.step_size = step_size
        self.time = time
        """The time of a master step (:meth:`~nacpg_cosim.orchestration.system.System.time`)."""
        self.algorithm = algorithm
        """Jacobi or Gauss-Seidel: what the scenario's ``algorithm`` names."""
        order = list(order or instances)
        needed = _needed(order, read, connections)
        self.index: dict[tuple[str, str], int] = _signal_index(order, needed)
        """Where each float64 signal is in :attr:`signals` (an array's first element)."""
        self.signals = np.zeros(sum(v.size for variables in needed.values() for v in variables
                                    if v.is_signal))
        self.typed: dict[tuple[str, str], tuple[Port, int]] = {}
        """Every other recorded or connected variable: its port and its position there (an
        array's first element)."""
        fast = [c for c in connections if c.source_variable.is_signal and c.target_variable.is_signal]
        self.slots: list[Slot] = [self._slot(component, instances[component], decimations[component],
                                             needed[component], [c for c in fast if c.target == component])
                                  for component in order]
        for slot in self.slots:
            self._connect_typed_inputs(slot, [c for c in connections if c.target == slot.name and c not in fast])
        self._due = self._plan_cycle()
        """Per phase of the cycle: the slots that step, those of them with connected inputs, and
        those whose step ends, in order; then what :meth:`_typed_due` says."""

    def _slot(self, component: str, instance: Slave, decimation: int, needed: list[Variable],
              incoming: list[Connection]) -> Slot:
        """One component's slot: its float64 connected inputs, its slice of the signals and
        a port per type of its other needed variables (listed in :attr:`typed`)."""
        variables = [v for v in needed if v.is_signal]
        first = self.index[(component, variables[0].name)] if variables else 0
        size = sum(v.size for v in variables)
        slot = Slot(
            name=component,
            instance=instance,
            decimation=decimation,
            inputs=instance.port([c.target_variable.value_reference for c in incoming],
                                 np.zeros(sum(c.target_variable.size for c in incoming)),
                                 sizes=[c.target_variable.size for c in incoming]),
            sources=np.array([self.index[(c.source, c.source_variable.name)] + position
                              for c in incoming for position in c.source_positions()], dtype=np.intp),
            outputs=instance.port([v.value_reference for v in variables], self.signals[first:first + size],
                                  sizes=[v.size for v in variables]),
            step_size=decimation * self.step_size,
        )
        for variable_type, group in _by_type(v for v in needed if not v.is_signal):
            port = instance.port([v.value_reference for v in group], variable_type=variable_type,
                                 sizes=[v.size for v in group])
            slot.typed_outputs.append(port)
            position = 0
            for variable in group:
                self.typed[(component, variable.name)] = (port, position)
                position += variable.size
        return slot

    def _connect_typed_inputs(self, slot: Slot, incoming: list[Connection]) -> None:
        """A port per type of ``slot``'s inputs driven by connections other than float64 to
        float64, with the (port, position) of each of its values' source."""
        for variable_type, group in _by_type(c.target_variable for c in incoming):
            sizes = [v.size for v in group]
            port = slot.instance.port([v.value_reference for v in group], np.zeros(sum(sizes)),
                                      variable_type, sizes)
            sources = [(source_port, first + position)
                       for v in group for c in incoming if c.target_variable == v
                       for source_port, first in [self.typed[(c.source, c.source_variable.name)]]
                       for position in c.source_positions()]
            slot.typed_inputs.append((port, sources))

    def _plan_cycle(self) -> list[tuple[list[Slot], list[Slot], list[Slot], tuple | None]]:
        """What each phase of the decimation cycle (the lcm of the decimations) does."""
        cycle = math.lcm(*(slot.decimation for slot in self.slots)) if self.slots else 1
        return [([s for s in self.slots if phase % s.decimation == 0],
                 [s for s in self.slots if phase % s.decimation == 0 and s.inputs.size],
                 [s for s in self.slots if (phase + 1) % s.decimation == 0],
                 self._typed_due(phase))
                for phase in range(cycle)]

    @property
    def cycle(self) -> int:
        """How many master steps the decimation cycle has (the lcm of the decimations)."""
        return len(self._due)

    def _typed_due(self, phase: int) -> tuple[list[Slot], list[Slot]] | None:
        """Of the slots due at ``phase``, those that step with inputs of other types than float64
        and those that publish outputs of other types; None if there are none (the hot loop of a
        float64 system checks nothing else)."""
        fed = [s for s in self.slots if phase % s.decimation == 0 and s.typed_inputs]
        published = [s for s in self.slots if (phase + 1) % s.decimation == 0 and s.typed_outputs]
        return (fed, published) if fed or published else None

    def located(self, error: FmuCallError, slot: Slot, step: int) -> FmuCallError:
        """``error`` naming ``slot``'s component, the time of master step ``step`` and its log."""
        return error.located(slot.name, self.time(step), slot.instance.recent_log())

    def _feed(self, slot: Slot) -> None:
        if slot.inputs.size:
            self.signals.take(slot.sources, out=slot.inputs.values)
            slot.instance.write(slot.inputs)

    def read_outputs(self) -> None:
        """Read every FMU's outputs into the signals and the typed ports."""
        for slot in self.slots:
            slot.instance.read(slot.outputs)
            slot.publish_typed()

    def initialize(self) -> None:
        """In initialization mode: settle connected inputs on the outputs' initial values.

        One pass per FMU propagates initial values along any chain of direct connections.
        """
        for _ in self.slots:
            for slot in self.slots:
                try:
                    slot.instance.read(slot.outputs)
                    slot.publish_typed()
                    self._feed(slot)
                    slot.feed_typed()
                except FmuCallError as error:
                    raise self.located(error, slot, 0) from error

    def do_step(self, step: int) -> None:
        """Advance every FMU due at master step ``step`` from ``time(step)``."""
        stepping, fed, publishing, typed = self._due[step % len(self._due)]
        time = self.time(step)
        slot = None
        try:
            if self.algorithm == "jacobi":
                for slot in fed:
                    self._feed(slot)
                if typed:
                    for slot in typed[0]:
                        slot.feed_typed()
                for slot in stepping:
                    slot.instance.do_step(time, slot.step_size)
                for slot in publishing:
                    slot.instance.read(slot.outputs)
                if typed:
                    for slot in typed[1]:
                        slot.publish_typed()
            else:
                for slot in self.slots:
                    if slot in stepping:
                        self._feed(slot)
                        slot.feed_typed()
                        slot.instance.do_step(time, slot.step_size)
                    if slot in publishing:
                        slot.instance.read(slot.outputs)
                        slot.publish_typed()
        except FmuCallError as error:
            raise self.located(error, slot, step) from error

    def operations(self, phase: int) -> list[tuple[int, Slot]]:
        """The float64 calls of a phase of the cycle in the order :meth:`do_step` makes them:
        (FEED, slot) writes its connected inputs, (STEP, slot) steps it, (READ, slot) reads its
        outputs; a feed or read of no variable is left out, as an instance makes no such call.
        The calls of the ports of other types are not among them."""
        stepping, fed, publishing, _ = self._due[phase]
        read = [slot for slot in publishing if slot.outputs.size]
        if self.algorithm == "jacobi":
            return [(FEED, s) for s in fed] + [(STEP, s) for s in stepping] + [(READ, s) for s in read]
        calls = []
        for slot in self.slots:
            if slot in fed:
                calls.append((FEED, slot))
            if slot in stepping:
                calls.append((STEP, slot))
            if slot in read:
                calls.append((READ, slot))
        return calls

    def finish_step(self, step: int, first: int) -> None:
        """Make the float64 calls of master step ``step`` from the ``first`` of its
        :meth:`operations` on: the rest of a step that the loop in C left (an FMU discarded it
        to end the simulation)."""
        time, slot = self.time(step), None
        try:
            for kind, slot in self.operations(step % self.cycle)[first:]:
                if kind == FEED:
                    self._feed(slot)
                elif kind == STEP:
                    slot.instance.do_step(time, slot.step_size)
                else:
                    slot.instance.read(slot.outputs)
        except FmuCallError as error:
            raise self.located(error, slot, step) from error


def _needed(order: Sequence[str], read: Sequence[tuple[str, Variable]],
            connections: Sequence[Connection]) -> dict[str, list[Variable]]:
    """Each component's variables the master reads: recorded, or the source of a connection."""
    needed: dict[str, list[Variable]] = {name: [] for name in order}
    for component, variable in list(read) + [(c.source, c.source_variable) for c in connections]:
        if variable not in needed[component]:
            needed[component].append(variable)
    return needed


def _signal_index(order: Sequence[str], needed: dict[str, list[Variable]]) -> dict[tuple[str, str], int]:
    """Where each float64 variable's values start in the signals: component by component in
    ``order``, an array taking as many places as it has elements."""
    index, count = {}, 0
    for component in order:
        for variable in needed[component]:
            if variable.is_signal:
                index[(component, variable.name)] = count
                count += variable.size
    return index


def _by_type(variables) -> list[tuple[str, list[Variable]]]:
    """``variables`` grouped by type, in order of first appearance."""
    groups: dict[str, list[Variable]] = {}
    for variable in variables:
        groups.setdefault(variable.type, []).append(variable)
    return list(groups.items())
