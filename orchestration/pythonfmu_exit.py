"""Ending a process that has loaded pythonfmu FMUs, whose exit can otherwise crash.

The cause is upstream, in the C++ wrapper that pythonfmu 0.7.0 compiles into every FMU
(``pythonfmu-export``): its library keeps a process-wide ``std::shared_ptr<PyState>`` and
releases it from a library destructor (``__attribute__((destructor)) onLibraryUnload``, which
NTNU-IHB/PythonFMU#213 added so that a second instantiation no longer crashes). In a Python host
that destructor runs while the interpreter is being finalized, after objects the wrapper still
refers to have been freed; glibc then aborts the finished process ("corrupted double-linked
list", "free(): corrupted unsorted chunks"; reported with fmpy as NTNU-IHB/PythonFMU#228), and a
run that succeeded exits with status 134. Native FMUs never load that wrapper.

So a process that has instantiated a pythonfmu FMU, through whichever host (fmpy, libcosim), ends
with :func:`os._exit` after flushing its output, its logging and, when it runs under
``coverage run``, its coverage data; any other process exits normally. Such a process is told by
its ``sys.modules``: every pythonfmu slave imports its runtime package, ``pythonfmu`` (or
``pythonfmu3``), into the host's interpreter. Nothing here imports fmpy: the command-line entry
points use this module whether or not they load FMUs.

A command interrupted by Ctrl-C or SIGTERM (status :data:`INTERRUPTED`) ends the same way, once
it has written what it keeps: the interpreter's teardown (numpy, matplotlib, PIL, scipy) takes a
second or more on a busy machine, and an interrupted command answers at once.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable
from typing import NoReturn

RUNTIMES = ("pythonfmu", "pythonfmu3")
"""The packages a pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) slave imports."""
INTERRUPTED = (130, 143)
"""The exit statuses of a command interrupted by SIGINT and by SIGTERM."""


def pythonfmu_loaded() -> bool:
    """Whether this process has instantiated a pythonfmu FMU (or imported its runtime)."""
    return any(runtime in sys.modules for runtime in RUNTIMES)


def end_process(status: int) -> NoReturn:
    """Exit with ``status``: without the interpreter's teardown if a pythonfmu FMU was loaded
    or the status is one of :data:`INTERRUPTED`."""
    if not pythonfmu_loaded() and status not in INTERRUPTED:
        sys.exit(status)
    _save_coverage()
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


def _save_coverage() -> None:
    """Write the data of a running ``coverage run``, which would write it at the exit skipped."""
    coverage = sys.modules.get("coverage")
    current = coverage.Coverage.current() if coverage is not None else None
    if current is not None:
        current.stop()
        current.save()


def console_entry(main: Callable[[], int]) -> NoReturn:
    """Run a command-line ``main`` and end the process with its status (see above)."""
    try:
        status = main()
    except SystemExit as exit_request:  # argparse's errors and --help
        code = exit_request.code
        if isinstance(code, str):
            print(code, file=sys.stderr)
        status = code if isinstance(code, int) else (0 if code is None else 1)
    end_process(status)
