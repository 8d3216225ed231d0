"""Observers: read-only callbacks after initialization and after each step (libcosim's observers).

:class:`TimeSeriesRecorder` copies the recorded signals into numpy buffers, one row per step:
float64 signals into one, each other type (integers, Booleans, strings, Float32) into one of its
own. In memory it is preallocated for up to :data:`PREALLOCATED_ROWS` rows and doubled when full
(the Python API's ``recorder.arrays()``). Given a ``sink`` it streams instead: every ``chunk``
rows go to the sink (a :class:`CsvStream`, ``orchestrate run``'s timeseries.csv) and the buffer
starts again, so memory does not grow with the run.

CSV columns: float64 and Float32 values at 17 significant digits (exact), integers exactly,
Booleans as 0 and 1, strings quoted where CSV needs it (the csv module's rules), Binary values
as strings of hex text, ``0x`` then two digits a byte (``0x`` alone: no bytes). An array has a
column per element (``c.y[0]``, ``c.A[1,2]``).
"""

from __future__ import annotations

import csv
import io
import os
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Protocol

import numpy as np

PREALLOCATED_ROWS = 1 << 16
"""Rows the recorder allocates at most before the first row: beyond, it doubles as it goes."""
STREAMED_ROWS = 1 << 12
"""Rows a streaming recorder holds before it hands them to its sink."""


class Observer(Protocol):
    def simulation_initialized(self, step: int, time: float) -> None:
        """Called once the FMUs are initialized (and again after every reset)."""

    def step_complete(self, step: int, time: float) -> None:
        """Called after each master step; ``step`` steps are done and it is ``time``."""


class TypedColumns:
    """The recorded variables of one port of another type than float64: their rows."""

    def __init__(self, values: np.ndarray | list) -> None:
        self.source = values
        self.positions: list[int] = []
        self.text = isinstance(values, list)
        self.data = np.empty((0, 0))

    def allocate(self, rows: int) -> None:
        self.data = np.empty((rows, len(self.positions)), dtype=object if self.text else self.source.dtype)

    def record(self, row: int) -> None:
        if self.text:
            self.data[row] = [self.source[p] for p in self.positions]
        else:
            self.data[row] = self.source[self.positions]

    def grow(self) -> None:
        self.data = np.concatenate([self.data, np.empty_like(self.data)])


