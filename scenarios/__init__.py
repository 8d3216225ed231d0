"""The project's example scenarios, of its built-in components: the YAML files of the repository's
``scenarios/``, installed beside them as the package ``nacpg_cosim.scenarios`` (not the master's:
they name this project's FMUs). ``orchestrate example`` lists them and copies one out, to run or
edit; the RL env's default scenario is one of them."""

from __future__ import annotations

import re
from pathlib import Path

FOLDER = Path(__file__).parent
"""Where the example files are."""


def names() -> list[str]:
    """The examples' names: their file names without ``.yaml``, sorted."""
    return sorted(path.stem for path in FOLDER.glob("*.yaml"))


def example(name: str) -> Path:
    """The shipped file of the example ``name`` (``.yaml`` optional); KeyError if there is none."""
    stem = name.removesuffix(".yaml")
    if stem not in names():
        raise KeyError(f"no example scenario '{name}'; known: {', '.join(names())}")
    return FOLDER / f"{stem}.yaml"


_SENTENCE = re.compile(r"^(.*?(?<!Fig)(?<!e\.g)(?<!i\.e)\.)(?:\s|$)")
"""A text's first sentence: up to the first full stop that ends no abbreviation (``Fig. 2``)."""


def summary(name: str) -> str:
    """The first sentence of the example's leading comment (its first line with no full stop in
    it), or "" if it has none."""
    comment = []
    for line in example(name).read_text().splitlines():
        if not line.startswith("#"):
            break
        comment.append(line.removeprefix("#").strip())
    text = " ".join(comment)
    found = _SENTENCE.match(text)
    return found[1] if found else text
