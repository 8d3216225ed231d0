"""``cpg-rl``: train the paper's DQN, evaluate it, tune online with it, and run the baselines.

Exit status, as ``orchestrate``'s (:mod:`nacpg_cosim.orchestration.commands`): 0 done; 1 the
co-simulation failed outside an episode; 2 invalid arguments, configuration or run folder (the
message says which); 130 Ctrl-C, 143 SIGTERM (handled as Ctrl-C: what was written is kept).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import json
import sys
import typing
from importlib import metadata
from pathlib import Path

from nacpg_cosim.fish.parameters import field_docstrings
from nacpg_cosim.orchestration.commands import EXIT_FAILED, EXIT_INTERRUPTED, run_command
from nacpg_cosim.orchestration.errors import ConfigError, CosimError
from nacpg_cosim.rl import missing_extra
from nacpg_cosim.rl.config import (
    MAX_SEED,
    RunError,
    TrainConfig,
    env_arguments,
    make_run_folder,
    require_gait_run,
    swing_name,
)
from nacpg_cosim.rl.progress import Progress


def _env_argument(text: str) -> tuple[str, object]:
    """``KEY=VALUE`` with VALUE as JSON (numbers, lists, strings in quotes) or a bare string."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"{text!r}: expected KEY=VALUE, e.g. settle_time=1.5")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _positive_int(text: str) -> int:
    value = _integer(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def _non_negative_int(text: str) -> int:
    value = _integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be >= 0")
    return value


def _seed(text: str) -> int:
    value = _integer(text)
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"seed {value} must be in [0, {MAX_SEED}]")
    return value


def _positive_float(text: str) -> float:
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{value} must be > 0")
    return value


def _fish_value(text: str) -> tuple[str, float]:
    """``head.mass=1.69``: a fish parameter and its value (SI)."""
    name, sep, value = text.partition("=")
    try:
        if not (sep and name):
            raise ValueError
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=VALUE with a number, "
                                         "e.g. head.mass=1.69") from None


def seed_list(text: str) -> list[int]:
    """``0-4`` (a range, both ends in), ``0,2,5``, or both: ``0-2,7``."""
    seeds = []
    try:
        for part in text.split(","):
            first, sep, last = part.partition("-")
            span = range(int(first), int(last) + 1) if sep else [int(first)]
            if not span:
                raise ValueError
            seeds += span
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected seeds as 0-4, 0,2,5 or 0-2,7 "
                                         "(non-negative, ranges ascending)") from None
    if len(set(seeds)) != len(seeds):
        raise argparse.ArgumentTypeError(f"{text!r}: a seed is given twice")
    return seeds


def _add_engine_options(parser: argparse.ArgumentParser) -> None:
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=_positive_int,
                        help="worker processes of the local Dask cluster (default: the cores)")
    engine.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask scheduler, e.g. tcp://host:8786, instead")


def config_option(field: dataclasses.Field) -> str:
    """The ``cpg-rl train`` option of a TrainConfig field: ``--hidden-width``, ``--env``, ..."""
    return field.metadata.get("option", "--" + field.name.replace("_", "-"))


def _add_config_options(parser: argparse.ArgumentParser) -> None:
    """An option per TrainConfig field, its help the field's docstring; none has a default of
    its own, so that what was given can be told from what was not."""
    docs, types = field_docstrings(TrainConfig), typing.get_type_hints(TrainConfig)
    defaults = TrainConfig()
    keys = ("the env's arguments (with the rl extra installed)" if missing_extra()
            else ", ".join(env_arguments()))
    for field in dataclasses.fields(TrainConfig):
        help_text = docs[field.name].replace("%", "%%")
        if types[field.name] is dict:
            parser.add_argument(config_option(field), dest=field.name, type=_env_argument,
                                action="append", metavar="KEY=VALUE",
                                help=f"{help_text} Repeatable, VALUE as JSON, e.g. settle_time=1.5; "
                                     f"keys: {keys}")
        else:
            parser.add_argument(config_option(field), dest=field.name,
                                type={int: _integer, float: _number, str: str}[types[field.name]],
                                metavar=field.name.upper(),
                                help=f"{help_text} Default {getattr(defaults, field.name)}.")


