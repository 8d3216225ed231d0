"""The fish's summary plug-in for the orchestrator: swimming metrics per window, and the animation.

:class:`SwimSummary` is found by ``orchestrate`` through the entry-point group
``nacpg_cosim.summaries`` (see ``nacpg_cosim.orchestration.summaries``). It applies to every
component whose model is :data:`MODEL_NAME` and asks for the outputs the metrics and the
animation read (:data:`RECORDED`), and for the ``omega`` of the component connected to the fish's
inputs, which sets the gait period, whatever the scenario records.

The run is cut at its event times into windows of constant commands; each window skips its first
:data:`SETTLE` seconds (the transition) and is measured over whole gait periods, the period being
2 pi / omega at the window's end. ``fish.metrics`` defines each metric once and
``fish.simulation.summarize_arrays`` computes them all, for the orchestrator and the RL env
alike. The Strouhal number places the fin's trailing edge from the head pose and joint angles.

This module needs numpy only; the animation (PIL) is imported when one is written.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import parameters, simulation

MODEL_NAME = "RoboticFish"
"""The model name of the fish FMUs, whatever their flavour."""
RECORDED = ("x", "y", "psi", "vx", "vy", "r", "energy", "theta_1", "theta_2", "theta_3", "theta_4")
"""The fish outputs the metrics and the animation read."""
FREQUENCY = "omega"
"""The gait angular frequency of the component driving the fish [rad/s]; also its role here."""
SETTLE = 5.0
"""Seconds skipped at the start of each window, at most half the window [s]."""
WINDOW_METRICS = ("period", "mean_speed", "lateral_velocity_swing", "yaw_peak_to_peak", "strouhal_number",
                  "body_lengths_per_second", "cost_of_transport")
"""What each window gives besides its bounds ``from`` and ``to``."""
ANIMATION = "swim"
"""The animation's file stem: swim.gif and swim.mp4 (``swim-<component>`` beside other fish)."""


def _window_metrics(params, time: np.ndarray, fish: Mapping[str, np.ndarray],
                    period: float, settle: float) -> dict[str, float]:
    arrays = {**fish, "theta": np.column_stack([fish[f"theta_{k}"] for k in range(1, 5)])}
    summary = simulation.summarize_arrays(time, arrays, params, 1.0 / period, settle)
    return {"mean_speed": summary.speed, "lateral_velocity_swing": summary.lateral_swing,
            "yaw_peak_to_peak": summary.yaw_peak_to_peak, "strouhal_number": summary.strouhal,
            "body_lengths_per_second": summary.body_lengths_per_second,
            "cost_of_transport": summary.cost_of_transport}


def fish_parameters(start_values: Mapping[str, float | str]) -> parameters.FishParameters:
    """The fish's parameters: the defaults with the scenario's real start values; raises
    AttributeError or ValueError naming a value the model refuses."""
    params = parameters.FishParameters()
    for name, value in start_values.items():
        if isinstance(value, float):
            params = parameters.with_scalar(params, name, value)
    return params


@dataclass(frozen=True)
class SwimSummary:
    """The swimming metrics of each fish of a system, per window, and its animation."""

    entry_names: tuple[str, ...] = WINDOW_METRICS
    objectives: tuple[str, str] | None = ("mean_speed", "lateral_velocity_swing")
    """A sweep trades the mean speed (up) against V_range (down)."""
    file_patterns: tuple[str, ...] = (f"{ANIMATION}*.gif", f"{ANIMATION}*.mp4")

    def requests(self, system) -> dict[str, dict[str, tuple[str, str]]]:
        """For each component whose model is :data:`MODEL_NAME`: its outputs of :data:`RECORDED`,
        and the ``omega`` of the first component connected to its inputs that has one."""
        found = {}
        for name, spec in system.components.items():
            if spec.model.model_name != MODEL_NAME:
                continue
            variables = {output: (name, output) for output in RECORDED if output in spec.model.variables}
            driver = next((c.source for c in system.connections if c.target == name
                           and FREQUENCY in system.components[c.source].model.variables), None)
            if driver is not None:
                variables[FREQUENCY] = (driver, FREQUENCY)
            found[name] = variables
        return found

    def summarize(self, request, data) -> tuple[list[dict], list[str]]:
        """The metrics of each window of the run, and notes on what is missing."""
        if FREQUENCY not in data.arrays:
            return [], ["no driving component with an omega: the gait period is unknown"]
        missing = [name for name in RECORDED if name not in data.arrays]
        if missing:
            return [], [f"not recorded: {', '.join(missing)}; swimming metrics skipped"]
        try:
            params = fish_parameters(data.start_values)
        except (AttributeError, ValueError) as error:
            return [], [f"fish parameters unavailable ({error}); swimming metrics skipped"]
        time = data.time
        cuts = [time[0], *sorted(t for t in data.event_times if time[0] < t < time[-1]), time[-1]]
        windows, notes = [], []
        for start, end in zip(cuts[:-1], cuts[1:]):
            chosen = (time >= start - 1e-9) & (time <= end + 1e-9)
            fish = {name: data.arrays[name][chosen] for name in RECORDED}
            settle = min(SETTLE, (end - start) / 2)
            period = 2 * math.pi / data.arrays[FREQUENCY][chosen][-1]
            try:
                values = _window_metrics(params, time[chosen], fish, period, start + settle)
            except ValueError as error:
                notes.append(f"window {start:g}-{end:g} s: {error}")
                continue
            windows.append({"from": start + settle, "to": end, "period": period,
                            **{k: float(v) for k, v in values.items()}})
        return windows, notes

    def describe(self, entry: dict) -> str:
        """``5-10 s: 0.297 m/s, V_range 0.125 m/s``."""
        return (f"{entry['from']:g}-{entry['to']:g} s: {entry['mean_speed']:.3f} m/s, "
                f"V_range {entry['lateral_velocity_swing']:.3f} m/s")

    def write_files(self, request, data, folder: Path, alone: bool) -> list[Path]:
        """swim.gif (and swim.mp4 where ffmpeg is found) of the fish, in real time, the run's last
        ``data.animation_seconds`` (default :data:`fish.animation.LAST_SECONDS`); nothing if the
        pose or the joint angles were not recorded or the run is a single row."""
        from .animation import LAST_SECONDS, RECORDED_OUTPUTS, write_swim_animation

        if len(data.time) < 2 or any(name not in data.arrays for name in RECORDED_OUTPUTS):
            return []
        try:
            params = fish_parameters(data.start_values)
        except (AttributeError, ValueError):
            return []
        frequency = data.arrays.get(FREQUENCY)
        period = 2 * math.pi / frequency[-1] if frequency is not None and frequency[-1] > 0 else 1.0
        name = ANIMATION if alone else f"{ANIMATION}-{request.component}"
        seconds = LAST_SECONDS if data.animation_seconds is None else data.animation_seconds
        return write_swim_animation(folder, data.time, data.arrays, params, speed_window=period, name=name,
                                    last_seconds=seconds)
