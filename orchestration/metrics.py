"""Swimming metrics for a run's summary, from the fish package when it is installed.

The fish component's metrics module (``fish.metrics``) defines the metrics once, for the
orchestrator and the RL env alike. It is imported lazily: without it, the summary says why the
metrics are missing instead of failing. Each public function of that module is called with the
recorded arrays its parameters name (``time``, and the fish's outputs by variable name, e.g.
``x``, ``vx``); functions that need something not recorded are listed as skipped.
"""

from __future__ import annotations

import importlib
import inspect
import math
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from typing import Any

import numpy as np

FISH_MODEL = "RoboticFish"
FISH_SIGNATURE = ("x", "y", "vx", "vy")
"""Outputs that make a component look like the fish when its model name differs."""
METRICS_MODULE = "fish.metrics"


def fish_components(model_names: Mapping[str, str], arrays: Mapping[str, np.ndarray]) -> list[str]:
    """Components that are the fish: by model name, or by recording x, y, vx and vy."""
    found = []
    for component, model_name in model_names.items():
        recorded = {key.split(".", 1)[1] for key in arrays if key.startswith(component + ".")}
        if model_name == FISH_MODEL or set(FISH_SIGNATURE) <= recorded:
            found.append(component)
    return found


def _jsonable(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        value = asdict(value)
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.ndim == 0 or isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list | tuple | np.ndarray) and len(value) <= 16:
        return [_jsonable(v) for v in value]
    raise TypeError(f"not a summary value: {type(value).__name__}")


def _arguments(function, available: Mapping[str, Any]) -> dict[str, Any] | None:
    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):
        return None
    arguments = {}
    for parameter in parameters:
        if parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
            continue
        if parameter.name in available:
            arguments[parameter.name] = available[parameter.name]
        elif parameter.default is parameter.empty:
            return None
    return arguments


def swimming_metrics(arrays: Mapping[str, np.ndarray], component: str) -> tuple[dict, list[str]]:
    """The fish metrics of ``component``'s recorded trajectory, and notes on what was skipped."""
    try:
        module = importlib.import_module(METRICS_MODULE)
    except ImportError as error:
        return {}, [f"{METRICS_MODULE} is not available ({error}); swimming metrics skipped"]
    prefix = component + "."
    available: dict[str, Any] = {key[len(prefix):]: value for key, value in arrays.items()
                                 if key.startswith(prefix)}
    available["time"] = available["t"] = arrays["time"]
    metrics, notes = {}, []
    for name, function in inspect.getmembers(module, inspect.isfunction):
        if name.startswith("_") or function.__module__ != module.__name__:
            continue
        arguments = _arguments(function, available)
        if arguments is None:
            notes.append(f"{name}: needs values that were not recorded; skipped")
            continue
        try:
            metrics[name] = _jsonable(function(**arguments))
        except (ArithmeticError, ValueError, TypeError, IndexError) as error:
            notes.append(f"{name}: {type(error).__name__}: {error}")
    return metrics, notes