def given_config(args: argparse.Namespace) -> dict:
    """The TrainConfig fields given on the command line, ``--env`` pairs as a dict."""
    given = {field.name: getattr(args, field.name) for field in dataclasses.fields(TrainConfig)
             if getattr(args, field.name) is not None}
    if "env_kwargs" in given:
        given["env_kwargs"] = dict(given["env_kwargs"])
    return given


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cpg-rl", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"%(prog)s {metadata.version('nacpg-cosim')}")
    parser.add_argument("-v", "--verbose", action="store_true", help="INFO logging")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress lines (train and baseline write one every few seconds "
                             "on stderr)")
    commands = parser.add_subparsers(dest="command", required=True)
    env_help = "an argument of the env, KEY=VALUE (repeatable), e.g. settle_time=1.5"

    train = commands.add_parser("train", help="train the DQN (Fig. 9(a))")
    _add_config_options(train)
    train.add_argument("--seeds", type=seed_list, metavar="LIST",
                       help="one training per seed on the engine, e.g. 0-4 or 0,2,5: run folders "
                            "OUT/seed-S, OUT/seeds.csv, seeds.json, training_curves.png")
    train.add_argument("--out", type=Path, help="run folder (default results/dqn-seed<S>; with "
                                                "--seeds, results/dqn-seeds)")
    train.add_argument("--baseline", type=Path, metavar="JSON",
                       help="with --seeds: a baseline.json, for the ratio to its best search")
    train.add_argument("--resume", type=Path, metavar="DIR",
                       help="continue the run in DIR from its last checkpoint (only "
                            "--episodes may change)")
    train.add_argument("--force", action="store_true",
                       help="replace the run already in --out (its files only: any other file "
                            "there is refused); without it a non-empty --out is refused")
    _add_engine_options(train)
    train.set_defaults(handler=_train)

    evaluate = commands.add_parser("evaluate", help="initial vs optimized gait (Fig. 9(b))")
    evaluate.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    evaluate.set_defaults(handler=_evaluate)

    optimize = commands.add_parser("optimize", help="the greedy agent tunes during one long swim, "
                                                    "learning with --gradient-steps")
    optimize.add_argument("--agent", type=Path, required=True, metavar="RUN_DIR",
                          help="a training's run folder (cpg-rl train --out): its agent, env and replay buffer")
    optimize.add_argument("--actions", type=_positive_int, default=60,
                          help="actions in the swim (default 60)")
    optimize.add_argument("--fish", type=_fish_value, action="append", default=[],
                          metavar="NAME=VALUE",
                          help="a start value of the fish, SI (repeatable), e.g. head.mass=1.69 for "
                               "a 20%% heavier head: tune online on a changed fish")
    optimize.add_argument("--gradient-steps", type=_non_negative_int, default=0, metavar="N",
                          help="learn as the fish swims (the paper's online learning): N gradient steps "
                               "of the agent after each action, on the training's replay buffer and the "
                               "swim's transitions (1 is training's rate); default 0, the network as "
                               "trained (learning measured no better, docs/fig9.md)")
    optimize.set_defaults(handler=_optimize)

    baseline = commands.add_parser("baseline", help="random search, CMA-ES and Powell, same reward")
    baseline.add_argument("--method", choices=("random", "cma", "powell", "all"), default="all",
                          help="the search (default all, one after the other)")
    baseline.add_argument("--budget", type=_positive_float,
                          help="simulated seconds per method (default: --budget-factor x the "
                               "simulated seconds of --run, else of a default training run)")
    baseline.add_argument("--budget-factor", type=_positive_float, default=5.0,
                          help="without --budget, its multiple of a training's simulated seconds "
                               "(default 5)")
    baseline.add_argument("--run", type=Path, metavar="RUN_DIR",
                          help="a training run: its env, its simulated seconds, its best gait")
    baseline.add_argument("--seed", type=_seed, default=0,
                          help="of the searches' random numbers (default 0)")
    baseline.add_argument("--out", type=Path, default=Path("results") / "baseline",
                          help="folder of baseline.json (default results/baseline)")
    baseline.add_argument("--env", type=_env_argument, action="append", default=[],
                          help=f"{env_help}; default none, the env's defaults")
    _add_engine_options(baseline)
    baseline.set_defaults(handler=_baseline)
    return parser


