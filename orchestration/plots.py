"""PNG plots of a run: joint angles, paths and speeds, and of a sweep (matplotlib, Agg backend).

Which plots exist depends on what was recorded: ``theta_*`` variables give joint_angles.png,
a component's ``x`` and ``y`` give path.png, ``vx``/``vy``/``u``/``v`` give speeds.png. A run
with none of these gets outputs.png with every recorded column.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nacpg_cosim.orchestration.observers import replacing

FILES = ("joint_angles.png", "path.png", "speeds.png", "outputs.png")
"""Every plot :func:`write_plots` may write."""
JOINT = re.compile(r"^theta_\d+$")
SPEEDS = ("vx", "vy", "u", "v")


def _split(name: str) -> tuple[str, str]:
    component, _, variable = name.partition(".")
    return component, variable


def _figure(title: str, xlabel: str, ylabel: str):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8, 4.5), layout="constrained")
    axes = figure.add_subplot()
    axes.set_title(title)
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    return figure, axes


DIVERGED = 1e3
"""A curve diverges when its magnitude passes this many times its reference: the larger of its own
typical magnitude and the plot's (90th percentiles of |value|). Drawn whole, it would flatten the
rest into a line (Fig. 2(d)'s Hopf CPG reaches 1e227 deg after 3 s near 20 deg); a curve large
throughout, or a step of a few times, is not divergence. The percentiles find the blow-up at the
end of a run that failed on it (under a tenth of the samples: an FMU refuses the step)."""
SHOWN = 20.0
"""The axis holds a diverging curve's values up to this many times its reference."""


@dataclass(frozen=True)
class Divergence:
    """What a time plot with diverging curves shows: the y range, and where each diverging curve
    leaves it."""

    low: float
    high: float
    leaves: dict[str, float]
    """Each diverging curve's first time past the axis [s]."""
    peak: float
    """The largest |value| of the diverging curves, off the axis."""


def _typical(magnitudes: np.ndarray) -> float:
    finite = magnitudes[np.isfinite(magnitudes)]
    return float(np.percentile(finite, 90)) if finite.size else 0.0


def divergence(time: np.ndarray, columns: Mapping[str, np.ndarray]) -> Divergence | None:
    """The axis for ``columns`` if some of them diverge (see :data:`DIVERGED`), else None: every
    other curve whole, the diverging ones up to :data:`SHOWN` times their reference."""
    magnitudes = {name: np.abs(values[~np.isnan(values)]) for name, values in columns.items()}
    typical = _typical(np.concatenate([*magnitudes.values(), np.empty(0)]))
    if typical == 0.0:
        return None
    reference = {name: max(typical, _typical(m)) for name, m in magnitudes.items()}
    diverging = [name for name, m in magnitudes.items() if m.size and m.max() > DIVERGED * reference[name]]
    if not diverging:
        return None
    shown = np.concatenate([values[np.abs(values) <= SHOWN * reference[name]] if name in diverging
                            else values[np.isfinite(values)] for name, values in columns.items()])
    leaves = {name: float(time[np.argmax(np.abs(columns[name]) > SHOWN * reference[name])]) for name in diverging}
    return Divergence(float(shown.min()), float(shown.max()), leaves,
                      max(float(magnitudes[name].max()) for name in diverging))


def _save(figure, path: Path) -> None:
    """``figure`` as ``path``, whole or not at all (an interrupt leaves no half a PNG)."""
    with replacing(path, binary=True) as handle:
        figure.savefig(handle, format="png", dpi=110)


def _time_plot(path: Path, title: str, ylabel: str, time: np.ndarray,
               columns: Mapping[str, np.ndarray], scale: float = 1.0) -> Path:
    figure, axes = _figure(title, "time [s]", ylabel)
    scaled = {name: values * scale for name, values in columns.items()}
    for name, values in scaled.items():
        axes.plot(time, values, label=name, linewidth=1.0)
    clipped = divergence(time, scaled)
    if clipped is not None:
        margin = 0.05 * (clipped.high - clipped.low) or 1.0
        axes.set_ylim(clipped.low - margin, clipped.high + margin)
        start = min(clipped.leaves.values())
        axes.axvline(start, color="black", linestyle=":", linewidth=1.0)
        unit = f" {found[1]}" if (found := re.search(r"\[(.+)\]", ylabel)) else ""
        axes.annotate(f"{', '.join(clipped.leaves)} diverge{'s' if len(clipped.leaves) == 1 else ''}: off the "
                      f"axis from t = {start:g} s, |value| up to {clipped.peak:.3g}{unit}",
                      xy=(start, 1.0), xycoords=("data", "axes fraction"), xytext=(-4, -4),
                      textcoords="offset points", ha="right", va="top", fontsize="small",
                      bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.8})
    axes.legend(fontsize="small", ncols=2, loc="lower left" if clipped else "best")
    _save(figure, path)
    return path


