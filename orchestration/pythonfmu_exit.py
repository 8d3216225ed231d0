"""Ending a process that has loaded pythonfmu FMUs, whose exit can otherwise crash.

The cause is upstream, in the C++ wrapper that pythonfmu 0.7.0 compiles into every FMU
(``pythonfmu-export``): its library keeps a process-wide ``std::shared_ptr<PyState>`` and
releases it from a library destructor (``__attribute__((destructor)) onLibraryUnload``, which
NTNU-IHB/PythonFMU#213 added so that a second instantiation no longer crashes). In a Python host
that destructor runs while the interpreter is being finalized, after objects the wrapper still
refers to have been freed; glibc then aborts the finished process ("corrupted double-linked
list", "free(): corrupted unsorted chunks"; reported with fmpy as NTNU-IHB/PythonFMU#228), and a
run that succeeded exits with status 134. Native FMUs never load that wrapper.

So a process that instantiated a pythonfmu FMU (:func:`note_loaded`, called by
:mod:`nacpg_cosim.orchestration.fmu`) ends with :func:`os._exit` after flushing its output, its
logging and, when it runs under ``coverage run``, its coverage data; any other process exits
normally. Nothing here imports fmpy: the command-line entry points use it without loading FMUs.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable
from typing import NoReturn

_loaded = False


def note_loaded() -> None:
    """Record that this process has instantiated a pythonfmu FMU."""
    global _loaded
    _loaded = True


def pythonfmu_loaded() -> bool:
    """Whether this process has instantiated a pythonfmu FMU."""
    return _loaded


def end_process(status: int) -> NoReturn:
    """Exit with ``status``: without the interpreter's teardown if a pythonfmu FMU was loaded."""
    if not _loaded:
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
