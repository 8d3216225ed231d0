"""The DQN's best gaits of Fig. 9 on this fish: speed, head-frame sway and world-frame swing
against the initial gait, per seed, with the mean and the spread.

Each run folder's best gait (``best_parameters.json``) and the paper's initial gait are swum
from rest as the env's reset does (5 s, then two periods: ``rl.landscape.measure_gaits``) and
read in both frames at the head's centre of mass, so that every row is measured the same way,
whatever reward trained it. Commands, with the venv active (``. .venv/bin/activate``; the default env, five seeds;
the literal reading, seed 0):

    cpg-rl train --seeds 0-4 --out results/dqn-v1
    cpg-rl train --seed 0 --out results/dqn-v0 --env swing_frame=world --env swing_scale=1 \\
        --env speed_floor=0 --env prior=false
    python benchmarks/fig9_dqn.py results/dqn-v1/seed-* --literal results/dqn-v0

``--seeds 10-29 --out results/dqn-v1`` measures ``results/dqn-v1/seed-S`` for those seeds, and
first trains the default there (``cpg-rl train --seeds``) for each seed it lacks:

    python benchmarks/fig9_dqn.py --seeds 10-29 --out results/dqn-v1 [--workers 2]

Trainings, polishes and swims run on the engine (``--workers``). After the table come the
distribution of the changes (min, 5th percentile, median) and the count of runs slower than the
initial gait or with more head-frame sway. ``--polish`` measures each default run's training
best after the final polish, as ``cpg-rl train`` now makes it (``rl.polish.polish_run``), without
changing the folders: the figures of the polish from run folders trained before it, e.g.

    python benchmarks/fig9_dqn.py --seeds 100-199 --out results/dqn-v1-before --polish

``--before-polish`` measures the training's own best of runs trained with the polish (what the
default made before it), so that one training per seed gives both sides.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.rl.cli import seed_list
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.gait import gait_from_names
from nacpg_cosim.rl.landscape import Fish, measure_on_engine
from nacpg_cosim.rl.polish import polish_run, training_best_deg
from nacpg_cosim.rl.seeds import seed_dir, train_seeds
from nacpg_cosim.rl.swim import PAPER_INITIAL_GAIT, SwingDefinition

FISH = Fish(definitions=(SwingDefinition("head"), SwingDefinition("world")))
"""Speed, then head-frame sway and world-frame swing, both at the centre of mass."""
COLUMNS = ("speed", "head-frame sway", "world-frame swing")
THIN_MARGIN = 2.0
"""A speed gain below this [%] is counted as thin."""


def gait_by_degrees(degrees: dict[str, float]) -> tuple[np.ndarray, list[float]]:
    return gait_from_names(degrees), [round(v, 1) for v in degrees.values()]


def best_gait(run_dir: Path, training: bool = False) -> tuple[np.ndarray, list[float]]:
    """The run's best gait; with ``training``, the training's own best (before the final polish)."""
    if training:
        return gait_by_degrees(training_best_deg(run_dir))
    return gait_by_degrees(json.loads((run_dir / "best_parameters.json").read_text())["parameters_deg"])


def finished(run_dir: Path) -> bool:
    """Whether the run's best gait is of all its episodes (a checkpoint's is of those so far)."""
    try:
        best = json.loads((run_dir / "best_parameters.json").read_text())
        return best["episodes"] >= TrainConfig.load(run_dir / "config.json").episodes
    except (OSError, ValueError, KeyError):
        return False


def print_distribution(default: np.ndarray) -> None:
    """Of the default runs' changes [%]: min, 5th percentile and median of each column, and the
    count of runs slower than the initial gait, or with more head-frame sway."""
    for name, column in zip(COLUMNS, default.T):
        low, fifth, median = np.min(column), np.percentile(column, 5), np.median(column)
        print(f"{name}: min {low:+.1f} %, 5th percentile {fifth:+.1f} %, median {median:+.1f} %")
    slower, swaying = np.sum(default[:, 0] <= 0), np.sum(default[:, 1] >= 0)
    print(f"slower than the initial gait: {slower} of {len(default)}; with more head-frame sway: "
          f"{swaying} of {len(default)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="*", metavar="RUN_DIR",
                        help="run folders of the default env (e.g. one per seed)")
    parser.add_argument("--literal", type=Path, action="append", default=[], metavar="RUN_DIR",
                        help="run folders trained under the literal reading (v0)")
    parser.add_argument("--seeds", type=seed_list, default=[], metavar="LIST",
                        help="with --out: the runs OUT/seed-S of these seeds (0-4, 0,2,5 or 0-2,7), "
                             "the default trained for each one missing")
    parser.add_argument("--out", type=Path, metavar="DIR", help="the folder of --seeds")
    parser.add_argument("--workers", type=int, default=2,
                        help="engine workers: trainings, polishes and swims at once")
    parser.add_argument("--polish", action="store_true",
                        help="measure each default run's training best after the final polish, "
                             "as cpg-rl train makes it now (the folders are not changed)")
    parser.add_argument("--before-polish", action="store_true",
                        help="measure each run's training best, before the final polish (the gait "
                             "cpg-rl train made before it polished, for runs trained with the polish)")
    args = parser.parse_args(argv)
    if args.polish and args.before_polish:
        parser.error("--polish and --before-polish exclude each other")
    if bool(args.seeds) != (args.out is not None):
        parser.error("--seeds and --out go together")
    if not (args.runs or args.seeds):
        parser.error("give run folders, or --seeds with --out")
    seed_runs = [seed_dir(args.out, seed) for seed in args.seeds]
    cut_short = [run.name for run in seed_runs if run.exists() and not finished(run)]
    if cut_short:
        parser.error(f"{', '.join(cut_short)} in {args.out}: trainings cut short; remove them to "
                     "train them again, or finish each with cpg-rl train --resume RUN_DIR")
    missing = [seed for seed, run in zip(args.seeds, seed_runs) if not run.exists()]
    if missing:
        train_seeds(TrainConfig(), missing, args.out, args.workers)
    runs = ([(run, "default") for run in args.runs + seed_runs]
            + [(run, "literal") for run in args.literal])
    gaits = [best_gait(run, training=args.before_polish) for run, _ in runs]
    with Engine(workers=args.workers) as engine:
        if args.polish:
            defaults = [index for index, (_, reading) in enumerate(runs) if reading == "default"]
            polished = dict(engine.map(polish_run, [runs[index][0] for index in defaults]))
            for position, index in enumerate(defaults):
                gaits[index] = gait_by_degrees(polished[position].summary()["best"]["parameters_deg"])
            moves = [polished[position].moves for position in range(len(defaults))]
            print(f"polished: {sum(m > 0 for m in moves)} of {len(defaults)} default runs moved "
                  f"(at most {max(moves, default=0)} moves)\n")
        rows = measure_on_engine(engine, FISH, [np.array(PAPER_INITIAL_GAIT)] + [g for g, _ in gaits])
    initial, changes = rows[0], 100 * (rows[1:] / rows[0] - 1.0)
    print(f"initial gait: {initial[0]:.3f} m/s, head-frame sway {initial[1]:.4f} m/s, "
          f"world-frame swing {initial[2]:.4f} m/s (centre of mass)\n")
    print("| run | reading | A [deg] | dphi [deg] | " + " | ".join(COLUMNS) + " |")
    print("|---|---|---|---|---|---|---|")
    for (run, reading), (_, degrees), row, change in zip(runs, gaits, rows[1:], changes):
        cells = [f"{value:.3f} m/s ({delta:+.1f} %)" for value, delta in zip(row, change)]
        print(f"| {run.name} | {reading} | {degrees[:4]} | {degrees[4:]} | " + " | ".join(cells) + " |")
    default = changes[[reading == "default" for _, reading in runs]]
    if len(default) > 1:
        mean, spread = default.mean(axis=0), default.std(axis=0, ddof=1)
        cells = [f"{m:+.1f} +/- {s:.1f} % ({lo:+.1f} to {hi:+.1f})"
                 for m, s, lo, hi in zip(mean, spread, default.min(axis=0), default.max(axis=0))]
        print(f"| mean +/- std (min to max), {len(default)} runs | default | | | " + " | ".join(cells) + " |")
        both = np.sum((default[:, 0] > 0) & (default[:, 1] < 0))
        thin = np.sum(default[:, 0] < THIN_MARGIN)
        print(f"\nfaster with less head-frame sway: {both} of {len(default)} default runs; "
              f"less than {THIN_MARGIN:g} % faster: {thin}")
        print_distribution(default)
    return 0


if __name__ == "__main__":
    end_process(main())
