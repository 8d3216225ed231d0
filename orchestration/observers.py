"""Observers: read-only callbacks after initialization and after each step (libcosim's observers).

:class:`TimeSeriesRecorder` copies the recorded signals into a numpy buffer, one row per step,
preallocated for up to :data:`PREALLOCATED_ROWS` rows and doubled when full; :func:`write_csv`
writes it once, at the end, whole or not at all (:func:`replacing`). Nothing touches the disk
while the simulation runs.
"""

from __future__ import annotations

import csv
import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Protocol

import numpy as np

PREALLOCATED_ROWS = 1 << 16
"""Rows the recorder allocates at most before the first row: beyond, it doubles as it goes."""


class Observer(Protocol):
    def simulation_initialized(self, step: int, time: float) -> None:
        """Called once the FMUs are initialized (and again after every reset)."""

    def step_complete(self, step: int, time: float) -> None:
        """Called after each master step; ``step`` steps are done and it is ``time``."""


class TimeSeriesRecorder:
    """Records ``signals[indices]`` at every step (``decimation`` > 1 keeps every k-th)."""

    def __init__(self, signals: np.ndarray, indices: Sequence[int], names: Sequence[str],
                 capacity: int, start_time: float, step_size: float,
                 decimation: int = 1) -> None:
        self.names = tuple(names)
        self._signals = signals
        self._indices = np.asarray(indices, dtype=np.intp)
        first, count = (int(self._indices[0]), len(self._indices)) if len(self._indices) else (0, 0)
        contiguous = np.array_equal(self._indices, np.arange(first, first + count))
        self._slice = slice(first, first + count) if contiguous else None
        """The indices as a slice when they are one run (copying a slice costs half a take)."""
        self._decimation = decimation
        rows = min(max(capacity, 1), PREALLOCATED_ROWS)
        self._data = np.empty((rows, len(self.names)))
        self._steps = np.empty(rows, dtype=np.int64)
        self._rows = 0
        self._start_time = start_time
        self._step_size = step_size

    def _record(self, step: int) -> None:
        if self._rows == len(self._steps):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
            self._steps = np.concatenate([self._steps, np.empty_like(self._steps)])
        if self._slice is not None:
            self._data[self._rows] = self._signals[self._slice]
        else:
            self._signals.take(self._indices, out=self._data[self._rows])
        self._steps[self._rows] = step
        self._rows += 1

    def simulation_initialized(self, step: int, time: float) -> None:
        self._rows = 0
        self._record(step)

    def step_complete(self, step: int, time: float) -> None:
        if step % self._decimation == 0:
            self._record(step)

    def __len__(self) -> int:
        return self._rows

    @property
    def time(self) -> np.ndarray:
        """Times of the recorded rows, from the integer step numbers."""
        return self._start_time + self._steps[:self._rows] * self._step_size

    @property
    def values(self) -> np.ndarray:
        """A (rows, variables) view of what has been recorded."""
        return self._data[:self._rows]

    def arrays(self) -> dict[str, np.ndarray]:
        """``{"time": ..., "component.variable": ...}``, copies safe to keep."""
        values = self.values
        result = {"time": self.time.copy()}
        result.update({name: values[:, i].copy() for i, name in enumerate(self.names)})
        return result


def write_csv(recorder: TimeSeriesRecorder, path: Path,
              columns: Sequence[str] | None = None) -> None:
    """Write time and the recorded ``columns`` (default: all), full precision, in one go: the
    file ends on a whole row or is not there."""
    names = list(recorder.names if columns is None else columns)
    chosen = [recorder.names.index(name) for name in names]
    with replacing(path) as handle:
        csv.writer(handle).writerow(("time", *names))
        table = np.column_stack([recorder.time, recorder.values[:, chosen]])
        np.savetxt(handle, table, delimiter=",", fmt="%.17g")


@contextmanager
def replacing(path: Path) -> Iterator[IO[str]]:
    """A text file to write that becomes ``path`` only once the block has written it all: it is
    written beside it, then renamed over it (atomic); on any error or interrupt it is removed."""
    handle = tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=f".{path.name}.",
                                         suffix=".part", newline="", delete=False)
    try:
        with handle:
            yield handle
        os.replace(handle.name, path)
    except BaseException:
        Path(handle.name).unlink(missing_ok=True)
        raise
