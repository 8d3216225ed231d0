"""The master's one link to this project's built-in components.

The only module of ``orchestration`` that imports the project's builder
(:mod:`nacpg_cosim.components.build`) or its example scenarios (:mod:`nacpg_cosim.scenarios`);
``tests/project/test_boundaries.py`` holds every other one to that. It gives the command line:

- :func:`locator`: the built-in names (``fmu: NACPG``) that ``run``, ``sweep``, ``validate`` and
  ``export-ssp`` resolve, with the FMUs built on demand;
- ``orchestrate build``: its options (:func:`add_build_arguments`) and its command (:func:`build`);
- ``orchestrate example``: the example scenarios (:func:`example`).

A master for other components would replace this module and nothing else.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from nacpg_cosim import scenarios
from nacpg_cosim.components import native_build
from nacpg_cosim.components.build import COMPONENTS, EXPORT_DIR, BuiltinLocator, build_all, fmu_folder
from nacpg_cosim.orchestration.commands import EXIT_FAILED, EXIT_INVALID, EXIT_OK, cannot_write

CACHE_HINT = "~/.cache/nacpg-cosim/fmus/<digest of the sources> on Linux"
"""Where the per-user cache of the built-in FMUs is, as the help says it (resolving it hashes
every source, which ``--help`` need not do)."""


def locator(fmu_dir: Path | None, build_missing: bool = True) -> BuiltinLocator:
    """The built-in components' FMUs in ``fmu_dir`` (None: the per-user cache), built there when
    missing or stale unless ``build_missing`` is False; a sweep's workers get it absolute."""
    if build_missing:
        return BuiltinLocator(fmu_dir)
    return BuiltinLocator(fmu_folder(fmu_dir).resolve(), build_missing=False)


def add_build_arguments(parser: argparse.ArgumentParser) -> None:
    """``orchestrate build``'s options."""
    parser.add_argument("--out", default=str(EXPORT_DIR),
                        help="output folder (default: %(default)s here; run and validate look in the per-user "
                             f"cache, {CACHE_HINT}, unless --fmu-dir says otherwise)")
    platforms = ", ".join(native_build.known_platforms())
    parser.add_argument("--platforms", metavar="NAMES",
                        help=f"the native FMUs' binaries, comma-separated, of {platforms}"
                             " (default: every platform whose compiler is installed; the others are named on stderr)")
    parser.add_argument("component", nargs="*",
                        help=f"components to build, of {', '.join(COMPONENTS)} (default: all)")


def build(args: argparse.Namespace) -> int:
    """``orchestrate build``: every problem of the command line at once (status 2), else the
    FMUs' paths."""
    available, skipped = native_build.available_platforms()
    named = args.platforms is not None
    asked = [name.strip() for name in args.platforms.split(",") if name.strip()] if named else available
    known = native_build.known_platforms()
    problems = [] if asked else [f"--platforms names no platform; known: {', '.join(known)}"]
    unknown = [name for name in args.component if name not in COMPONENTS]
    if unknown:
        problems.append(f"unknown component(s) {', '.join(unknown)}; known: {', '.join(COMPONENTS)}")
    unknown = [name for name in asked if name not in known]
    if unknown:
        problems.append(f"unknown platform(s) {', '.join(unknown)}; known: {', '.join(known)}")
    problems += [f"cannot build for {name}: {skipped[name]}" for name in asked if name in skipped]
    if problems:
        for problem in problems:
            print(f"orchestrate build: {problem}", file=sys.stderr)
        return EXIT_INVALID
    if not named:
        for name, reason in skipped.items():
            print(f"orchestrate build: skipping platform {name}: {reason}", file=sys.stderr)
    try:
        built = build_all(Path(args.out), args.component or None, tuple(asked))
    except RuntimeError as error:  # a compiler or pythonfmu failed; its output says why
        print(f"orchestrate build: {error}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as error:
        return cannot_write("orchestrate build", args.out, error)
    for fmu in built:
        print(fmu)
    return EXIT_OK


def example(args: argparse.Namespace) -> int:
    """``orchestrate example``: list the example scenarios, or copy one out."""
    if args.name is None:
        for name in scenarios.names():
            print(f"{name:<20} {scenarios.summary(name)}".rstrip())
        return EXIT_OK
    try:
        source = scenarios.example(args.name)
    except KeyError as error:
        print(f"orchestrate example: {error.args[0]}", file=sys.stderr)
        return EXIT_INVALID
    target = Path(args.out) / source.name
    if target.exists():
        print(f"orchestrate example: {target} exists; remove it or copy elsewhere with --out", file=sys.stderr)
        return EXIT_INVALID
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, target)
    except OSError as error:
        return cannot_write("orchestrate example", target, error)
    print(target)
    return EXIT_OK
