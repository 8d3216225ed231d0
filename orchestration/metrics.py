"""Swimming metrics for a run's summary, computed by the fish package itself.

``fish.metrics`` defines each metric once and ``fish.simulation.summarize_arrays`` computes them
all from recorded arrays, for the orchestrator and the RL env alike.
The run is cut at its event times into windows of constant commands; each window skips its first
``settle`` seconds (the transition) and is measured over whole gait periods, the period being
2 pi / omega of the component that drives the fish. The Strouhal number places the fin's
trailing edge from the recorded head pose and joint angles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from nacpg_cosim.fish import parameters, simulation

FISH_MODEL = "RoboticFish"
METRIC_INPUTS = ("x", "y", "psi", "vx", "vy", "r", "energy", "theta_1", "theta_2", "theta_3", "theta_4")
"""Fish outputs the metrics read; the CLI records them alongside the scenario's outputs."""
SETTLE = 5.0
"""Seconds skipped at the start of each window, at most half the window [s]."""


WINDOW_METRICS = ("period", "mean_speed", "lateral_velocity_swing", "yaw_peak_to_peak", "strouhal_number",
                  "body_lengths_per_second", "cost_of_transport")
"""What :func:`swimming_metrics` gives for each window besides its bounds ``from`` and ``to``."""


def _window_metrics(params, time: np.ndarray, fish: Mapping[str, np.ndarray],
                    period: float, settle: float) -> dict[str, float]:
    arrays = {**fish, "theta": np.column_stack([fish[f"theta_{k}"] for k in range(1, 5)])}
    summary = simulation.summarize_arrays(time, arrays, params, 1.0 / period, settle)
    return {"mean_speed": summary.speed, "lateral_velocity_swing": summary.lateral_swing,
            "yaw_peak_to_peak": summary.yaw_peak_to_peak, "strouhal_number": summary.strouhal,
            "body_lengths_per_second": summary.body_lengths_per_second,
            "cost_of_transport": summary.cost_of_transport}


def _parameters(fish_parameters: Mapping[str, float], notes: list[str]):
    try:
        params = parameters.FishParameters()
        for name, value in fish_parameters.items():
            params = parameters.with_scalar(params, name, value)
        return params
    except (AttributeError, ValueError) as error:
        notes.append(f"fish parameters unavailable ({error}); swimming metrics skipped")
        return None


def swimming_metrics(arrays: Mapping[str, np.ndarray], component: str, omega: str | None,
                     event_times: Sequence[float], fish_parameters: Mapping[str, float]
                     ) -> tuple[list[dict], list[str]]:
    """Metrics of ``component``'s recorded trajectory per window, and notes on what is missing.

    :param arrays: recorded arrays with ``time`` and ``<component>.<output>`` keys.
    :param omega: the recorded gait angular frequency (``cpg.omega``) [rad/s], None if nothing
        drives the fish; each window uses its value at the window's end.
    :param event_times: where the run is cut into windows [s].
    :param fish_parameters: the fish's parameter start values (body length and mass).
    """
    if omega is None or omega not in arrays:
        return [], ["no driving component with an omega: the gait period is unknown"]
    missing = [name for name in METRIC_INPUTS if f"{component}.{name}" not in arrays]
    if missing:
        return [], [f"not recorded: {', '.join(missing)}; swimming metrics skipped"]
    notes: list[str] = []
    params = _parameters(fish_parameters, notes)
    if params is None:
        return [], notes
    time = arrays["time"]
    cuts = [time[0], *sorted(t for t in event_times if time[0] < t < time[-1]), time[-1]]
    windows = []
    for start, end in zip(cuts[:-1], cuts[1:]):
        chosen = (time >= start - 1e-9) & (time <= end + 1e-9)
        fish = {name: arrays[f"{component}.{name}"][chosen] for name in METRIC_INPUTS}
        settle = min(SETTLE, (end - start) / 2)
        period = 2 * math.pi / arrays[omega][chosen][-1]
        try:
            values = _window_metrics(params, time[chosen], fish, period, start + settle)
        except ValueError as error:
            notes.append(f"window {start:g}-{end:g} s: {error}")
            continue
        windows.append({"from": start + settle, "to": end, "period": period,
                        **{k: float(v) for k, v in values.items()}})
    return windows, notes
