"""Progress lines for the long commands (``cpg-rl train``, ``cpg-rl baseline``): one at once,
then at most one every few seconds, on stderr, so that a run shows it is alive without flooding
the terminal or mixing with the results on stdout."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

PROGRESS_INTERVAL = 5.0
"""Seconds between two progress lines, at least [s]."""


class Progress:
    """Writes ``prefix`` and the line ``describe()`` makes to stderr if ``interval`` seconds have
    passed since the last one (the first is written at once); a quiet one writes nothing."""

    def __init__(self, quiet: bool = False, prefix: str = "",
                 interval: float = PROGRESS_INTERVAL) -> None:
        self._quiet, self._prefix, self._interval = quiet, prefix, interval
        self._last = -float("inf")

    def __call__(self, describe: Callable[[], str]) -> None:
        now = time.monotonic()
        if self._quiet or now - self._last < self._interval:
            return
        self._last = now
        print(self._prefix + describe(), file=sys.stderr, flush=True)
