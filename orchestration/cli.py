"""The ``orchestrate`` command line: build, run, sweep, validate, export-ssp, example.

Exit status: 0 done (also when an FMI 3.0 FMU ended the simulation early: summary.json's notes
say which and when); 1 an FMU failed during the run (results so far are written) or writing the
results failed; 2 the scenario, the command line or the results folder is wrong (every problem
is printed, nothing is written; also when another run holds the results folder); 130
interrupted by Ctrl-C, 143 by SIGTERM (results so far are written).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import logging
import sys
import time as clock
import warnings
from importlib import metadata
from pathlib import Path

from nacpg_cosim.orchestration import builtin, summaries
from nacpg_cosim.orchestration.commands import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_INVALID,
    EXIT_OK,
    cannot_write,
    run_command,
)
from nacpg_cosim.orchestration.errors import ConfigError, FmuCallError, Problem
from nacpg_cosim.orchestration.results import (
    Recording,
    RunOutcome,
    lock_folder,
    mark_ended,
    prepare_folder,
    write_results,
)
from nacpg_cosim.orchestration.scenario_file import Setting, load_scenario, parse_assignment, span_problem

SET_DIGEST = 8
"""Hex digits of the --set digest in a default results folder's name."""
PROGRESS_UPDATES = 200
"""The progress bar is updated this many times per run."""
PARETO_LINES = 10
"""Non-dominated points a sweep prints (pareto.csv has them all)."""

logger = logging.getLogger(__name__)


def _print_problems(error: ConfigError) -> int:
    count = len(error.problems)
    print(f"{error.source or 'scenario'}: {count} problem{'s' if count != 1 else ''}:",
          file=sys.stderr)
    for problem in sorted(error.problems, key=lambda p: p.line or sys.maxsize):
        print(f"  {problem.describe(error.source)}", file=sys.stderr)
    return EXIT_INVALID


def counted(count: int, noun: str) -> str:
    """``1 component``, ``2 components``."""
    return f"{count} {noun}{'' if count == 1 else 's'}"


def _system(args: argparse.Namespace):
    """The resolved scenario with the command line's overrides.

    Raises ConfigError listing every problem: the command line's, the file's and the FMUs'.
    """
    from nacpg_cosim.orchestration.execution import Execution
    from nacpg_cosim.orchestration.system import check

    problems: list[Problem] = []
    settings: dict[str, Setting] = {}
    for text in args.set or ():
        try:
            settings[text] = parse_assignment(text)
        except ValueError as error:
            problems.append(Problem(f"--set {text if len(text) <= 80 else text[:60] + '...'}: {error}"))
    source = str(args.scenario)
    in_file: list[Problem] = []
    try:
        scenario = load_scenario(args.scenario)
    except ConfigError as error:
        if error.partial is None:
            raise ConfigError(list(error.problems) + problems, source) from None
        scenario, in_file = error.partial, list(error.problems)  # checked on, for the FMUs' problems
    span = None if args.stop_time is None else \
        span_problem(scenario.start_time, args.stop_time, scenario.step_size, "--stop-time")
    if span:
        problems.append(Problem(span))
        args.stop_time = None
    known = [component.name for component in scenario.components]
    problems += [Problem(f"--set {text}: unknown component '{setting.target.component}' "
                         f"(components: {', '.join(known) or 'none'})")
                 for text, setting in settings.items() if setting.target.component not in known]
    results = getattr(args, "results", None)
    scenario = scenario.with_overrides(args.stop_time, Path(results) if results else None,
                                       settings.values())
    system, found = check(scenario, builtin.locator(args.fmu_dir))
    loadable = not any(model.platform_problem() for model in system.models)
    if found and system.components and loadable:  # also ask the FMUs which start values they refuse
        try:
            with Execution(system) as probe:
                found += probe.apply_start_values()
        except FmuCallError as error:
            found.append(Problem(str(error)))
    problems = in_file + found + problems
    if problems:
        system.close()
        raise ConfigError(problems, source)
    return system


def _fmi_call_logger(args: argparse.Namespace):
    return (lambda line: print(f"[FMI] {line}", file=sys.stderr)) if args.fmi_logging else None


def _progress(total: int, unit: str = "step"):
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, disable=not sys.stderr.isatty(), dynamic_ncols=True,
                file=sys.stderr)


