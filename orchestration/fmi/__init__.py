"""FMI 2.0 and 3.0 co-simulation FMUs through fmpy: the only package of the master that imports fmpy.

| module | what it holds |
|---|---|
| ``description`` | :class:`FmuModel` (an FMU read and extracted once) and its :class:`Variable` list |
| ``bundling`` | the Python modules pythonfmu FMUs bring into the one interpreter, and their clashes |
| ``logs`` | each instance's FMU log routed to Python logging (:func:`instance_logger`), the last few kept |
| ``ports`` | :class:`Port`, :class:`StringPort`, :class:`BinaryPort`: variables read or set in one call |
| ``interface`` | :class:`FmiInterface`: what differs between FMI 2.0 and 3.0 (names, arguments, platform) |
| ``instance`` | :class:`FmuInstance`, one running slave, and its calls (the hot loop's go straight to C) |

Every FMI status above Warning becomes :class:`~nacpg_cosim.orchestration.errors.FmuCallError`,
through one funnel (:func:`~nacpg_cosim.orchestration.fmi.instance.fmu_call_errors`). FMI's
camelCase stays inside this package.

Of the rest of the installed package, only the native builder imports fmpy, in its
``fmi_include_dir``, to find the FMI headers fmpy ships (nothing of fmpy runs there). Outside
the installed package, ``benchmarks/bench_fish.py`` and ``benchmarks/bench_nacpg.py`` drive
fmpy's FMU2Slave directly on purpose (they time the FMUs through raw fmpy, without the master),
and the tests use fmpy as an independent host; ``docs/tables.py`` reads the model descriptions through
:class:`FmuModel`. ``tests/orchestration/test_orch_fmi.py`` checks the installed code's imports.
"""

from nacpg_cosim.orchestration.fmi.bundling import PYTHONFMU_MARKER, bundled_conflict
from nacpg_cosim.orchestration.fmi.description import FLOAT32_MAX, INTEGER_RANGES, FmuModel, Variable, leaves_folder
from nacpg_cosim.orchestration.fmi.instance import FmuInstance
from nacpg_cosim.orchestration.fmi.interface import FMI2, FMI3, FmiInterface
from nacpg_cosim.orchestration.fmi.logs import instance_logger, logging_callbacks
from nacpg_cosim.orchestration.fmi.ports import HEX_PREFIX, BinaryPort, Port, StringPort, hex_text

__all__ = [
    "FLOAT32_MAX", "FMI2", "FMI3", "HEX_PREFIX", "INTEGER_RANGES", "PYTHONFMU_MARKER", "BinaryPort", "FmiInterface",
    "FmuInstance", "FmuModel", "Port", "StringPort", "Variable", "bundled_conflict", "hex_text", "instance_logger",
    "leaves_folder", "logging_callbacks",
]
