"""Sweeps: one scenario run at many points of a parameter space, each point its own co-simulation.

``orchestrate sweep`` varies start values and parameters over a grid, uniform random samples or a
Latin hypercube, keeps the points that satisfy the constraints, and runs them on the
:class:`~nacpg_cosim.orchestration.engine.Engine`. A task is a batch of points; each worker loads the FMUs
once (:func:`~nacpg_cosim.orchestration.engine.worker_cache`) and resets them between points
(:meth:`Execution.reset <nacpg_cosim.orchestration.execution.Execution.reset>` with the point's values as
start values). Rows are appended to ``sweep.csv`` as batches complete and sorted by point index
at the end; ``sweep.json`` holds the sweep's definition, so that a rerun into the same folder
runs only the points not done yet.

The points depend only on the definition (ranges, method, count, seed, constraints) and each
point's row only on its values: the table is the same whatever the number of workers and
whichever worker ran which point, but for the wall-time column.

The modules, in the order a sweep goes through them:

| Module | What it holds |
|--------|---------------|
| ``options`` | what the command line says: ``--vary`` (:class:`Vary`), ``--constraint`` |
| ``space`` | checked against the system: the axes, the constraints, the points drawn |
| ``table`` | ``sweep.csv``'s columns and rows, appended whole and read back |
| ``workers`` | what runs on the workers: a batch of points on a cached, reset execution |
| ``run`` | the sweep: defined, run into its folder, its figures and Pareto front |

The Python API is the five names below (see orchestration/README.md).
"""

from nacpg_cosim.orchestration.sweep.options import parse_constraint, parse_vary
from nacpg_cosim.orchestration.sweep.run import define_sweep, run_sweep, write_figures

__all__ = ["define_sweep", "parse_constraint", "parse_vary", "run_sweep", "write_figures"]
