"""Summary plug-ins: what a run's summary says of its components, supplied by the components' packages.

The master knows no model. Like libcosim's observers, a plug-in looks at the resolved system and
says which components it applies to and which variables it needs (:meth:`SummaryPlugin.requests`);
the master records those besides the scenario's outputs and, after the run, hands the plug-in
the recorded arrays, the event times and the start values (:class:`RunData`); the plug-in returns
the summary's entries for that component (:meth:`SummaryPlugin.summarize`) and, when asked, writes
files of its own such as an animation (:meth:`SummaryPlugin.write_files`). A plug-in that raises
is a note in the summary (and a logged traceback): the run's other results are written all the same.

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
class RunData:
    """What the master hands a plug-in after the run, for one :class:`Request`."""

    time: np.ndarray
    """The recorded times [s]."""
    arrays: Mapping[str, np.ndarray]
    """The recorded values of the request's variables, by role (a role not recorded is missing)."""
    event_times: tuple[float, ...]
    """The times of the scenario's events [s]."""
    start_values: Mapping[str, float | str]
    """The start values the scenario gives the component's parameters, by variable name."""
    animation_seconds: float | None = None
    """How many seconds at the end of the run an animation shows (None: the plug-in's default;
    ``orchestrate run --animation-seconds``)."""


class SummaryPlugin(Protocol):
    """A summary of components of a system (see the module's docstring)."""

    entry_names: tuple[str, ...]
    """The numbers each entry holds besides ``from`` and ``to`` (a sweep's columns)."""
    objectives: tuple[str, str] | None
    """The entry names a sweep's Pareto front trades off: (maximized, minimized), or None."""
    file_patterns: tuple[str, ...]
    """Globs of the files :meth:`write_files` may write, removed from a results folder before a run."""

    def requests(self, system: System) -> Mapping[str, Mapping[str, tuple[str, str]]]:
        """For each component of ``system`` this plug-in summarizes, the variables it needs:
        ``{component: {role: (component, variable)}}`` (see :class:`Request`)."""

    def summarize(self, request: Request, data: RunData) -> tuple[list[dict], list[str]]:
        """The entries (dicts with ``from``, ``to`` and :attr:`entry_names`) and notes on what is missing."""

    def describe(self, entry: dict) -> str:
        """One line of text for ``entry`` (what ``orchestrate run`` prints after the component's name)."""

    def write_files(self, request: Request, data: RunData, folder: Path, alone: bool) -> list[Path]:
        """Write this plug-in's files of the run into ``folder`` (``alone``: the only component it
        summarizes, so file names need not name it); return their paths."""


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

    def data(self, system: System, arrays: Mapping[str, np.ndarray],
             animation_seconds: float | None = None) -> RunData:
        """The plug-in's view of the recorded ``arrays`` (``time`` and ``component.variable`` keys)."""
        spec = system.components[self.request.component]
        recorded = {role: arrays[f"{c}.{v}"] for role, (c, v) in self.request.variables.items()
                    if f"{c}.{v}" in arrays}
        starts = {a.variable.name: a.value for a in spec.start if a.variable.causality == "parameter"}
        events = tuple(system.start_time + e.step * system.step_size for e in system.events)
        return RunData(arrays["time"], recorded, events, starts, animation_seconds)


def plan_summaries(system: System, plugins: Sequence[SummaryPlugin]) -> tuple[System, list[Plan]]:
    """The system recording, besides its outputs, what the ``plugins`` read, and their plans."""
    plans = [Plan(plugin, Request(component, dict(variables))) for plugin in plugins
             for component, variables in plugin.requests(system).items()]
    outputs = list(system.outputs)
    for plan in plans:
        outputs += [(c, system.components[c].model.variables[v]) for c, v in plan.request.variables.values()]
    return dataclasses.replace(system, outputs=tuple(dict.fromkeys(outputs))), plans


def summarize(system: System, plans: Sequence[Plan], arrays: Mapping[str, np.ndarray],
              notes: list[str]) -> dict[str, list[dict]]:
    """The entries of every plan, ``{component: [entry, ...]}``, from the recorded ``arrays``;
    what is missing is added to ``notes`` (``component: note``)."""
    entries: dict[str, list[dict]] = {}
    for plan in plans:
        try:
            found, missing = plan.plugin.summarize(plan.request, plan.data(system, arrays))
        except Exception as error:  # another package's code: the run's results are written all the same
            notes.append(_failure(plan, "summarize", error))
            continue
        entries.setdefault(plan.request.component, []).extend(found)
        notes.extend(f"{plan.request.component}: {note}" for note in missing)
    return entries


def _failure(plan: Plan, method: str, error: Exception) -> str:
    """The note on a plug-in that raised, logged with its traceback."""
    note = f"{plan.request.component}: the summary plug-in {type(plan.plugin).__name__}.{method} failed: {error!r}"
    logger.warning("%s", note, exc_info=error)
    return note


def lines(plans: Sequence[Plan], entries: Mapping[str, Sequence[dict]]) -> list[str]:
    """One line per entry of :func:`summarize`'s ``entries``: ``fish 5-10 s: 0.297 m/s, ...``."""
    return [f"{plan.request.component} {plan.plugin.describe(entry)}" for plan in plans
            for entry in entries.get(plan.request.component, ()) if set(plan.plugin.entry_names) <= entry.keys()]


def write_files(system: System, plans: Sequence[Plan], arrays: Mapping[str, np.ndarray],
                folder: Path, notes: list[str], animation_seconds: float | None = None) -> list[Path]:
    """The plug-ins' own files of the run (animations of its last ``animation_seconds``, None:
    each plug-in's default), written into ``folder``; a plug-in that fails is a note in
    ``notes``."""
    written = []
    for plan in plans:
        alone = sum(other.plugin is plan.plugin for other in plans) == 1
        try:
            written += plan.plugin.write_files(plan.request, plan.data(system, arrays, animation_seconds),
                                             folder, alone)
        except Exception as error:  # as in summarize
            notes.append(_failure(plan, "write_files", error))
    return written


def file_patterns(plugins: Sequence[SummaryPlugin]) -> tuple[str, ...]:
    """Every glob of the files the ``plugins`` may write."""
    return tuple(dict.fromkeys(pattern for plugin in plugins for pattern in plugin.file_patterns))
