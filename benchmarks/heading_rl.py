"""DQN on nacpg/FishHeading-v0: trained on five seeds, then evaluated greedily on held-out heading
commands against the zero-action baseline.

Each seed S trains as ``cpg-rl train --env-id nacpg/FishHeading-v0 --episodes E --seed S --out
OUT/seed-S`` does (the default DQN; commands drawn uniformly in training), a training per worker
of the engine; a seed whose run folder holds a finished training is not trained again. Each
trained agent, greedy, and the zero-action baseline (b = h_a = 0 throughout: the fish swims
straight on) then swim each held-out command (+30, -30, +90, -90 and 180 deg) for an episode
from rest. Per command: the RMS heading error over the episode's steps (the heading averaged
over each step's gait period, the start included) and over its last :data:`HOLD` seconds (how
well the course is held), the time to within 5 deg (``heading.metrics``, on those headings), and
the speed kept (the mean speed along the path over the straight gait's). It prints a table per
seed, whether each seed beats the baseline's RMS error on every command, the seeds' figures per
command together, and writes docs/figures/heading-rl.png (the headings of every seed and of the
baseline). With the venv active (``. .venv/bin/activate``):

    python benchmarks/heading_rl.py [--seeds 0-4] [--episodes 150] [--workers 2] [--out results/heading-rl]
"""

from __future__ import annotations

import argparse
import math
import time
from functools import partial
from pathlib import Path

import numpy as np

from nacpg_cosim.heading.metrics import rms_heading_error, time_to_within
from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.rl import HEADING_ENV_ID
from nacpg_cosim.rl.checkpoint import CHECKPOINT, load_state
from nacpg_cosim.rl.cli import seed_list
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.online import trained_agent
from nacpg_cosim.rl.train import train

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "figures" / "heading-rl.png"
COMMANDS_DEG = (30.0, -30.0, 90.0, -90.0, 180.0)
"""The held-out commands: training draws its commands uniformly, never these on purpose."""
NOOP = 0
HOLD = 10.0
"""The last seconds of an episode over which the held course's RMS error is taken [s]."""


def train_seed(out: Path, config: TrainConfig) -> float:
    """An engine task: train ``config`` into ``out/seed-S`` unless it is there; its wall seconds."""
    run_dir = out / f"seed-{config.seed}"
    try:
        state = load_state(run_dir)
        if state.episodes >= config.episodes:
            return state.wall_time
    except (OSError, ValueError):
        pass
    return train(config, run_dir, force=True).state.wall_time


def swim_command(env, command: float, policy) -> dict[str, np.ndarray]:
    """An episode from rest on ``command`` [rad] with ``policy(observation) -> action``: the
    time, heading and speed of each step, the reset's included."""
    observation, info = env.reset(options={"heading": command})
    rows = [info]
    truncated = False
    while not truncated:
        observation, _, _, truncated, info = env.step(policy(observation))
        rows.append(info)
    return {name: np.array([row[name] for row in rows]) for name in ("time", "heading", "speed")}


def figures(swum: dict[str, np.ndarray], command: float, reference_speed: float) -> dict[str, float]:
    """RMS heading error [deg], over the last :data:`HOLD` seconds too, time to within 5 deg [s],
    speed kept [%] of one episode."""
    commands = np.full_like(swum["time"], command)
    return {"rms": math.degrees(rms_heading_error(swum["time"], swum["heading"], commands)),
            "hold": math.degrees(rms_heading_error(swum["time"], swum["heading"], commands,
                                                   since=swum["time"][-1] - HOLD)),
            "within": time_to_within(swum["time"], swum["heading"], commands, since=0.0),
            "kept": 100 * float(np.mean(swum["speed"][1:])) / reference_speed}


def evaluate(run_dir: Path, config: TrainConfig) -> tuple[dict, dict]:
    """The greedy agent's and the baseline's episodes and figures on each command, by degrees."""
    env = make_env(config.env_kwargs, env_id=HEADING_ENV_ID)
    try:
        model = trained_agent(config, run_dir / CHECKPOINT, env)
        reference = env.unwrapped.reference_speed
        policies = {"agent": lambda observation: int(model.predict(observation, deterministic=True)[0]),
                    "baseline": lambda observation: NOOP}
        episodes = {(name, degrees): swim_command(env, math.radians(degrees), policy)
                    for name, policy in policies.items() for degrees in COMMANDS_DEG}
    finally:
        env.close()
    return episodes, {key: figures(swum, math.radians(key[1]), reference) for key, swum in episodes.items()}