class TimeSeriesRecorder:
    """Records ``signals[indices]`` at every step (``decimation`` > 1 keeps every k-th), and
    ``typed``: ``(name, values, position)`` of each variable of another type (a port's buffer
    or, for strings, its list)."""

    def __init__(self, signals: np.ndarray, indices: Sequence[int], names: Sequence[str],
                 capacity: int, time: Callable[[np.ndarray], np.ndarray],
                 decimation: int = 1, typed: Sequence[tuple[str, np.ndarray | list, int]] = (),
                 sink: Callable[[TimeSeriesRecorder], None] | None = None,
                 booleans: Sequence[str] = (), order: Sequence[str] | None = None) -> None:
        """``time`` gives the times of master step numbers (an array of them: the system's
        :meth:`~nacpg_cosim.orchestration.system.System.time`). ``order`` lists the names in the
        order :attr:`names` and :meth:`arrays` give them (default: the float64 ones, then the
        others). ``booleans`` names the Boolean variables (FMI 2 keeps them in C ints). ``sink``,
        if given, receives the recorder each time it holds :data:`STREAMED_ROWS` rows, which are
        then dropped (call :meth:`flush` for the last ones)."""
        self.names = tuple(order) if order is not None else tuple(names) + tuple(n for n, _, _ in typed)
        self._sink = sink
        self._booleans = frozenset(booleans)
        self._signals = signals
        self._indices = np.asarray(indices, dtype=np.intp)
        first, count = (int(self._indices[0]), len(self._indices)) if len(self._indices) else (0, 0)
        contiguous = np.array_equal(self._indices, np.arange(first, first + count))
        self._slice = slice(first, first + count) if contiguous else None
        """The indices as a slice when they are one run (copying a slice costs half a take)."""
        self._decimation = decimation
        rows = STREAMED_ROWS if sink else min(max(capacity, 1), PREALLOCATED_ROWS)
        self._data = np.empty((rows, len(self._indices)))
        self._steps = np.empty(rows, dtype=np.int64)
        self._columns: dict[str, tuple[int, int]] = {name: (-1, i) for i, name in enumerate(names)}
        """Where each name's values are: (-1 or its typed group, column)."""
        groups: dict[int, TypedColumns] = {}
        for name, values, position in typed:
            group = groups.setdefault(id(values), TypedColumns(values))
            self._columns[name] = (list(groups).index(id(values)), len(group.positions))
            group.positions.append(position)
        self._typed = list(groups.values())
        for group in self._typed:
            group.allocate(rows)
        self._rows = 0
        self._streamed = 0
        self._time = time

    def _record(self, step: int) -> None:
        if self._rows == len(self._steps):
            if self._sink is not None:
                self.flush()
            else:
                self._data = np.concatenate([self._data, np.empty_like(self._data)])
                self._steps = np.concatenate([self._steps, np.empty_like(self._steps)])
                for group in self._typed:
                    group.grow()
        row = self._rows
        if self._slice is not None:
            self._data[row] = self._signals[self._slice]
        else:
            self._signals.take(self._indices, out=self._data[row])
        if self._typed:
            for group in self._typed:
                group.record(row)
        self._steps[row] = step
        self._rows = row + 1

    @property
    def float64_only(self) -> bool:
        """Whether it records float64 signals only: what the loop in C records."""
        return not self._typed

    def buffers(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Its rows and their step numbers as allocated now, the signals' indices of its columns
        and its decimation: where the loop in C (:mod:`~nacpg_cosim.orchestration.stepper`)
        records, which then says with :meth:`hold` how many rows they hold. The loop leaves a
        full buffer to :meth:`step_complete`, which grows it or streams it."""
        return self._data, self._steps, self._indices, self._decimation

    def hold(self, rows: int) -> None:
        """The buffers hold ``rows`` rows (the loop in C wrote the new ones)."""
        self._rows = rows

    def flush(self) -> None:
        """Hand the rows held to the sink and drop them."""
        if self._sink is not None and self._rows:
            self._sink(self)
            self._streamed += self._rows
            self._rows = 0

    @property
    def rows_recorded(self) -> int:
        """Rows since the start, streamed ones included."""
        return self._streamed + self._rows

    def simulation_initialized(self, step: int, time: float) -> None:
        self._rows = 0
        self._streamed = 0
        self._record(step)

    def step_complete(self, step: int, time: float) -> None:
        if step % self._decimation == 0:
            self._record(step)

    def __len__(self) -> int:
        return self._rows

    @property
    def time(self) -> np.ndarray:
        """Times of the recorded rows, from the integer step numbers."""
        return self._time(self._steps[:self._rows])

    def column(self, name: str) -> np.ndarray:
        """A view of the rows held of one recorded variable, in its own type (Booleans as
        bool, strings as str objects)."""
        group, column = self._columns[name]
        data = self._data if group < 0 else self._typed[group].data
        return data[:self._rows, column]

    def arrays(self, since: int = 0) -> dict[str, np.ndarray]:
        """``{"time": ..., "component.variable": ...}`` of the rows held from row ``since`` on
        (0: the first row held), copies safe to keep, each in its variable's type (FMI 2
        Booleans as bool); a streaming recorder holds its last rows only."""
        result = {"time": self.time[since:].copy()}
        for name in self.names:
            values = self.column(name)[since:].copy()
            result[name] = values.astype(bool) if name in self._booleans else values
        return result


class CsvStream:
    """timeseries.csv, written as a recorder streams its rows: each batch of whole rows in one
    write, so the file always ends on a whole row (a failed write is cut back to the last one)."""

    def __init__(self, handle: IO[bytes], columns: Sequence[str]) -> None:
        self._handle = handle
        self.columns = list(columns)
        self._write(("time," if self.columns else "time") + _csv_line(self.columns))

    def __call__(self, recorder: TimeSeriesRecorder) -> None:
        """Write the rows ``recorder`` holds."""
        self._write(_csv_rows(recorder, self.columns))

    def _write(self, text: str) -> None:
        data = memoryview(text.encode("utf-8"))
        whole = self._handle.tell()
        try:
            while data:
                data = data[self._handle.write(data):]
        except BaseException:
            self._handle.truncate(whole)
            self._handle.seek(whole)
            raise


def _csv_line(fields: Sequence[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(fields)
    return buffer.getvalue()


def _csv_rows(recorder: TimeSeriesRecorder, columns: Sequence[str]) -> str:
    """The rows ``recorder`` holds as CSV text: ``time`` then ``columns``."""
    buffer = io.StringIO()
    values = [recorder.column(name) for name in columns]
    if all(v.dtype == np.float64 for v in values):
        np.savetxt(buffer, np.column_stack([recorder.time, *values]), delimiter=",", fmt="%.17g")
        return buffer.getvalue()
    cells = [[format(t, ".17g") for t in recorder.time.tolist()]]
    for column in values:
        if column.dtype.kind == "f":
            cells.append([format(v, ".17g") for v in column.astype(np.float64).tolist()])
        elif column.dtype.kind in "iub":
            cells.append([str(int(v)) for v in column.tolist()])
        else:
            cells.append(list(column))
    csv.writer(buffer, lineterminator="\n").writerows(zip(*cells))
    return buffer.getvalue()


def write_csv(recorder: TimeSeriesRecorder, path: Path,
              columns: Sequence[str] | None = None) -> None:
    """Write time and the recorded ``columns`` (default: all) of an in-memory recorder in one
    go: the file ends on a whole row or is not there."""
    with replacing(path, binary=True) as handle:
        CsvStream(handle, recorder.names if columns is None else columns)(recorder)


@contextmanager
def replacing(path: Path, binary: bool = False) -> Iterator[IO]:
    """A text (or binary) file to write that becomes ``path`` only once the block has written
    it all: it is written beside it, then renamed over it (atomic); on any error or interrupt
    it is removed. It gets the permissions of any new file (the umask's; a temporary file's
    would be the owner's only)."""
    part = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.part")
    handle = open(part, "xb") if binary else open(part, "x", encoding="utf-8", newline="")
    try:
        with handle:
            yield handle
        os.replace(part, path)
    except BaseException:
        part.unlink(missing_ok=True)
        raise


def read_csv_columns(path: Path, rows: int, at_most: int) -> dict[str, np.ndarray]:
    """The numeric columns of a timeseries.csv of ``rows`` rows, ``time`` included, at most
    ``at_most`` evenly spaced rows of them (the last row kept), read a row at a time."""
    every = max(1, -(-rows // at_most))
    with open(path, newline="") as handle:
        reader = csv.reader(handle)
        names = next(reader)
        kept = [row for index, row in enumerate(reader) if index % every == 0 or index == rows - 1]
    columns = {}
    for position, name in enumerate(names):
        try:
            columns[name] = np.array([row[position] for row in kept], dtype=np.float64)
        except ValueError:  # a String column
            continue
    return columns
