"""Summary plug-ins: what a run's summary says of its components, supplied by the components' packages.

The master knows no model. Like libcosim's observers, a plug-in looks at the resolved system and
says which components it applies to and which variables it needs (:meth:`SummaryPlugin.requests`);
the master records those besides the scenario's outputs and, before the run, asks the plug-in
for a :class:`Summarizer` of each component, told the event times and the start values
(:class:`RunInfo`), and the places other plug-ins mark on it (:meth:`SummaryPlugin.markers`: a
course's waypoints on the fish that swims it, for its animation). The summarizer is handed the
recorded rows as the run goes, a few thousand at a time, so it keeps what it needs and no more
(memory need not grow with the run's length); after the run it gives the summary's entries for
that component (:meth:`Summarizer.entries`) and, when asked, writes files of its own such as an
animation (:meth:`Summarizer.write_files`). A plug-in that raises is a note in the summary (and a
logged traceback), and is not called again: the run's other results are written all the same.

Plug-ins are found through the entry-point group :data:`ENTRY_POINT_GROUP` (:func:`installed`):
a package declares, in its ``pyproject.toml``::

    [project.entry-points."nacpg_cosim.summaries"]
    swim = "nacpg_cosim.fish.summary:SwimSummary"

naming a class that takes no arguments. So a package of other FMUs adds its own summaries
without a change here, and the Python API takes any list of plug-ins (``plugins=[...]``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Protocol

import numpy as np

from nacpg_cosim.orchestration.system import System

ENTRY_POINT_GROUP = "nacpg_cosim.summaries"
"""The entry-point group of summary plug-ins."""

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Request:
    """What a plug-in asked of one component: the variables to record, by the names it uses."""

    component: str
    """The component summarized: the key of its entries in summary.json's ``metrics``."""
    variables: Mapping[str, tuple[str, str]] = field(default_factory=dict)
    """``{role: (component, variable)}``: the variables to record, of any component, by the names
    the plug-in gives them (``"x"``, ``"frequency"``); only variables the components have."""


@dataclass(frozen=True)
class RunInfo:
    """What the master tells a plug-in of a run before it starts, for one :class:`Request`."""

    event_times: tuple[float, ...]
    """The times of the scenario's events [s]."""
    start_values: Mapping[str, float | str]
    """The start values the scenario gives the component's parameters, by variable name."""
    animation_seconds: float | None = None
    """How many seconds at the end of the run an animation shows (None: the plug-in's default;
    ``orchestrate run --animation-seconds``)."""
    markers: tuple[tuple[float, float, float], ...] = ()
    """Places that plug-ins mark on the component (:meth:`SummaryPlugin.markers`), for its files
    to show: (x, y, radius) [m] in the frame of its x, y, in order."""


class Summarizer(Protocol):
    """What a plug-in keeps of one component's run as it goes (:meth:`SummaryPlugin.start`)."""

    def add(self, time: np.ndarray, arrays: Mapping[str, np.ndarray]) -> None:
        """The next recorded rows, after those added before: their times [s] and the request's
        variables by role (a role not recorded is missing). The arrays are the caller's to reuse."""

    def entries(self) -> tuple[list[dict], list[str]]:
        """The entries (dicts with ``from``, ``to`` and the plug-in's ``entry_names``) of the rows
        added, and notes on what is missing."""

    def write_files(self, folder: Path, alone: bool) -> list[Path]:
        """Write the plug-in's files of the run into ``folder`` (``alone``: the only component it
        summarizes, so file names need not name it); return their paths."""


