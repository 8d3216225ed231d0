"""``sweep.csv``: its columns (the varied variables, then the summary plug-ins' metrics), its
rows appended whole as batches complete, and its reading back."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.summaries import Plan
from nacpg_cosim.orchestration.system import System

TABLE, DEFINITION = "sweep.csv", "sweep.json"
FIXED_COLUMNS = ("index", "status", "message", "end_time")
WALL_COLUMN = "wall_time_s"


def metric_columns(system: System, plans: Sequence[Plan]) -> list[str]:
    """The table's metric columns, the summary plug-ins' entries: ``<component>.<entry name>``
    (``<component>.<entry name>@10s`` for the window ending at 10 s when events cut the run
    into several)."""
    return list(metric_units(system, plans))


def metric_units(system: System, plans: Sequence[Plan]) -> dict[str, str | None]:
    """Each metric column (:func:`metric_columns`, in order) and its unit, if its plug-in gives one."""
    return {f"{plan.request.component}.{name}{suffix}": dict(getattr(plan.plugin, "entry_units", ())).get(name)
            for plan in plans for suffix in window_suffixes(system) for name in plan.plugin.entry_names}


def window_suffixes(system: System) -> list[str]:
    """The metric columns' suffix of each window of the run (``@10s``), or ``[""]`` when no event
    cuts it into several."""
    start, stop = system.start_time, system.stop_time
    ends = sorted({system.time(e.step) for e in system.events} - {start, stop}) + [stop]
    return [""] if len(ends) == 1 else [f"@{end:g}s" for end in ends]


def objectives(plans: Sequence[Plan], columns: Sequence[str]) -> tuple[str, str] | None:
    """The columns a Pareto front trades off, (maximized, minimized): those of the first plan
    whose plug-in names objectives (its mean speed and V_range for a fish), of the last window;
    None if no plug-in names any."""
    for plan in plans:
        if plan.plugin.objectives:
            return tuple(next(c for c in reversed(columns) if c.split("@")[0] == f"{plan.request.component}.{name}")
                         for name in plan.plugin.objectives)
    return None


@dataclass
class SweepTable:
    """``sweep.csv``: a header, then one whole line per point, appended as batches complete;
    a point found twice (two sweeps that shared the folder) is kept once, by :meth:`sort`."""

    path: Path
    header: list[str]
    points: int
    """How many points the sweep has: a row's index is below."""
    done: set[int] = field(default_factory=set)
    """Points already in the table."""

    def __post_init__(self) -> None:
        if self.path.exists():
            text = self.path.read_text(encoding="utf-8")
            whole = text[:text.rfind("\n") + 1]
            if whole != text:  # the last row was cut by a kill: it is run again
                self.path.write_text(whole, encoding="utf-8")
            problems, self.done = read_rows(self.path, whole, self.header, self.points)
            if problems:
                raise ConfigError(problems)
        if not self.path.exists() or not self.path.stat().st_size:
            self.path.write_text(csv_line(self.header), encoding="utf-8")

    def append(self, rows: Iterable[Sequence[str]]) -> None:
        """Write whole rows, at once, and flush them to the system; a write that fails (a full
        disk) is cut back, so the table still ends on a whole row."""
        data = memoryview("".join(csv_line(row) for row in rows).encode("utf-8"))
        with self.path.open("ab", buffering=0) as table:
            whole = table.seek(0, os.SEEK_END)
            try:
                while data:
                    data = data[table.write(data):]
            except BaseException:
                table.truncate(whole)
                raise

    def sort(self) -> None:
        """Rewrite the table sorted by point index, each point once (its first row), atomically:
        a kill leaves the old one."""
        rows = list(csv.reader(io.StringIO(self.path.read_text(encoding="utf-8"))))
        body = sorted({int(row[0]): row for row in reversed(rows[1:])}.items())
        temporary = self.path.with_suffix(".csv.tmp")
        temporary.write_text("".join(csv_line(row) for row in [rows[0], *(row for _, row in body)]),
                             encoding="utf-8")
        os.replace(temporary, self.path)


def read_rows(path: Path, text: str, header: Sequence[str], points: int) -> tuple[list[Problem], set[int]]:
    """The problems of a table ``text`` (whole lines) read from ``path`` for a sweep of ``points``
    points with columns ``header``, each line's, and the points its rows hold."""
    problems: list[Problem] = []
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as error:
        return [Problem(f"{path}: damaged ({error}); delete it to run the sweep again")], set()
    if rows and rows[0] != list(header):
        return [Problem(f"{path}: its columns are not this sweep's")], set()
    done: set[int] = set()
    for line, row in enumerate(rows[1:], start=2):
        index = row[0] if row else ""
        if len(row) != len(header) or not index.isdigit() or int(index) >= points:
            problems.append(Problem(f"{path} line {line}: not a row of this sweep ({len(row)} of {len(header)} "
                                    f"cells, index {index[:20]!r} of 0..{points - 1}); delete the line "
                                    "to run its point again"))
        else:
            done.add(int(index))
    return problems, done


def csv_line(row: Sequence[str]) -> str:
    """One CSV line of ``row``, ending in a newline."""
    line = io.StringIO()
    csv.writer(line, lineterminator="\n").writerow(row)
    return line.getvalue()


def cell(value: float | str | None) -> str:
    """A table cell: a number as its repr (exact), a text on one line, nothing as empty."""
    if value is None:
        return ""
    return repr(float(value)) if isinstance(value, float | int) else value.replace("\n", " | ")
