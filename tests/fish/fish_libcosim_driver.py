"""Run RoboticFish.fmu under libcosimpy's C++ master and save its outputs (a helper, not a test).

libcosim is a non-Python host: it loads the pythonfmu binary, which needs libpython preloaded,
so tests start this script in a child process with LD_PRELOAD set. Usage:
``python fish_libcosim_driver.py FMU OUT.npy STEPS`` with the commands of
:func:`commands` (the paper's initial gait at 1 Hz) set before every 10 ms step.
"""

import math
import sys

import numpy as np
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from nacpg_cosim.orchestration.pythonfmu_exit import end_process

OUTPUTS = ("x", "y", "psi", "vx", "vy", "r", "u", "v", "theta_1", "theta_2", "theta_3", "theta_4",
           "tau_1", "tau_2", "tau_3", "tau_4", "power", "energy")
STEP = 0.01


def commands(t: float) -> list[float]:
    """The paper's initial gait: A [10, 15, 20, 25] deg, dphi [30, 15, 15] deg, 1 Hz."""
    amplitudes = [math.radians(a) for a in (10, 15, 20, 25)]
    phases = [math.radians(p) for p in (0, 30, 45, 60)]
    return [a * math.sin(2 * math.pi * t - p) for a, p in zip(amplitudes, phases)]


def main(fmu: str, out: str, steps: int) -> None:
    execution = CosimExecution.from_step_size(step_size=int(STEP * 1e9))
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="fish"))
    references = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    execution.add_manipulator(manipulator)
    execution.add_observer(observer)
    inputs = [references[f"theta_cmd_{k}"] for k in range(1, 5)]
    outputs = [references[name] for name in OUTPUTS]
    rows = []
    for n in range(steps):
        manipulator.slave_real_values(index, inputs, commands(n * STEP))
        execution.step()
        rows.append(observer.last_real_values(index, outputs))
    np.save(out, np.array(rows))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], int(sys.argv[3]))
    end_process(0)  # as orchestrate ends: pythonfmu 0.7.0 can abort the interpreter's teardown