class SummaryPlugin(Protocol):
    """A summary of components of a system (see the module's docstring)."""

    entry_names: tuple[str, ...]
    """The numbers each entry holds besides ``from`` and ``to`` (a sweep's columns)."""
    objectives: tuple[str, str] | None
    """The entry names a sweep's Pareto front trades off: (maximized, minimized), or None."""
    entry_units: tuple[tuple[str, str], ...]
    """``(entry name, SI unit)`` of the entries that have a unit, for a sweep's output and figures
    (optional: a plug-in without it shows bare numbers)."""
    file_patterns: tuple[str, ...]
    """Globs of the files :meth:`Summarizer.write_files` may write, removed from a results folder before a run."""

    def requests(self, system: System) -> Mapping[str, Mapping[str, tuple[str, str]]]:
        """For each component of ``system`` this plug-in summarizes, the variables it needs:
        ``{component: {role: (component, variable)}}`` (see :class:`Request`)."""

    def start(self, request: Request, run: RunInfo) -> Summarizer:
        """A summarizer of the request's component, before the run's first row."""

    def describe(self, entry: dict) -> str:
        """One line of text for ``entry`` (what ``orchestrate run`` prints after the component's name)."""

    def markers(self, request: Request, run: RunInfo) -> Mapping[str, Sequence[tuple[float, float, float]]]:
        """Optional: places to mark on other components, before any summarizer starts:
        ``{component: [(x, y, radius), ...]}`` [m] (a course's waypoints, on the fish that swims
        it), handed to their summarizers as :attr:`RunInfo.markers`."""


def installed() -> tuple[SummaryPlugin, ...]:
    """The plug-ins of every installed package (entry-point group :data:`ENTRY_POINT_GROUP`)."""
    return tuple(entry.load()() for entry in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP),
                                                    key=lambda entry: entry.name))