COLUMNS = (("rms", "RMS error", "deg"), ("hold", "last 10 s", "deg"), ("within", "to 5 deg", "s"),
           ("kept", "speed", "%"))


def print_table(title: str, rows: dict[float, tuple[dict, dict]]) -> None:
    """A row per command: the agent's figures, then the baseline's."""
    print(f"\n{title}")
    print(f"{'command':>8} | " + " ".join(f"{name:>9}" for _, name, _ in COLUMNS) + " | baseline: "
          + " ".join(f"{name:>9}" for _, name, _ in COLUMNS))
    print(f"{'deg':>8} | " + " ".join(f"{unit:>9}" for *_, unit in COLUMNS) + " | " + " " * 10
          + " ".join(f"{unit:>9}" for *_, unit in COLUMNS))
    for degrees, (agent, baseline) in rows.items():
        print(f"{degrees:+8.0f} | " + " ".join(f"{agent[key]:9.1f}" for key, *_ in COLUMNS) + " | " + " " * 10
              + " ".join(f"{baseline[key]:9.1f}" for key, *_ in COLUMNS))


def beats_baseline(results: dict) -> bool:
    """Whether the agent's RMS error is below the baseline's on every command."""
    return all(results["agent", d]["rms"] < results["baseline", d]["rms"] for d in COMMANDS_DEG)


def seeds_together(by_seed: dict[int, dict]) -> dict[float, tuple[dict, dict]]:
    """Per command, over the seeds: the mean of each figure, the time to within 5 deg the median
    (a seed that never gets there counts as infinite)."""
    rows = {}
    for degrees in COMMANDS_DEG:
        sides = []
        for name in ("agent", "baseline"):
            figures_of = [results[name, degrees] for results in by_seed.values()]
            sides.append({key: float(np.median([f[key] for f in figures_of]) if key == "within"
                                     else np.mean([f[key] for f in figures_of])) for key, *_ in COLUMNS})
        rows[degrees] = tuple(sides)
    return rows


def plot(episodes: dict[int, dict], path: Path) -> None:
    """The heading against time on each command: every seed's agent, and the baseline."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(8, 4.5))
    for index, degrees in enumerate(COMMANDS_DEG):
        colour = f"C{index}"
        axis.axhline(degrees, color=colour, linewidth=0.8, linestyle=":")
        for seed, swum in episodes.items():
            agent = swum["agent", degrees]
            axis.plot(agent["time"], np.degrees(agent["heading"]), color=colour, linewidth=1,
                      label=f"{degrees:+.0f} deg" if seed == min(episodes) else None)
        baseline = next(iter(episodes.values()))["baseline", degrees]
        axis.plot(baseline["time"], np.degrees(baseline["heading"]), color="grey", linestyle="--", linewidth=1,
                  label="zero action (every command)" if index == 0 else None)
    axis.set_xlabel("time after the reset's warm-up [s]")
    axis.set_ylabel("heading [deg]")
    axis.set_title(f"DQN on {HEADING_ENV_ID}: held-out commands (dotted), {len(episodes)} seeds")
    axis.legend(fontsize=8, ncol=3)
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=seed_list, default=seed_list("0-4"))
    parser.add_argument("--episodes", type=int, default=150, help="of each training")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("results") / "heading-rl")
    parser.add_argument("--figure", type=Path, default=FIGURE)
    args = parser.parse_args()
    configs = [TrainConfig(env_id=HEADING_ENV_ID, episodes=args.episodes, seed=seed) for seed in args.seeds]
    started = time.perf_counter()
    with Engine(workers=args.workers) as engine:
        walls = dict(engine.map(partial(train_seed, args.out), configs))
    print(f"{len(configs)} trainings of {args.episodes} episodes on {args.workers} workers in "
          f"{time.perf_counter() - started:.0f} s (each {min(walls.values()):.0f}-{max(walls.values()):.0f} s)")
    episodes, by_seed = {}, {}
    for config in configs:
        episodes[config.seed], results = evaluate(args.out / f"seed-{config.seed}", config)
        by_seed[config.seed] = results
        print_table(f"seed {config.seed}", {d: (results["agent", d], results["baseline", d]) for d in COMMANDS_DEG})
    print_table(f"{len(configs)} seeds: means (to 5 deg: the median)", seeds_together(by_seed))
    wins = sum(map(beats_baseline, by_seed.values()))
    print(f"\nthe agent's RMS heading error is below the zero-action baseline's on every held-out command "
          f"for {wins} of {len(configs)} seeds")
    plot(episodes, args.figure)
    print(f"wrote {args.figure}")
    end_process(0)


if __name__ == "__main__":
    main()
