"""What both command lines, ``orchestrate`` and ``cpg-rl``, share: one set of exit statuses, one
way to run a command (its subparser's ``handler``), and SIGTERM handled as Ctrl-C.

| Status | Meaning |
|--------|---------|
| 0 | done |
| 1 | the run failed (what it computed so far is kept) |
| 2 | bad input: the command line, a file, a folder (every problem named; nothing run) |
| 130 | interrupted by Ctrl-C (what was computed so far is kept) |
| 143 | stopped by SIGTERM (``kill``, ``timeout``, a CI's cancel), handled as Ctrl-C |
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 130, 143


class TerminateAsInterrupt:
    """Within the block, SIGTERM (``timeout``, ``kill``, a CI's cancel) is handled as Ctrl-C, by
    :func:`~nacpg_cosim.orchestration.execution.interrupt`, whatever SIGINT's disposition (in the
    main thread only)."""

    def __init__(self) -> None:
        self.received = False
        self._previous = None

    def __enter__(self) -> TerminateAsInterrupt:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGTERM, self._handle)
        return self

    def _handle(self, _signum, frame) -> None:
        from nacpg_cosim.orchestration.execution import interrupt

        self.received = True
        interrupt(frame)

    def __exit__(self, *exc_info) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGTERM, self._previous)


def run_command(run: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """``run(args)`` (a command line's ``handler``, or what calls it), with logging at INFO if
    ``args.verbose``, else WARNING, and SIGTERM handled as Ctrl-C: a command that returns
    EXIT_INTERRUPTED after a SIGTERM gives EXIT_TERMINATED."""
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    with TerminateAsInterrupt() as terminate:
        status = run(args)
    return EXIT_TERMINATED if terminate.received and status == EXIT_INTERRUPTED else status


def cannot_write(command: str, path: str | Path, error: OSError) -> int:
    """Report that ``command`` (``orchestrate build``) cannot write ``path``, an option's folder
    or file: a usage problem."""
    print(f"{command}: cannot write {path}: {error.strerror or error}", file=sys.stderr)
    return EXIT_INVALID
