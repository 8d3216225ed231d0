"""DQN on nacpg/FishHeading-v0: trained on five seeds, then evaluated greedily on held-out heading
commands against the PI heading controller and the zero-action baseline.

Each seed S trains as ``cpg-rl train --env-id nacpg/FishHeading-v0 --episodes E --seed S --out
OUT/seed-S`` does (the default DQN; commands drawn uniformly in training), a training per worker
of the engine; a seed whose run folder holds a finished training is not trained again. Each
trained agent, greedy, the zero-action baseline (b = h_a = 0 throughout: the fish swims
straight on) and the PI controller of scenarios/heading-step.yaml (HeadingController.fmu
setting b of every joint, its default gains; it holds 0 through the warm-up, then is given the
command relative to the heading it then averages) swim each held-out command (+30, -30, +90,
-90 and 180 deg) for an episode from rest, sampled at the same times. Per command: the RMS
heading error over the episode's steps (the heading averaged over each step's gait period, the
start included) and over its last :data:`HOLD` seconds (how well the course is held), the time
to within 5 deg (``heading.metrics``, on those headings), and the speed kept (the mean speed
along the path over the straight gait's). It prints a table per seed, whether each seed beats
the baseline's RMS error on every command, the seeds' figures per command together beside the
PI controller's, and writes docs/figures/heading-rl.png (the headings of every seed, of the PI
controller and of the baseline). With the venv active (``. .venv/bin/activate``):

    python benchmarks/heading_rl.py [--seeds 0-4] [--episodes 150] [--workers 2] [--out results/heading-rl]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from functools import partial
from pathlib import Path

import numpy as np

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.fish import metrics
from nacpg_cosim.heading.metrics import rms_heading_error, time_to_within
from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.orchestration.scenario_file import load_scenario
from nacpg_cosim.rl import HEADING_ENV_ID
from nacpg_cosim.rl.checkpoint import CHECKPOINT, load_state
from nacpg_cosim.rl.cli import seed_list
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.online import trained_agent
from nacpg_cosim.rl.train import train

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "figures" / "heading-rl.png"
PI_SCENARIO = ROOT / "scenarios" / "heading-step.yaml"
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


def swim_pi(command: float, env) -> dict[str, np.ndarray]:
    """The PI controller's episode on ``command`` [rad], timed as one of ``env``: from rest, the
    command given when the env's reset ends, relative to the heading averaged then; the heading
    (its ``psi_mean``) and the speed along the path over each step's period after."""
    scenario = dataclasses.replace(load_scenario(PI_SCENARIO), events=())
    period, steps, start = env.unwrapped.step_duration, env.spec.max_episode_steps, env.unwrapped.reset_duration
    execution = Execution.from_scenario(scenario.with_overrides(stop_time=start + steps * period), BuiltinLocator())
    try:
        execution.run_until(start)
        heading = execution.variable("controller.psi_mean").get()
        execution.set_values({"controller.psi_cmd": heading + command})
        execution.run()
        arrays = execution.recorder.arrays()
    finally:
        execution.close()
    times = start + period * np.arange(steps + 1)
    rows = np.searchsorted(arrays["time"], times - 1e-9)
    t, x, y, psi = (arrays[name] for name in ("time", "fish.x", "fish.y", "fish.psi"))
    speed = [metrics.path_speed(t[rows[k - 1]:rows[k] + 1], x[rows[k - 1]:rows[k] + 1], y[rows[k - 1]:rows[k] + 1],
                                psi[rows[k - 1]:rows[k] + 1], period, times[k - 1]) for k in range(1, steps + 1)]
    return {"time": times - start, "heading": arrays["controller.psi_mean"][rows] - heading,
            "speed": np.array([math.nan, *speed])}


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


