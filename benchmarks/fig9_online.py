"""Online tuning (the paper's section 4.2, second half) on a changed fish: what the trained agent,
greedy, reaches within 30 actions from the gait it was trained for, with its network fixed or
learning as it swims, against CMA-ES re-tuned on that fish with the same reward.

For each fish (the default one, a 20 % heavier head, 20 % more drag on head and body) and each
agent (a training run folder):

* ``start``: the reward of the run's best gait on that fish, as the online swim starts on it;
* ``online``: the best reward of the swim's 30 actions (``cpg-rl optimize --actions 30 --fish
  ... --gradient-steps N``, epsilon 0): with N = 0 the agent as trained, greedy; with N >= 1 it
  learns as it swims, N gradient steps after each action;
* ``last``: the reward of the gait the swim ends on (where a fish tuned online is left);
* ``CMA-ES``: the best reward CMA-ES finds on that fish for the default training's simulated
  seconds (``cpg-rl baseline --method cma --env fish_values=...``);
* ``of the gain``: (online - start) / (CMA-ES - start), the goal being at least one half; and
  ``from the initial gait``: the same, counted from the reward of the paper's initial gait on
  that fish (what the trained gait already brings).

Every reward is that fish's own (its paper scale and speed floor measured on it). Command
(about 2 minutes on 2 shared cores; with the venv active, ``. .venv/bin/activate``):

    python benchmarks/fig9_online.py results/dqn-v1/seed-* [--actions 30] [--workers 2] \\
        [--gradient-steps 0 --gradient-steps 1]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from nacpg_cosim.orchestration.engine import Engine
from nacpg_cosim.orchestration.pythonfmu_exit import end_process
from nacpg_cosim.rl.baseline import nominal_training_budget, run_baseline
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.evaluate import load_run
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.online import optimize_online

HEAD_MASS, SURGE_DRAG, NORMAL_DRAG = 1.41, 0.99, 1.0
"""The default fish's (components/fish_fmu/README.md)."""
FISH = {"default fish": {},
        "head 20 % heavier": {"head.mass": 1.2 * HEAD_MASS},
        "drag +20 %": {"drag.surge_coefficient": 1.2 * SURGE_DRAG,
                       "drag.normal_coefficient": 1.2 * NORMAL_DRAG}}


def initial_reward(config: TrainConfig, fish_values: dict) -> float:
    """The reward of the paper's initial gait on that fish, measured as a reset."""
    env = make_env(config.env_kwargs, env_id=config.env_id, fish_values=fish_values)
    try:
        return env.reset()[1]["reward"]
    finally:
        env.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+", metavar="RUN_DIR")
    parser.add_argument("--actions", type=int, default=30)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0, help="of CMA-ES")
    parser.add_argument("--gradient-steps", type=int, action="append", metavar="N",
                        help="of the agent after each action (repeatable: a row each; default 0 and 1)")
    args = parser.parse_args(argv)
    learning = args.gradient_steps or [0, 1]
    config, _ = load_run(args.runs[0])
    budget = nominal_training_budget(config)
    print(f"| fish | agent | gradient steps per action | start | online, best of {args.actions} actions "
          f"| last | CMA-ES ({budget:g} s) | of the gain | from the initial gait (its reward) |")
    print("|---|---|---|---|---|---|---|---|---|")
    with Engine(workers=args.workers) as engine:
        for name, fish_values in FISH.items():
            fish_config, _ = load_run(args.runs[0])
            fish_config.env_kwargs = {**fish_config.env_kwargs, "fish_values": fish_values}
            retuned = run_baseline("cma", budget, args.seed, fish_config, engine).best_reward
            initial = initial_reward(fish_config, fish_values)
            for run in args.runs:
                for gradient_steps in learning:
                    rows = optimize_online(run, args.actions, fish_values, gradient_steps)
                    start, online = rows[0]["reward"], max(row["reward"] for row in rows)
                    gain = (online - start) / (retuned - start)
                    overall = (online - initial) / (retuned - initial)
                    print(f"| {name} | {run.name} | {gradient_steps} | {start:.2f} | {online:.2f} "
                          f"| {rows[-1]['reward']:.2f} | {retuned:.2f} | {100 * gain:.0f} % "
                          f"| {100 * overall:.0f} % ({initial:.2f}) |", flush=True)
    return 0


if __name__ == "__main__":
    end_process(main())