def write_plots(arrays: Mapping[str, np.ndarray], folder: Path) -> list[Path]:
    """Write the plots that the recorded arrays allow; return their paths."""
    time = arrays["time"]
    columns = {k: v for k, v in arrays.items() if k != "time"}
    written = []
    joints = {k: v for k, v in columns.items() if JOINT.match(_split(k)[1])}
    if joints:
        written.append(_time_plot(folder / "joint_angles.png", "Joint angles", "angle [deg]",
                                  time, joints, scale=180.0 / np.pi))
    components = sorted({_split(k)[0] for k in columns})
    paths = [c for c in components if f"{c}.x" in columns and f"{c}.y" in columns]
    if paths:
        figure, axes = _figure("Path of the head", "x [m]", "y [m]")
        for component in paths:
            axes.plot(columns[f"{component}.x"], columns[f"{component}.y"], label=component)
        axes.set_aspect("equal", adjustable="datalim")
        axes.legend(fontsize="small")
        _save(figure, folder / "path.png")
        written.append(folder / "path.png")
    speeds = {k: v for k, v in columns.items() if _split(k)[1] in SPEEDS}
    for component in components:
        if f"{component}.vx" in columns and f"{component}.vy" in columns:
            speeds[f"{component} |v|"] = np.hypot(columns[f"{component}.vx"],
                                                  columns[f"{component}.vy"])
    if speeds:
        written.append(_time_plot(folder / "speeds.png", "Speeds", "speed [m/s]", time, speeds))
    if not written and columns:
        written.append(_time_plot(folder / "outputs.png", "Recorded outputs", "value", time,
                                  columns))
    return written


def sweep_plot(path: Path, names: list[str], points: np.ndarray, metrics: Mapping[str, np.ndarray],
               grid: bool) -> Path:
    """sweep.png: for one varied variable, each metric against it (a line); for two, a heat map
    of the first metric (a scatter coloured by it for random samples); for more, the first
    metric against each variable. Failed points are NaN: gaps."""
    label, values = next(iter(metrics.items()))
    if len(names) == 1:
        figure, axes = _figure(f"Sweep of {names[0]}", names[0], ", ".join(metrics))
        order = np.argsort(points[:, 0])
        for name, column in metrics.items():
            axes.plot(points[order, 0], column[order], marker="o", markersize=3, label=name)
        axes.legend(fontsize="small")
    elif len(names) == 2:
        figure, axes = _figure(f"{label} over {names[0]} and {names[1]}", names[0], names[1])
        if grid:
            xs, ys = np.unique(points[:, 0]), np.unique(points[:, 1])
            image = np.full((len(ys), len(xs)), np.nan)
            image[np.searchsorted(ys, points[:, 1]), np.searchsorted(xs, points[:, 0])] = values
            shown = axes.pcolormesh(xs, ys, image, shading="nearest", cmap="viridis")
        else:
            shown = axes.scatter(points[:, 0], points[:, 1], c=values, s=12, cmap="viridis")
        figure.colorbar(shown, ax=axes, label=label)
    else:
        from matplotlib.figure import Figure

        columns = min(len(names), 4)
        rows = -(-len(names) // columns)
        figure = Figure(figsize=(3.2 * columns, 2.8 * rows), layout="constrained")
        for k, name in enumerate(names):
            axes = figure.add_subplot(rows, columns, k + 1)
            axes.scatter(points[:, k], values, s=4, alpha=0.6)
            axes.set_xlabel(name)
            axes.set_ylabel(label)
            axes.grid(True, alpha=0.3)
    _save(figure, path)
    return path


def pareto_plot(path: Path, names: tuple[str, str], up: np.ndarray, down: np.ndarray, front: np.ndarray) -> Path:
    """pareto.png: the maximized objective (``names[0]``, a fish's mean speed) against the minimized
    one (``names[1]``, its V_range), the non-dominated points marked and joined."""
    figure, axes = _figure(f"{names[0]} against {names[1]}", names[1], names[0])
    axes.scatter(down[~front], up[~front], s=8, alpha=0.5, label="points")
    order = np.argsort(down[front])
    axes.plot(down[front][order], up[front][order], color="tab:red", marker="o", markersize=4,
              drawstyle="steps-post", label=f"non-dominated ({int(front.sum())})")
    axes.legend(fontsize="small")
    _save(figure, path)
    return path