def print_table(title: str, sides: dict[str, dict[float, dict]]) -> None:
    """A row per command: each side's figures (``sides[name][degrees]``), side by side."""
    print(f"\n{title}")
    print(f"{'':>8} | " + " | ".join(f"{name:<39}" for name in sides))
    print(f"{'command':>8} | " + " | ".join(" ".join(f"{label:>9}" for _, label, _ in COLUMNS) for _ in sides))
    print(f"{'deg':>8} | " + " | ".join(" ".join(f"{unit:>9}" for *_, unit in COLUMNS) for _ in sides))
    for degrees in COMMANDS_DEG:
        print(f"{degrees:+8.0f} | " + " | ".join(" ".join(f"{side[degrees][key]:9.1f}" for key, *_ in COLUMNS)
                                                 for side in sides.values()))


def side(results: dict, name: str) -> dict[float, dict]:
    """``name``'s figures by command."""
    return {degrees: results[name, degrees] for degrees in COMMANDS_DEG}


def beats_baseline(results: dict) -> bool:
    """Whether the agent's RMS error is below the baseline's on every command."""
    return all(results["agent", d]["rms"] < results["baseline", d]["rms"] for d in COMMANDS_DEG)


def seeds_together(by_seed: dict[int, dict], name: str) -> dict[float, dict]:
    """``name``'s figures per command over the seeds: the mean of each, the time to within 5 deg
    the median (a seed that never gets there counts as infinite)."""
    rows = {}
    for degrees in COMMANDS_DEG:
        figures_of = [results[name, degrees] for results in by_seed.values()]
        rows[degrees] = {key: float(np.median([f[key] for f in figures_of]) if key == "within"
                                    else np.mean([f[key] for f in figures_of])) for key, *_ in COLUMNS}
    return rows


def pi_controller(config: TrainConfig) -> tuple[dict, dict]:
    """The PI controller's episodes and figures on each command, by degrees, timed as the env's."""
    env = make_env(config.env_kwargs, env_id=HEADING_ENV_ID)
    try:
        episodes = {degrees: swim_pi(math.radians(degrees), env) for degrees in COMMANDS_DEG}
        reference = env.unwrapped.reference_speed
    finally:
        env.close()
    return episodes, {degrees: figures(swum, math.radians(degrees), reference) for degrees, swum in episodes.items()}


def plot(episodes: dict[int, dict], pi: dict[float, dict], path: Path) -> None:
    """The heading against time on each command: every seed's agent, the PI controller and the
    baseline."""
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
        axis.plot(pi[degrees]["time"], np.degrees(pi[degrees]["heading"]), color="black", linewidth=1.2,
                  label="PI controller" if index == 0 else None)
        baseline = next(iter(episodes.values()))["baseline", degrees]
        axis.plot(baseline["time"], np.degrees(baseline["heading"]), color="grey", linestyle="--", linewidth=1,
                  label="zero action (every command)" if index == 0 else None)
    axis.set_xlabel("time after the reset's warm-up [s]")
    axis.set_ylabel("heading [deg]")
    axis.set_title(f"DQN on {HEADING_ENV_ID}, {len(episodes)} seeds, and the PI controller: held-out commands (dotted)",
                   fontsize=10)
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
        print_table(f"seed {config.seed}", {"DQN": side(results, "agent"), "zero action": side(results, "baseline")})
    pi_episodes, pi_figures = pi_controller(configs[0])
    print_table(f"{len(configs)} seeds: means (to 5 deg: the median); the PI controller",
                {"DQN": seeds_together(by_seed, "agent"), "PI controller": pi_figures,
                 "zero action": seeds_together(by_seed, "baseline")})
    wins = sum(map(beats_baseline, by_seed.values()))
    print(f"\nthe agent's RMS heading error is below the zero-action baseline's on every held-out command "
          f"for {wins} of {len(configs)} seeds")
    plot(episodes, pi_episodes, args.figure)
    print(f"wrote {args.figure}")
    end_process(0)


if __name__ == "__main__":
    main()