def _train(args: argparse.Namespace) -> int:
    from nacpg_cosim.rl.polish import compare_with_initial
    from nacpg_cosim.rl.train import train

    given = given_config(args)
    if args.seeds is not None:
        return _train_seeds(args, given)
    alone = [flag for flag, given in (("--baseline", args.baseline), ("--workers", args.workers),
                                      ("--scheduler", args.scheduler)) if given is not None]
    if alone:
        raise RunError(f"{', '.join(alone)}: only with --seeds")
    if args.resume is not None:
        fixed = [config_option(field) for field in dataclasses.fields(TrainConfig)
                 if field.name in given and field.name != "episodes"]
        fixed += ["--out"] if args.out is not None else []
        fixed += ["--force"] if args.force else []
        if fixed:
            raise RunError(f"--resume continues the run as it was configured: {', '.join(fixed)} "
                           "cannot change (only --episodes can)")
        config = TrainConfig.load(args.resume / "config.json")
        if args.episodes is not None:
            config.episodes = args.episodes
        result = train(config, args.resume, resume=True, progress=Progress(args.quiet))
    else:
        config = TrainConfig(**given)
        result = train(config, args.out or Path("results") / f"dqn-seed{config.seed}",
                       force=args.force, progress=Progress(args.quiet))
    state = result.state
    best = (f"; best reward {state.best_reward:.3f} at {state.best_parameters_deg} deg "
            f"({state.best_speed:.4f} m/s, {swing_name(config.env_id, config.env_kwargs)} "
            f"{state.best_lateral_swing:.4f} m/s)") if state.best_parameters_deg is not None else ""
    print(f"{state.episodes} episodes, {state.timesteps} steps, {state.wall_time:.1f} s, "
          f"{state.simulated_time:.0f} s simulated, {state.cosim_failures} co-sim failures{best} -> "
          f"{result.run_dir}")
    if result.polish is not None:
        line, warning = compare_with_initial(result.polish, swing_name(config.env_id, config.env_kwargs))
        print(line)
        if warning is not None:
            print(warning, file=sys.stderr)
    return 0


