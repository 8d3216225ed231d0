"""After training: compare the initial and optimized gaits (Fig. 9(b)), with ``gaits.gif`` of
both swimming; the online tuning is :mod:`nacpg_cosim.rl.online`."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nacpg_cosim.fish import animation as fish_animation
from nacpg_cosim.fish.outline import BodyGeometry
from nacpg_cosim.rl.checkpoint import check_gait
from nacpg_cosim.rl.config import RunError, TrainConfig, require_gait_run, swing_name
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.gait import gait_from_names, parameters_by_name
from nacpg_cosim.rl.swim import PAPER_INITIAL_GAIT

EVALUATION_WARMUP = 10.0
"""A gait is evaluated from rest after this many seconds of swimming [s] ..."""
EVALUATION_PERIODS = 10
"""... over this many whole periods (the model specification averages over 5-10 s)."""


@dataclass(frozen=True)
class GaitEvaluation:
    name: str
    parameters_deg: dict[str, float]
    speed: float
    """[m/s]"""
    lateral_swing: float
    """V_range [m/s]"""
    reward: float
    time: np.ndarray
    """Of the speed curve [s]."""
    surge_speed: np.ndarray
    """The head's forward speed u over the swim [m/s]."""
    recorded: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    """Every recorded fish output over the swim (``nacpg_cosim.rl.swim.MEASURED``), by name."""

    def summary(self) -> dict:
        """The figures, without the curve (for JSON)."""
        return {"name": self.name, "parameters_deg": self.parameters_deg, "speed": self.speed,
                "lateral_swing": self.lateral_swing, "reward": self.reward}


def evaluate_gaits(gaits: dict[str, np.ndarray], config: TrainConfig,
                   animation: Path | None = None) -> list[GaitEvaluation]:
    """Swim each gait [rad] from rest and measure it long after the start, with the run's reward;
    with ``animation``, write there a GIF of the gaits swimming side by side (:func:`animate_gaits`)."""
    env = make_env(config.env_kwargs, env_id=config.env_id, warmup_time=EVALUATION_WARMUP,
                   measure_periods=EVALUATION_PERIODS)
    try:
        evaluations = []
        for name, gait in gaits.items():
            _, info = env.reset(options={"parameters": gait})
            recorded = {key: values.copy() for key, values in env.unwrapped.swim.recorded().items()}
            evaluations.append(GaitEvaluation(
                name, parameters_by_name(info["parameters"]), info["speed"],
                info["lateral_swing"], info["reward"], recorded["time"], recorded["u"], recorded))
        if animation is not None:
            fish = env.unwrapped
            animate_gaits(evaluations, fish.swim.value, fish.swim.period, fish.swing_point_offset,
                          fish.swing_frame, animation)
        return evaluations
    finally:
        env.close()


def animate_gaits(evaluations: list[GaitEvaluation], fish_value: Callable[[str], float], period: float,
                  swing_point_offset: float, swing_frame: str, path: Path) -> Path:
    """A GIF of the evaluated gaits swimming side by side from rest, at real time, each caption
    with the time, the speed and the swing the reward reads (``swing_frame`` at
    ``swing_point_offset``) over the last gait period as the gait settles.

    ``fish_value`` gives the fish FMU's parameters by name (its body's lengths and widths).
    """
    geometry = BodyGeometry.from_scalars(fish_value)
    swims = [fish_animation.Swim.from_arrays(e.recorded["time"], e.recorded, geometry, name=e.name)
             for e in evaluations]
    frames = fish_animation.swim_frames(swims, speed_window=period, swing_point_offset=swing_point_offset,
                                        swing_frame=swing_frame)
    return fish_animation.write_gif(path, frames)


def load_run(run_dir: Path) -> tuple[TrainConfig, dict]:
    """The run's configuration and its best_parameters.json."""
    best_path = run_dir / "best_parameters.json"
    config = TrainConfig.load(run_dir / "config.json")
    require_gait_run(config, str(run_dir))
    try:
        best = json.loads(best_path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise RunError(f"{best_path}: cannot be read ({error})") from error
    if not isinstance(best, dict) or not best.get("parameters_deg"):
        raise RunError(f"{best_path}: the run recorded no best gait")
    check_gait(best["parameters_deg"], best_path)
    return config, best


def format_table(evaluations: list[GaitEvaluation], swing: str) -> str:
    """A Markdown table: the gaits and their speed, swing (named ``swing``,
    :func:`~nacpg_cosim.rl.config.swing_name`) and reward, with changes."""
    first = evaluations[0]
    lines = [f"| gait | A_1..A_4 [deg] | dphi_1..dphi_3 [deg] | speed [m/s] | {swing} [m/s] | reward |",
             "|---|---|---|---|---|---|"]
    for e in evaluations:
        degrees = [round(v, 1) for v in e.parameters_deg.values()]
        change = "" if e is first else (f" ({100 * (e.speed / first.speed - 1):+.1f} %)",
                                        f" ({100 * (e.lateral_swing / first.lateral_swing - 1):+.1f} %)")
        speed_change, swing_change = change or ("", "")
        lines.append(f"| {e.name} | {degrees[:4]} | {degrees[4:]} | {e.speed:.4f}{speed_change} "
                     f"| {e.lateral_swing:.4f}{swing_change} | {e.reward:.3f} |")
    return "\n".join(lines)


def plot_speed_curves(evaluations: list[GaitEvaluation], swing: str, path: Path) -> Path:
    """Fig. 9(b): the forward speed of each gait from rest."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6, 3.5))
    axes = figure.subplots()
    for e, colour in zip(evaluations, ("tab:blue", "tab:red", "tab:green", "tab:purple")):
        axes.plot(e.time, e.surge_speed, color=colour, lw=1,
                  label=f"{e.name}: {e.speed:.3f} m/s, {swing} {e.lateral_swing:.3f} m/s")
    axes.set_xlabel("time [s]")
    axes.set_ylabel("forward speed u [m/s]")
    axes.set_title("Initial and optimized gaits (Fig. 9(b))")
    axes.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    return path


def evaluate_run(run_dir: Path, animation: bool = True) -> tuple[list[GaitEvaluation], str]:
    """Write evaluation.json, speed_curves.png and (with ``animation``) gaits.gif into the run;
    return the table too."""
    config, best = load_run(run_dir)
    initial = config.env_kwargs.get("initial_parameters", PAPER_INITIAL_GAIT)
    evaluations = evaluate_gaits({"initial": np.asarray(initial),
                                  "DQN": gait_from_names(best["parameters_deg"])},
                                 config, animation=run_dir / "gaits.gif" if animation else None)
    swing = swing_name(config.env_id, config.env_kwargs)
    table = format_table(evaluations, swing)
    (run_dir / "evaluation.json").write_text(json.dumps([e.summary() for e in evaluations],
                                                        indent=1))
    plot_speed_curves(evaluations, swing, run_dir / "speed_curves.png")
    return evaluations, table