def _simulate(execution, outcome: RunOutcome) -> None:
    remaining = execution.system.steps - execution.step_count
    chunk = max(1, remaining // PROGRESS_UPDATES)
    with _progress(remaining) as bar:
        try:
            while execution.step_count < execution.system.steps and execution.ended_by is None:
                done = execution.step_count
                execution.step(min(chunk, execution.system.steps - done))
                bar.update(execution.step_count - done)
            if execution.ended_by is not None:
                outcome.notes.append("component '{}' ended the simulation at t = {:g} s "
                                     "(terminateSimulation)".format(*execution.ended_by))
        except FmuCallError as error:
            outcome.status = "failed"
            outcome.failure = {"component": error.component, "time": error.time,
                               "function": error.function, "status": error.status_name,
                               "log": list(error.log), "message": str(error)}
        except KeyboardInterrupt:
            outcome.status = "interrupted"


def _run(args: argparse.Namespace) -> int:
    started = clock.perf_counter()
    try:
        system = _system(args)
    except ConfigError as error:
        return _print_problems(error)
    folder = system.scenario.results or default_folder(system.scenario.name, args.set or ())
    try:
        plugins = summaries.installed()
        lock = prepare_folder(folder, f"`orchestrate run {args.scenario}`", summaries.file_patterns(plugins))
    except ConfigError as error:
        system.close()
        return _print_problems(ConfigError(error.problems, str(args.scenario)))
    with lock:
        return _run_into(folder, system, plugins, args, started)


def default_folder(name: str, sets: list[str] | tuple[str, ...]) -> Path:
    """``results/<name>``, or with ``--set`` values ``results/<name>-set-<digest>``, a digest
    of the values (in any order), so that variants run in parallel never share a folder."""
    if not sets:
        return Path("results") / name
    digest = hashlib.sha256("\n".join(sorted(sets)).encode()).hexdigest()[:SET_DIGEST]
    return Path("results") / f"{name}-set-{digest}"


def _run_into(folder: Path, system, plugins, args: argparse.Namespace, started: float) -> int:
    """Run the checked ``system`` and write its results, with the summary ``plugins``' entries
    and files, into ``folder``, locked and ready."""
    from nacpg_cosim.orchestration.execution import DeferredInterrupt, Execution

    scenario = system.scenario
    columns = [f"{c}.{v.name}" for c, v in system.outputs]
    system, plans = summaries.plan_summaries(system, plugins)
    outcome = RunOutcome()
    try:
        execution = Execution(system, record=False, owns_system=True,
                              fmi_call_logger=_fmi_call_logger(args))
    except FmuCallError as error:
        print(f"orchestrate run: {error}", file=sys.stderr)
        mark_ended(folder, system, "failed", f"instantiation failed: {error}")
        return EXIT_FAILED
    recording, phase = None, "before the first step"
    try:
        recording = Recording(execution, folder, columns, plans, args.animation_seconds)
        try:
            execution.initialize()
        except ConfigError as error:
            mark_ended(folder, system, "failed", "the FMUs refused start values: " +
                       "; ".join(problem.message for problem in error.problems))
            return _print_problems(error)
        except FmuCallError as error:
            print(f"orchestrate run: initialization failed: {error}", file=sys.stderr)
            mark_ended(folder, system, "failed", f"initialization failed: {error}")
            return EXIT_FAILED
        _simulate(execution, outcome)
        phase = "while writing the results"
        with DeferredInterrupt() as deferred:  # the CSV's last rows, a few thousand at most
            recording.finish()
        if deferred.pending and outcome.status == "completed":
            outcome.status = "interrupted"
        summary = write_results(execution, folder, recording, plans, outcome, clock.perf_counter() - started,
                                plugin_files=not args.no_animation)
    except OSError as error:
        message = f"writing the results in {folder} failed: {error}"
        print(f"orchestrate run: {message}", file=sys.stderr)
        mark_ended(folder, system, "failed", message)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print(f"orchestrate run: interrupted {phase}; what was written is in {folder} (timeseries.csv "
              "ends on a whole row)", file=sys.stderr)
        mark_ended(folder, system, "interrupted", f"interrupted {phase}")
        return EXIT_INTERRUPTED
    finally:
        if recording is not None:
            with contextlib.suppress(OSError):  # a write that failed is reported above, once
                recording.finish()
        execution.close()
    if outcome.status == "failed":
        print(f"orchestrate run: {outcome.failure['message']}", file=sys.stderr)
        print(f"results up to t = {execution.time:g} s are in {folder}", file=sys.stderr)
        return EXIT_FAILED
    if outcome.status == "interrupted":
        print(f"orchestrate run: interrupted at t = {execution.time:g} s; results so far are "
              f"in {folder}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"{scenario.name}: {execution.step_count} steps to t = {execution.time:g} s in "
          f"{execution.wall_time:.2f} s (real-time factor {execution.real_time_factor:.0f}); "
          f"results in {folder}")
    for line in summaries.lines(plans, summary["metrics"]):
        print(f"  {line}")
    for note in summary["notes"]:  # what the summary lacks, and why (also in summary.json)
        print(f"  note: {note}")
    return EXIT_OK


def _define_sweep(args: argparse.Namespace):
    """The checked sweep and its folder; raises ConfigError listing every problem: the command
    line's, the scenario's and the sweep's."""
    from nacpg_cosim.orchestration.sweep import define_sweep, parse_constraint, parse_vary
    from nacpg_cosim.orchestration.sweep.options import NOTHING_VARIED

    problems: list[Problem] = []
    varies, constraints = [], []
    for option, texts, parse, found in (("--vary", args.vary, parse_vary, varies),
                                        ("--constraint", args.constraint, parse_constraint, constraints)):
        for text in texts or ():
            try:
                found.append(parse(text))
            except ValueError as error:
                problems.append(Problem(f"{option} {text}: {error}"))
    if not args.vary:
        problems.append(Problem(NOTHING_VARIED))
    try:
        system = _system(args)
    except ConfigError as error:
        raise ConfigError(list(error.problems) + problems, error.source) from None
    method = "random" if args.random else "lhs" if args.lhs else "grid"
    try:
        # the workers find the FMUs this process built (or found current) when it checked the scenario
        sweep = define_sweep(system, builtin.locator(args.fmu_dir, build_missing=False), varies,
                             method, args.random or args.lhs, args.seed, constraints, args.set or (),
                             summaries.installed())
        folder = Path(args.out) if args.out else Path("results") / f"{system.scenario.name}-sweep"
        problems += sweep.check_folder(folder)
    except ConfigError as error:
        problems += error.problems
    finally:
        system.close()
    if not problems:  # the last check: nothing is written while another problem stands
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            problems.append(Problem(f"the sweep's folder {folder} cannot be written: {error.strerror or error}"))
    if problems:
        raise ConfigError(list(dict.fromkeys(problems)), str(args.scenario))
    return sweep, folder


def _sweep(args: argparse.Namespace) -> int:
    try:
        sweep, folder = _define_sweep(args)
        lock = lock_folder(folder, f"`orchestrate sweep {args.scenario}`", "--out")
    except ConfigError as error:
        return _print_problems(ConfigError(error.problems, str(args.scenario)))
    with lock:
        return _sweep_into(folder, sweep, args)


def _sweep_into(folder: Path, sweep, args: argparse.Namespace) -> int:
    """Run the checked ``sweep`` into ``folder``, locked, and print what it found."""
    from nacpg_cosim.orchestration.engine import Engine, NotAScheduler, set_dask_logging
    from nacpg_cosim.orchestration.sweep import run_sweep, write_figures

    set_dask_logging(args.verbose)
    warnings.filterwarnings("ignore", "Port .* is already in use", UserWarning)  # the dashboard's: unused
    try:
        engine = Engine(args.workers, args.scheduler)
    except NotAScheduler as error:
        print(f"orchestrate sweep: --scheduler: {error}", file=sys.stderr)
        return EXIT_INVALID
    except (OSError, TimeoutError) as error:
        print(f"orchestrate sweep: cannot start or reach the Dask cluster: {error}", file=sys.stderr)
        return EXIT_FAILED
    try:
        with engine, _progress(0, "point") as bar:
            workers = engine.workers
            try:
                report = run_sweep(sweep, folder, engine, bar)
            except KeyboardInterrupt:
                print(f"orchestrate sweep: interrupted; the points done are in {folder / 'sweep.csv'}: run "
                      f"the same command again to complete it", file=sys.stderr)
                return EXIT_INTERRUPTED
        figures = write_figures(sweep, folder)
    except OSError as error:
        print(f"orchestrate sweep: writing the results in {folder} failed: {error}; the points whose rows "
              f"are whole in {folder / 'sweep.csv'} are done: run the same command again to complete it",
              file=sys.stderr)
        return EXIT_FAILED
    print(f"{sweep.definition['points']} points ({report.ran} run now, {report.points - report.ran} done before; "
          f"{report.failed} failed) in {report.wall_time:.2f} s on {counted(workers, 'worker')}; results in {folder}")
    print(f"  files: {', '.join(['sweep.json', 'sweep.csv', *(f.name for f in figures.files)])}")
    if figures.front:
        up, down = figures.objectives
        print(f"  non-dominated (more {up} with less {down}): {len(figures.front)} points, least {down} first:")
        for row in figures.front[:PARETO_LINES]:
            values = ", ".join(f"{name} = {sweep.shown(name, row[name])}" for name in sweep.job.names)
            print(f"    #{row['index']} {values}: {up} {sweep.shown(up, row[up])}, "
                  f"{down} {sweep.shown(down, row[down])}")
        if len(figures.front) > PARETO_LINES:
            print(f"    ... and {len(figures.front) - PARETO_LINES} more in {folder / 'pareto.csv'}")
    return EXIT_OK


def _typed(variable) -> str:
    """A recorded variable's type as ``validate`` lists it: ``Float64``, ``Float64[3x2]``."""
    from nacpg_cosim.orchestration.values import shape_text

    return f"{variable.type}[{shape_text(variable.shape)}]" if variable.shape else variable.type


def _validate(args: argparse.Namespace) -> int:
    from nacpg_cosim.orchestration.execution import Execution

    try:
        system = _system(args)
        with Execution(system, owns_system=True) as execution:
            execution.initialize()
    except ConfigError as error:
        return _print_problems(error)
    except FmuCallError as error:
        print(f"orchestrate validate: {error}", file=sys.stderr)
        return EXIT_FAILED
    counts = ", ".join(counted(len(items), noun) for items, noun in (
        (system.components, "component"), (system.connections, "connection"), (system.events, "event"),
        (system.outputs, "output")))
    print(f"{system.scenario.name}: OK: {counts}, {counted(system.steps, 'step')} of {system.step_size:g} s")
    print(f"  recorded: {', '.join(f'{c}.{v.name} ({_typed(v)})' for c, v in system.outputs) or 'nothing'}")
    return EXIT_OK


def _export_ssp(args: argparse.Namespace) -> int:
    from nacpg_cosim.orchestration.ssp import export_ssp

    try:
        system = _system(args)
    except ConfigError as error:
        return _print_problems(error)
    try:
        for warning in export_ssp(system, Path(args.out)):
            print(f"orchestrate export-ssp: warning: {warning}", file=sys.stderr)
    except ConfigError as error:
        return _print_problems(error)
    except OSError as error:
        return cannot_write("orchestrate export-ssp", args.out, error)
    finally:
        system.close()
    print(args.out)
    return EXIT_OK


def _add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario YAML file, or an SSP system (.ssp, .ssd)")
    parser.add_argument("--fmu-dir", type=Path,
                        help="where built-in components' FMUs are, built there when missing or stale "
                             f"(default: the per-user cache, {builtin.CACHE_HINT})")
    parser.add_argument("--set", action="append", metavar="COMP.VAR=VALUE",
                        help="start value, with an optional unit (10 deg, 1 Hz); repeatable "
                             "(default: the scenario's start values)")
    parser.add_argument("--stop-time", type=float, metavar="T",
                        help="stop at T seconds instead of the scenario's stop_time")


def _count(text: str) -> int:
    count = int(text)
    if count < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return count


def _seconds(text: str) -> float:
    seconds = float(text)
    if not 0.0 < seconds < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a number of seconds > 0, got {text}")
    return seconds


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="orchestrate", description="Build and run the NA-CPG / robotic fish co-simulation."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {metadata.version('nacpg-cosim')}")
    # the same options after the command too ("orchestrate validate -v x.yaml"); SUPPRESS keeps
    # the command's parser from overwriting what was given before it
    common = argparse.ArgumentParser(add_help=False)
    for flags, text in ((("-v", "--verbose"), "log at INFO level"), (("--fmi-logging",), "trace every FMI call")):
        parser.add_argument(*flags, action="store_true", help=text)
        common.add_argument(*flags, action="store_true", default=argparse.SUPPRESS, help=text)
    commands = parser.add_subparsers(dest="command", required=True)

    build = commands.add_parser("build", parents=[common], help="build the project's FMUs")
    builtin.add_build_arguments(build)
    build.set_defaults(handler=builtin.build)

    run = commands.add_parser("run", parents=[common], help="run a scenario; write timeseries.csv, summary.json, "
                                          "plots and (with a fish) swim.gif")
    _add_scenario_arguments(run)
    run.add_argument("--results", metavar="DIR",
                     help="results folder (default: the scenario's `results`, else "
                          "results/<name>, with --set results/<name>-set-<digest of the values>)")
    run.add_argument("--no-animation", action="store_true",
                     help="write no animation (swim.gif and swim.mp4 of each fish in the system)")
    run.add_argument("--animation-seconds", type=_seconds, metavar="S",
                     help="the animations show the run's last S seconds, in real time (default: the "
                          "last minute; a shorter run is shown whole)")
    run.set_defaults(handler=_run)

    sweep = commands.add_parser("sweep", parents=[common],
                                help="run a scenario at many points of a parameter space, on a Dask cluster; "
                                     "write sweep.csv and plots")
    _add_scenario_arguments(sweep)
    sweep.add_argument("--vary", action="append", metavar="COMP.VAR=SPEC",
                       help="LOW..HIGH[:COUNT] with an optional unit (5..60 deg:12), or V1,V2,... (a grid's "
                            "values); repeatable")
    methods = sweep.add_mutually_exclusive_group()
    methods.add_argument("--grid", action="store_true", help="every combination of the grid values (default)")
    methods.add_argument("--random", type=_count, metavar="N", help="N uniform random points")
    methods.add_argument("--lhs", type=_count, metavar="N", help="a Latin hypercube of N points")
    sweep.add_argument("--seed", type=int, default=0, help="of --random and --lhs (default: %(default)s)")
    sweep.add_argument("--constraint", action="append", metavar="EXPR",
                       help="comparisons of varied variables and numbers with units, 'cpg.A_1 <= cpg.A_2 "
                            "<= 40 deg'; grid points that violate one are left out, samples drawn again; "
                            "repeatable")
    sweep.add_argument("--out", metavar="DIR", help="the sweep's folder (default: results/<name>-sweep); "
                                                    "a rerun into it runs only the missing points")
    engines = sweep.add_mutually_exclusive_group()
    engines.add_argument("--workers", type=_count, metavar="N",
                         help="worker processes of a local Dask cluster (default: one per core)")
    engines.add_argument("--scheduler", metavar="ADDRESS",
                         help="an existing Dask scheduler, tcp://host:8786, that answers within 10 s "
                              "(default: a local cluster of --workers)")
    sweep.set_defaults(handler=_sweep)

    validate = commands.add_parser("validate", parents=[common], help="check a scenario without running it")
    _add_scenario_arguments(validate)
    validate.set_defaults(handler=_validate)

    export = commands.add_parser("export-ssp", parents=[common], help="write the scenario's system as an SSP "
                                                    "package")
    _add_scenario_arguments(export)
    export.add_argument("out", metavar="OUT.ssp", help="the package to write")
    export.set_defaults(handler=_export_ssp)

    example = commands.add_parser("example", parents=[common],
                                  help="list the example scenarios, or copy one out to run or edit")
    example.add_argument("name", nargs="?", help="the example to copy (default: list them)")
    example.add_argument("--out", default=".", metavar="DIR", help="where to copy it (default: here)")
    example.set_defaults(handler=builtin.example)
    return parser


def _unit_hint(argv: list[str], extra: list[str]) -> str:
    """A hint for a unit the shell split from its value (``--vary cpg.omega=0.8,1,1.2 Hz``
    unquoted), when the first stray argument reads as a unit after an option's value."""
    from nacpg_cosim.orchestration.units import UnitError, parse_quantity

    word = extra[0]
    try:
        parse_quantity(f"1 {word.split(':')[0]}")
    except (UnitError, ValueError):
        return ""
    place = argv.index(word)
    if place < 2 or not argv[place - 2].startswith("--"):
        return ""
    return f"; a value with a unit is one argument: quote it, {argv[place - 2]} '{argv[place - 1]} {word}'"


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    argv = sys.argv[1:] if argv is None else argv
    args, extra = parser.parse_known_args(argv)
    if extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}{_unit_hint(argv, extra)}")
    return run_command(args.handler, args)


def console() -> None:
    """The console script: ``main``, then an exit that FMUs loaded on the way cannot crash."""
    from nacpg_cosim.orchestration.pythonfmu_exit import console_entry

    console_entry(main)


if __name__ == "__main__":
    console()
