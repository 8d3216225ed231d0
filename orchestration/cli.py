"""The ``orchestrate`` command line."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from orchestration.build import COMPONENTS, DEFAULT_OUT, build_all


def _build(args: argparse.Namespace) -> int:
    unknown = [name for name in args.component if name not in COMPONENTS]
    if unknown:
        print(f"orchestrate build: unknown component(s) {', '.join(unknown)}; "
              f"known: {', '.join(COMPONENTS)}", file=sys.stderr)
        return 2
    for fmu in build_all(Path(args.out), args.component or None):
        print(fmu)
    return 0


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="orchestrate", description="Build and run the NA-CPG / robotic fish co-simulation."
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    commands = parser.add_subparsers(dest="command", required=True)

    build = commands.add_parser("build", help="build the project's FMUs")
    build.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default: %(default)s)")
    build.add_argument("component", nargs="*",
                       help=f"components to build, of {', '.join(COMPONENTS)} (default: all)")
    build.set_defaults(handler=_build)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
