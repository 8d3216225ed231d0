"""Write the FMU variable tables into the component READMEs, from the FMUs' model descriptions.

The tables are what a host reads: the model description of each pythonfmu FMU, read by the
master's :class:`~nacpg_cosim.orchestration.fmi.FmuModel` (the native FMI 2.0 and 3.0 builds take
theirs from it, so one table serves every flavour). Each table sits
between two markers in a README, ``<!-- BEGIN <table> (docs/tables.py) -->`` and
``<!-- END <table> -->``; everything between them is replaced.

With the venv active (``. .venv/bin/activate``):

    python docs/tables.py            # build the FMUs if they are stale, rewrite the tables
    python docs/tables.py --check    # exit 1, naming each README and table that differs

``tests/project/test_docs.py`` fails when a README's table differs from the generated one.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from nacpg_cosim.orchestration.fmi import INTEGER_RANGES, FmuModel, Variable

REPOSITORY = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Table:
    """One generated table: which FMU, which of its variables, and the README that holds it."""

    name: str
    """The marker's name, e.g. ``NACPG variables``."""
    fmu: str
    """The built-in FMU it describes, e.g. ``python/NACPG``."""
    causalities: tuple[str, ...]
    readme: str
    """Path of the README, relative to the repository."""


TABLES = (
    Table("NACPG variables", "python/NACPG", ("input", "parameter", "output"), "components/nacpg_fmu/README.md"),
    Table("HopfCPG variables", "python/HopfCPG", ("input", "parameter", "output"), "components/nacpg_fmu/README.md"),
    Table("RoboticFish variables", "python/RoboticFish", ("input", "output"), "components/fish_fmu/README.md"),
    Table("RoboticFish parameters", "python/RoboticFish", ("parameter",), "components/fish_fmu/README.md"),
    Table("HeadingController variables", "python/HeadingController", ("input", "parameter", "output"),
          "components/heading_fmu/README.md"),
)
HEADER = ("| Name | Causality | Variability | Type | Unit | Start | Range | Description |\n"
          "|---|---|---|---|---|---|---|---|\n")


def render(fmu: Path, causalities: tuple[str, ...]) -> str:
    """The Markdown table of the variables of ``fmu`` with these causalities, in their order."""
    rows = [HEADER]
    for variable in FmuModel(fmu).variables.values():
        if variable.causality not in causalities:
            continue
        cells = (variable.name, variable.causality, variable.variability, variable.type,
                 variable.unit or "", _start(variable), _range(variable), variable.description or "")
        rows.append("| " + " | ".join(cells) + " |\n")
    return "".join(rows)


def _start(variable: Variable) -> str:
    if variable.start is None:
        return ""
    if variable.type == "String":
        return f'"{variable.start}"'
    if variable.type == "Real":
        return f"{float(variable.start):.6g}"
    return str(variable.start).lower()


def _range(variable: Variable) -> str:
    """The declared minimum and maximum, without the limits an integer type has anyway; the
    component README says which bounds are open."""
    lowest, highest = INTEGER_RANGES.get(variable.type, (None, None))
    low = None if variable.minimum == lowest else variable.minimum
    high = None if variable.maximum == highest else variable.maximum
    if low is None and high is None:
        return ""
    if high is None:
        return f">= {float(low):.6g}"
    if low is None:
        return f"<= {float(high):.6g}"
    return f"{float(low):.6g} .. {float(high):.6g}"


def markers(name: str) -> tuple[str, str]:
    return f"<!-- BEGIN {name} (docs/tables.py) -->\n", f"<!-- END {name} -->"


def replace_table(text: str, name: str, table: str) -> str:
    """``text`` with the table between the markers of ``name`` replaced; ValueError without them."""
    begin, end = markers(name)
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    if not pattern.search(text):
        raise ValueError(f"no markers for the table {name!r}: add {begin.strip()} and {end}")
    return pattern.sub(lambda _: begin + table + end, text, count=1)


def rendered(fmus: dict[str, Path], repository: Path = REPOSITORY) -> dict[str, tuple[str, str]]:
    """Each README (by path in the repository) as it is and as it should be, given the FMU file
    of each built-in name."""
    readmes: dict[str, tuple[str, str]] = {}
    for table in TABLES:
        current, wanted = readmes.get(table.readme) or ((repository / table.readme).read_text(),) * 2
        readmes[table.readme] = current, replace_table(wanted, table.name, render(fmus[table.fmu], table.causalities))
    return readmes


def differences(readmes: dict[str, tuple[str, str]]) -> list[str]:
    """Which tables of which READMEs differ from the generated ones."""
    problems = []
    for table in TABLES:
        current, wanted = readmes[table.readme]
        begin, end = markers(table.name)
        if _between(current, begin, end) != _between(wanted, begin, end):
            problems.append(f"{table.readme}: the table {table.name!r} differs from the model description "
                            f"of {table.fmu}.fmu; run python docs/tables.py")
    return problems


def _between(text: str, begin: str, end: str) -> str:
    start = text.index(begin)
    return text[start:text.index(end, start)]


def built_fmus() -> dict[str, Path]:
    """The FMU of each table, built into the per-user cache unless a current one is there."""
    from nacpg_cosim.components.build import COMPONENTS, build_component, cache_dir, is_current

    fmus = {}
    for key in sorted({table.fmu for table in TABLES}):
        fmu = cache_dir() / f"{key}.fmu"
        if not is_current(COMPONENTS[key], fmu):
            fmu = build_component(COMPONENTS[key], cache_dir())
        fmus[key] = fmu
    return fmus


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a table differs")
    args = parser.parse_args(argv)
    readmes = rendered(built_fmus())
    problems = differences(readmes)
    if args.check:
        for problem in problems:
            print(problem, file=sys.stderr)
        return 1 if problems else 0
    for readme, (current, wanted) in readmes.items():
        if wanted != current:
            (REPOSITORY / readme).write_text(wanted)
            print(f"rewrote {readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
