"""Fig. 9(a) of the paper: the training curve of one run, or of several together."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from nacpg_cosim.rl.checkpoint import read_episodes


def plot_training_curves(runs: dict[str, Path], path: Path, reference: tuple[str, float] | None = None,
                         title: str = "DQN training on nacpg/FishSwim-v1 (Fig. 9(a))") -> Path:
    """Fig. 9(a) of each run, labelled by its key: the mean reward per action of each episode
    (solid), the best reward so far (dashed), and a ``(label, reward)`` reference line."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6, 3.5))
    axes = figure.subplots()
    for (label, run_dir), colour in zip(runs.items(), (f"C{i}" for i in range(len(runs)))):
        episodes = read_episodes(run_dir)
        axes.plot(episodes["episode"], episodes["mean_reward"], color=colour, lw=1,
                  label=f"{label}mean reward per action")
        if np.isfinite(episodes["best_reward"]).any():  # a heading run has no best gait
            axes.plot(episodes["episode"], episodes["best_reward"], color=colour, ls="--",
                      label=f"{label}best reward so far")
    if reference is not None:
        axes.axhline(reference[1], color="black", lw=0.8, ls=":", label=reference[0])
    axes.set_xlabel("episode")
    axes.set_ylabel("reward")
    axes.set_title(title)
    axes.legend(fontsize=7 if len(runs) > 1 else None)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    return path


def plot_training_curve(run_dir: Path) -> Path:
    """Fig. 9(a) of one run: ``training_curve.png`` in its folder."""
    return plot_training_curves({"": run_dir}, run_dir / "training_curve.png")
