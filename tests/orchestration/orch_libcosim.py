"""Run a resolved system with libcosim's own C++ master (libcosimpy), for cross-master checks.

The same FMUs, start values, connections and events, stepped by libcosim's fixed-step
algorithm (Jacobi); events go through an override manipulator at the same step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from libcosimpy import CosimConstants
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from nacpg_cosim.orchestration.system import System

NANOSECONDS = 1_000_000_000


def run_with_libcosim(system: System) -> dict[str, np.ndarray]:
    """The system's outputs after each step, as libcosim computes them (rows 1..steps)."""
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(round(system.step_size * NANOSECONDS))
    index = {}
    for name, spec in system.components.items():
        index[name] = execution.add_local_slave(CosimLocalSlave(str(spec.model.path), name))
        for assignment in spec.start:
            assert execution.real_initial_value(index[name], assignment.variable.value_reference,
                                                float(assignment.value))
    for c in system.connections:
        status = execution.connect_real_variables(index[c.source], c.source_variable.value_reference,
                                                  index[c.target], c.target_variable.value_reference)
        assert status == CosimConstants.success
    return _record(execution, index, system)


def run_ssp_with_libcosim(package: Path, system: System) -> dict[str, np.ndarray]:
    """The same, loading the SSP package exported from ``system`` (no events: SSP has none)."""
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(package))
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    return _record(execution, index, system)


def _record(execution: CosimExecution, index: dict[str, int],
            system: System) -> dict[str, np.ndarray]:
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)
    events = {event.step: event.assignments for event in system.events}
    rows = []
    for step in range(system.steps):
        for a in events.get(step, ()):
            assert manipulator.slave_real_values(index[a.component], [a.variable.value_reference],
                                                 [float(a.value)])
        assert execution.step(1)
        rows.append([observer.last_real_values(index[c], [v.value_reference])[0]
                     for c, v in system.outputs])
    table = np.array(rows)
    return {f"{c}.{v.name}": table[:, i] for i, (c, v) in enumerate(system.outputs)}
