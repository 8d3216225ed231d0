"""The example scenarios shipped with the package (the repository's ``scenarios/``, installed as
``nacpg_cosim.orchestration.scenarios``): ``orchestrate example`` lists them and copies one out, to run or edit."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

FOLDER = Path(resources.files("nacpg_cosim.orchestration.scenarios"))


def names() -> list[str]:
    """The examples' names: their file names without ``.yaml``, sorted."""
    return sorted(path.stem for path in FOLDER.glob("*.yaml"))


def example(name: str) -> Path:
    """The shipped file of the example ``name`` (``.yaml`` optional); KeyError if there is none."""
    stem = name.removesuffix(".yaml")
    if stem not in names():
        raise KeyError(f"no example scenario '{name}'; known: {', '.join(names())}")
    return FOLDER / f"{stem}.yaml"


def summary(name: str) -> str:
    """The first line of the example's leading comment, or "" if it has none."""
    first = example(name).read_text().partition("\n")[0]
    return first.removeprefix("#").strip() if first.startswith("#") else ""