def _train_seeds(args: argparse.Namespace, given: dict) -> int:
    from nacpg_cosim.orchestration.engine import set_dask_logging
    from nacpg_cosim.rl.seeds import format_seed_table, seed_dir, train_seeds
    from nacpg_cosim.rl.train import claim_run_folder

    excluded = [flag for flag, given in (("--seed", args.seed), ("--resume", args.resume))
                if given is not None]
    if excluded:
        raise RunError(f"--seeds excludes {', '.join(excluded)}")
    config = TrainConfig(**given)
    require_gait_run(config, "--seeds")
    out = args.out or Path("results") / "dqn-seeds"
    for seed in args.seeds:  # here, before any training, rather than in each worker's
        claim_run_folder(seed_dir(out, seed), args.force)
    set_dask_logging(args.verbose)
    result = train_seeds(config, args.seeds, out, args.workers, args.scheduler, args.baseline)
    print(format_seed_table(result.results, result.summary,
                            swing_name(config.env_id, config.env_kwargs)))
    print(f"{len(args.seeds)} trainings on {result.workers} workers in {result.wall_time:.1f} s "
          f"-> {out / 'seeds.csv'}, {out / 'training_curves.png'}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from nacpg_cosim.rl.evaluate import evaluate_run

    _, table = evaluate_run(args.run_dir)
    print(table)
    print(f"-> {args.run_dir / 'speed_curves.png'}")
    return 0


def _optimize(args: argparse.Namespace) -> int:
    from nacpg_cosim.rl.online import optimize_online, summarize_rows

    rows = optimize_online(args.agent, args.actions, dict(args.fish), args.gradient_steps)
    config = TrainConfig.load(args.agent / "config.json")
    print(summarize_rows(rows, swing_name(config.env_id, config.env_kwargs)))
    print(f"-> {args.agent / 'optimize.csv'}")
    return 0


def _baseline(args: argparse.Namespace) -> int:
    from nacpg_cosim.orchestration.engine import Engine, set_dask_logging
    from nacpg_cosim.rl.baseline import METHODS, PARALLEL_METHODS, nominal_training_budget, run_baseline
    from nacpg_cosim.rl.checkpoint import load_state
    from nacpg_cosim.rl.evaluate import evaluate_gaits, format_table, load_run
    from nacpg_cosim.rl.factory import check_env
    from nacpg_cosim.rl.gait import gait_from_names
    from nacpg_cosim.rl.swim import PAPER_INITIAL_GAIT

    gaits = {}
    if args.run is not None:
        if args.env:
            raise RunError("--env and --run exclude each other: the run fixes the env")
        config, best = load_run(args.run)
        run_budget = load_state(args.run).simulated_time
        gaits["DQN"] = gait_from_names(best["parameters_deg"])
    else:
        config = TrainConfig(env_kwargs=dict(args.env))
        config.validate()
        check_env(config)
        run_budget = nominal_training_budget(config)
    make_run_folder(args.out)  # before the searches, which cannot then lose their results
    budget = args.budget or args.budget_factor * run_budget
    methods = METHODS if args.method == "all" else (args.method,)
    results = []
    set_dask_logging(args.verbose)
    with contextlib.ExitStack() as stack:
        engine = (stack.enter_context(Engine(workers=args.workers, scheduler=args.scheduler))
                  if any(m in PARALLEL_METHODS for m in methods) else None)
        for method in methods:
            result = run_baseline(method, budget, args.seed, config, engine,
                                  Progress(args.quiet, prefix=f"{method}: "))
            results.append(result)
            print(f"{method}: {result.evaluations} gaits, {result.simulated_time:.0f} s "
                  f"simulated, {result.wall_time:.1f} s wall on {result.workers} workers; best "
                  f"reward {result.best_reward:.3f}")
            gaits[method] = result.best_parameters
    initial = config.env_kwargs.get("initial_parameters", PAPER_INITIAL_GAIT)
    evaluations = evaluate_gaits({"initial": initial, **gaits}, config)
    print(format_table(evaluations, swing_name(config.env_id, config.env_kwargs)))
    (args.out / "baseline.json").write_text(json.dumps({
        "budget_simulated_s": budget, "seed": args.seed,
        "searches": [{**dataclasses.asdict(r), "best_parameters": list(r.best_parameters)}
                     for r in results],
        "evaluations": [e.summary() for e in evaluations]}, indent=1))
    print(f"-> {args.out / 'baseline.json'}")
    return 0


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """The command, its errors turned into exit statuses: bad input is the parser's error (2)."""
    try:
        missing = missing_extra()
        if missing:
            raise RunError(f"cpg-rl {args.command} needs the rl extra, which is not installed "
                           f"(no {', '.join(missing)}): pip install \"nacpg-cosim[rl]\"")
        return args.handler(args)
    except (RunError, ConfigError) as error:
        parser.error(str(error))
    except CosimError as error:
        print(f"cpg-rl: co-simulation failed: {error}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("cpg-rl: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_command(functools.partial(_run, parser), args)


def console() -> None:
    """The console script: ``main``, then an exit that FMUs loaded on the way cannot crash."""
    from nacpg_cosim.orchestration.pythonfmu_exit import console_entry

    console_entry(main)


if __name__ == "__main__":
    console()
