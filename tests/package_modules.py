"""The installed package's modules, by name: every module of every package pyproject.toml installs."""

from __future__ import annotations

import importlib.util
import pkgutil
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def packages() -> list[str]:
    """The packages pyproject.toml installs (``nacpg_cosim.orchestration``, ...)."""
    return tomllib.loads(PYPROJECT.read_text())["tool"]["setuptools"]["packages"]


def modules() -> list[str]:
    """Every module of those packages, the packages' own ``__init__`` included, found without
    importing any (an editable install's ``nacpg_cosim`` cannot be walked as a whole)."""
    found = []
    for package in packages():
        found.append(package)
        spec = importlib.util.find_spec(package)
        found += [info.name for info in pkgutil.iter_modules(spec.submodule_search_locations, f"{package}.")
                  if not info.ispkg]
    return sorted(found)


def source(module: str) -> Path:
    """The file a module is read from."""
    return Path(importlib.util.find_spec(module).origin)
