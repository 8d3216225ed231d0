"""Benchmark of the RL layer: the default DQN training, the env alone, parallel envs, the engine.

Prints, from one run of this script, for each flavour of the FMUs (``--flavour``: the native C
FMUs of the default scenario, the pythonfmu ones, or both, pythonfmu first):

* the wall time of the default training (180 episodes of 30 actions, then the final polish of
  its best gait; goal: at most 120 s on this 2-core machine), the polish's part of it, its env
  steps per second, and the co-simulation's real-time factor
  and share of the wall time;
* the env alone under random actions: steps per second;
* with ``--n-envs N`` (N > 1), the same training over N SB3 SubprocVecEnv workers, and its
  speed-up over one env;

and with both flavours the speed-up of the native training over the pythonfmu one. With
``--engine-workers N`` (native FMUs), random search and CMA-ES at
``--baseline-budget`` simulated seconds on the engine with 1 and with N workers (after a warm-up
in which every worker loads its env), their speed-up, and that the results are equal. The
pythonfmu flavour runs the env on a copy of its default scenario
(``nacpg_cosim.rl.swim.DEFAULT_SCENARIO``) whose components name ``python/NACPG`` and ``python/RoboticFish``.

Not a timed test; with the venv active (``. .venv/bin/activate``):
``python benchmarks/bench_rl.py [--flavour native|python|both] [--episodes 180]
[--n-envs 2] [--engine-workers 2 [--baseline-budget 7627]]``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import yaml

from nacpg_cosim.components.build import fmu_folder
from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.rl.baseline import PARALLEL_METHODS, run_baseline
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.swim import DEFAULT_SCENARIO
from nacpg_cosim.rl.train import train

FLAVOURS = ("python", "native")
"""The flavours measured, in the order they run."""


def python_scenario(folder: Path) -> Path:
    """A copy of the env's default scenario on the pythonfmu flavour of its built-in FMUs."""
    scenario = yaml.safe_load(DEFAULT_SCENARIO.read_text())
    for component in scenario["components"].values():
        component["fmu"] = f"python/{component['fmu']}"
    path = folder / f"python-{DEFAULT_SCENARIO.name}"
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    return path


def bench_training(config: TrainConfig, label: str) -> float:
    """Train in a temporary folder; print and return the wall time [s], the final polish
    included (printed apart: the training before it is the one without it, bit for bit)."""
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        result = train(config, Path(folder) / "run")
        wall = time.perf_counter() - started
    state, polish = result.state, result.polish
    print(f"{label}: {state.episodes} episodes, {state.timesteps} env steps in {wall:.1f} s "
          f"({state.timesteps / wall:.0f} steps/s; goal <= 120 s); co-simulation "
          f"{state.simulated_time:.0f} s simulated in {state.cosim_wall_time:.1f} s of wall time "
          f"(real-time factor {state.simulated_time / state.cosim_wall_time:.0f}, "
          f"{100 * state.cosim_wall_time / wall:.0f} % of the wall time, summed over envs)")
    if polish is not None:
        print(f"{label}: of which the final polish ({config.polish_rounds} moves at most): "
              f"{polish.moves} moves, {polish.swims} gaits swum from rest, "
              f"{polish.simulated_time:.0f} s simulated in {polish.wall_time:.1f} s; the training "
              f"without it {wall - polish.wall_time:.1f} s")
    return wall


def bench_env(env_kwargs: dict, steps: int, label: str) -> None:
    """Random actions on the env alone (auto-reset at the episode end)."""
    env = make_env(env_kwargs)
    try:
        env.reset(seed=0)
        env.action_space.seed(0)
        started = time.perf_counter()
        for _ in range(steps):
            *_, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        wall = time.perf_counter() - started
        step_duration = env.unwrapped.step_duration
    finally:
        env.close()
    print(f"{label}: {steps} random steps in {wall:.2f} s ({steps / wall:.0f} steps/s, "
          f"{step_duration:g} simulated s each)")


def bench_flavour(flavour: str, args: argparse.Namespace, scratch: Path) -> float:
    """Every measurement of one flavour; returns the wall time of the 1-env training [s]."""
    env_kwargs = {"fmu_dir": str(args.fmu_dir)}
    if flavour == "python":
        env_kwargs["scenario"] = str(python_scenario(scratch))
    single = bench_training(TrainConfig(episodes=args.episodes, env_kwargs=env_kwargs),
                            f"{flavour}: DQN training, 1 env")
    bench_env(env_kwargs, args.env_steps, f"{flavour}: env alone")
    if args.n_envs > 1:
        parallel = bench_training(
            TrainConfig(episodes=args.episodes, n_envs=args.n_envs, env_kwargs=env_kwargs),
            f"{flavour}: DQN training, {args.n_envs} SubprocVecEnv workers")
        print(f"{flavour}: speed-up of {args.n_envs} workers: {single / parallel:.2f}x")
    return single


def bench_baselines(env_kwargs: dict, budget: float, workers: int) -> None:
    """Random search and CMA-ES on 1 and ``workers`` engine workers: wall times, speed-ups."""
    config = TrainConfig(env_kwargs=env_kwargs)
    results = {}
    for count in (1, workers):
        with Engine(workers=count) as engine:
            run_baseline("random", 70.0, 0, config, engine)  # 10 gaits: each worker loads its env
            for method in PARALLEL_METHODS:
                result = results[method, count] = run_baseline(method, budget, 0, config, engine)
                print(f"{method} on {count} engine workers: {result.evaluations} gaits, "
                      f"{result.simulated_time:.0f} s simulated in {result.wall_time:.1f} s "
                      f"({result.evaluations / result.wall_time:.0f} gaits/s); best reward "
                      f"{result.best_reward:.3f}")
    for method in PARALLEL_METHODS:
        one, many = results[method, 1], results[method, workers]
        print(f"{method}: speed-up of {workers} engine workers: "
              f"{one.wall_time / many.wall_time:.2f}x; same result: "
              f"{one.best_reward == many.best_reward and one.evaluations == many.evaluations}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--flavour", choices=("native", "python", "both"), default="both")
    parser.add_argument("--episodes", type=int, default=TrainConfig().episodes)
    parser.add_argument("--n-envs", type=int, default=1,
                        help="also train over this many SubprocVecEnv workers (> 1)")
    parser.add_argument("--env-steps", type=int, default=300)
    parser.add_argument("--engine-workers", type=int, default=0,
                        help="also run the baselines on 1 and this many engine workers (> 1)")
    parser.add_argument("--baseline-budget", type=float, default=7627.0,
                        help="simulated seconds per baseline (default: one DQN run's)")
    parser.add_argument("--fmu-dir", type=Path)
    args = parser.parse_args()
    args.fmu_dir = fmu_folder(args.fmu_dir)  # the per-user cache by default, as orchestrate run
    flavours = FLAVOURS if args.flavour == "both" else (args.flavour,)
    with tempfile.TemporaryDirectory(prefix="bench_rl_") as scratch:
        walls = {flavour: bench_flavour(flavour, args, Path(scratch)) for flavour in flavours}
    if len(walls) == 2:
        print(f"default training wall time: pythonfmu {walls['python']:.1f} s, native "
              f"{walls['native']:.1f} s: native {walls['python'] / walls['native']:.2f}x faster")
    if args.engine_workers > 1:
        bench_baselines({"fmu_dir": str(args.fmu_dir)}, args.baseline_budget, args.engine_workers)


if __name__ == "__main__":  # SubprocVecEnv starts its workers by importing this module
    main()
    end_process(0)  # pythonfmu's FMUs can crash an exiting interpreter
