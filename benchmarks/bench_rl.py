"""Benchmark of the RL layer: the default DQN training, the env alone, and parallel envs.

Prints, from one run of this script:

* the wall time of the default training (60 episodes of 30 actions; goal: at most 5 minutes
  on this 2-core machine), its env steps per second, and the co-simulation's real-time factor
  and share of the wall time;
* the env alone under random actions: steps per second;
* with ``--n-envs N`` (N > 1), the same training over N SB3 SubprocVecEnv workers, and its
  speed-up over one env.

Not a timed test: ``python benchmarks/bench_rl.py [--episodes 60] [--n-envs 2]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from orchestration.build import DEFAULT_OUT  # noqa: E402
from rl.train import TrainConfig, make_env, train  # noqa: E402


def bench_training(config: TrainConfig, label: str) -> float:
    """Train in a temporary folder; print and return the wall time [s]."""
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        state = train(config, Path(folder) / "run").state
        wall = time.perf_counter() - started
    print(f"{label}: {state.episodes} episodes, {state.timesteps} env steps in {wall:.1f} s "
          f"({state.timesteps / wall:.0f} steps/s); co-simulation {state.simulated_time:.0f} s "
          f"simulated in {state.cosim_wall_time:.1f} s of wall time (real-time factor "
          f"{state.simulated_time / state.cosim_wall_time:.0f}, "
          f"{100 * state.cosim_wall_time / wall:.0f} % of the wall time, summed over envs)")
    return wall


def bench_env(env_kwargs: dict, steps: int) -> None:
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
    print(f"env alone: {steps} random steps in {wall:.2f} s ({steps / wall:.0f} steps/s, "
          f"{step_duration:g} simulated s each)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--n-envs", type=int, default=1,
                        help="also train over this many SubprocVecEnv workers (> 1)")
    parser.add_argument("--env-steps", type=int, default=300)
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_OUT)
    args = parser.parse_args()
    env_kwargs = {"fmu_dir": str(args.fmu_dir)}
    single = bench_training(TrainConfig(episodes=args.episodes, env_kwargs=env_kwargs),
                            "DQN training, 1 env")
    bench_env(env_kwargs, args.env_steps)
    if args.n_envs > 1:
        parallel = bench_training(
            TrainConfig(episodes=args.episodes, n_envs=args.n_envs, env_kwargs=env_kwargs),
            f"DQN training, {args.n_envs} SubprocVecEnv workers")
        print(f"speed-up of {args.n_envs} workers: {single / parallel:.2f}x")


if __name__ == "__main__":  # SubprocVecEnv starts its workers by importing this module
    main()