@dataclass(frozen=True)
class Plan:
    """One plug-in's request on one system."""

    plugin: SummaryPlugin
    request: Request

    @property
    def columns(self) -> tuple[str, ...]:
        """The recorded columns this plan reads (``component.variable``)."""
        return tuple(f"{c}.{v}" for c, v in self.request.variables.values())

    def run_info(self, system: System, animation_seconds: float | None = None) -> RunInfo:
        """What the plug-in is told of a run of ``system`` for this request's component, but the markers."""
        spec = system.components[self.request.component]
        starts = {a.variable.name: a.value for a in spec.start if a.variable.causality == "parameter"}
        events = tuple(system.time(e.step) for e in system.events)
        return RunInfo(events, starts, animation_seconds)

    def roles(self, arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The request's variables among the recorded ``arrays`` (``component.variable`` keys), by role."""
        return {role: arrays[f"{c}.{v}"] for role, (c, v) in self.request.variables.items()
                if f"{c}.{v}" in arrays}


def plan_summaries(system: System, plugins: Sequence[SummaryPlugin]) -> tuple[System, list[Plan]]:
    """The system recording, besides its outputs, what the ``plugins`` read, and their plans."""
    plans = [Plan(plugin, Request(component, dict(variables))) for plugin in plugins
             for component, variables in plugin.requests(system).items()]
    outputs = list(system.outputs)
    for plan in plans:
        outputs += [(c, system.components[c].model.variables[v]) for c, v in plan.request.variables.values()]
    return dataclasses.replace(system, outputs=tuple(dict.fromkeys(outputs))), plans


class Summaries:
    """The summarizers of a run's ``plans``: :meth:`add` the rows as they are recorded, then the
    :meth:`entries` and the files. A plug-in that raises is a note, and its summarizer is dropped."""

    def __init__(self, system: System, plans: Sequence[Plan], animation_seconds: float | None = None) -> None:
        self.plans = list(plans)
        self._failures: list[str] = []
        self._last_time = -math.inf
        self._summarizers: list[Summarizer | None] = []
        runs = [plan.run_info(system, animation_seconds) for plan in self.plans]
        markers = self._markers(runs)
        for plan, run in zip(self.plans, runs):
            try:
                run = dataclasses.replace(run, markers=tuple(markers.get(plan.request.component, ())))
                self._summarizers.append(plan.plugin.start(plan.request, run))
            except Exception as error:  # another package's code: the run goes on without it
                self._failures.append(_failure(plan, "start", error))
                self._summarizers.append(None)

    def _markers(self, runs: Sequence[RunInfo]) -> dict[str, list[tuple[float, float, float]]]:
        """Every plug-in's markers, by the component marked, in the plans' order."""
        found: dict[str, list[tuple[float, float, float]]] = {}
        for plan, run in zip(self.plans, runs):
            if not hasattr(plan.plugin, "markers"):
                continue
            try:
                marked = {component: [(float(x), float(y), float(r)) for x, y, r in places]
                          for component, places in plan.plugin.markers(plan.request, run).items()}
            except Exception as error:  # as in __init__
                self._failures.append(_failure(plan, "markers", error))
                continue
            for component, places in marked.items():
                found.setdefault(component, []).extend(places)
        return found

    def add(self, arrays: Mapping[str, np.ndarray]) -> None:
        """The next recorded rows: ``time`` and ``component.variable`` keys; rows at or before
        the last one added are left out (a recorder hands its rows again after an interrupt)."""
        new = arrays["time"] > self._last_time
        if not new.all():
            arrays = {name: values[new] for name, values in arrays.items()}
        if not len(arrays["time"]):
            return
        self._last_time = float(arrays["time"][-1])
        for index, (plan, summarizer) in enumerate(zip(self.plans, self._summarizers)):
            if summarizer is None:
                continue
            try:
                summarizer.add(arrays["time"], plan.roles(arrays))
            except Exception as error:  # as in __init__
                self._failures.append(_failure(plan, "add", error))
                self._summarizers[index] = None

    def entries(self, notes: list[str]) -> dict[str, list[dict]]:
        """The entries of every plan, ``{component: [entry, ...]}``; what is missing, and the
        plug-ins that failed, are added to ``notes`` (``component: note``)."""
        notes.extend(self._failures)
        self._failures = []
        entries: dict[str, list[dict]] = {}
        for plan, summarizer in zip(self.plans, self._summarizers):
            if summarizer is None:
                continue
            try:
                found, missing = summarizer.entries()
            except Exception as error:  # as in __init__
                notes.append(_failure(plan, "entries", error))
                continue
            entries.setdefault(plan.request.component, []).extend(found)
            notes.extend(f"{plan.request.component}: {note}" for note in missing)
        return entries

    def write_files(self, folder: Path, notes: list[str]) -> list[Path]:
        """The plug-ins' own files of the run (animations), written into ``folder``; a plug-in
        that fails is a note in ``notes``."""
        written = []
        for plan, summarizer in zip(self.plans, self._summarizers):
            if summarizer is None:
                continue
            alone = sum(other.plugin is plan.plugin for other in self.plans) == 1
            try:
                written += summarizer.write_files(folder, alone)
            except Exception as error:  # as in __init__
                notes.append(_failure(plan, "write_files", error))
        return written


def summarize(system: System, plans: Sequence[Plan], arrays: Mapping[str, np.ndarray],
              notes: list[str]) -> dict[str, list[dict]]:
    """The entries of every plan, ``{component: [entry, ...]}``, from the whole recorded ``arrays``
    (a sweep's point); what is missing is added to ``notes`` (``component: note``)."""
    run = Summaries(system, plans)
    run.add(arrays)
    return run.entries(notes)


def _failure(plan: Plan, method: str, error: Exception) -> str:
    """The note on a plug-in that raised, logged with its traceback."""
    note = f"{plan.request.component}: the summary plug-in {type(plan.plugin).__name__}.{method} failed: {error!r}"
    logger.warning("%s", note, exc_info=error)
    return note


def lines(plans: Sequence[Plan], entries: Mapping[str, Sequence[dict]]) -> list[str]:
    """One line per entry of :func:`summarize`'s ``entries``: ``fish 5-10 s: 0.297 m/s, ...``."""
    return [f"{plan.request.component} {plan.plugin.describe(entry)}" for plan in plans
            for entry in entries.get(plan.request.component, ()) if set(plan.plugin.entry_names) <= entry.keys()]


def file_patterns(plugins: Sequence[SummaryPlugin]) -> tuple[str, ...]:
    """Every glob of the files the ``plugins`` may write."""
    return tuple(dict.fromkeys(pattern for plugin in plugins for pattern in plugin.file_patterns))
