"""The import boundaries of the installed package, read from every module's imports with ``ast``
(those inside functions too), so that a boundary crossed fails naming the module and the import:

- the generic master (``orchestration``) imports nothing of this project's components, models,
  scenarios or RL, but through one module, ``orchestration/builtin.py``, which wires the
  built-in components (and imports no model or RL itself); so rl sits on orchestration, never
  the reverse;
- the model code (the ``nacpg``, ``fish`` and ``heading`` packages) imports no FMI or Gym library;
- fmpy is imported only by the master's FMI package, ``nacpg_cosim.orchestration.fmi``, and by
  the builder for the FMI C headers fmpy ships.
"""

from __future__ import annotations

import ast

import package_modules
import pytest

PROJECT = "nacpg_cosim"
MASTER = f"{PROJECT}.orchestration"
WIRING = f"{MASTER}.builtin"
OF_THE_PROJECT = tuple(f"{PROJECT}.{name}" for name in ("components", "fish", "heading", "nacpg", "rl", "scenarios"))
"""What the generic master does not import (but through WIRING)."""
WIRED = (f"{PROJECT}.components", f"{PROJECT}.scenarios")
"""What WIRING imports of the project."""
MODELS = tuple(f"{PROJECT}.{name}" for name in ("fish", "heading", "nacpg"))
NOT_IN_MODELS = ("fmpy", "pythonfmu", "pythonfmu3", "gymnasium", "stable_baselines3")
FMPY_USERS = f"{MASTER}.fmi"
"""The master's FMI package."""
FMPY_HEADERS = f"{PROJECT}.components.native_build"
"""The builder, which compiles the native FMUs against the FMI headers fmpy ships (and runs
nothing of fmpy)."""


def within(name: str, packages: tuple[str, ...] | str) -> bool:
    """``name`` is one of ``packages`` or inside one."""
    return any(name == package or name.startswith(package + ".") for package in
               ((packages,) if isinstance(packages, str) else packages))


def imports(tree: ast.AST) -> list[tuple[str, tuple[str, ...], int]]:
    """Every import of a module: as written, the names it may import and its line
    (``from a import b`` imports ``a``, and ``a.b`` if that is a module)."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(f"import {alias.name}", (alias.name,), node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            found += [(f"from {node.module} import {alias.name}", (node.module, f"{node.module}.{alias.name}"),
                       node.lineno) for alias in node.names]
    return found


def crossing(module: str, names: tuple[str, ...]) -> str | None:
    """Which boundary ``module`` crosses by importing ``names``, if any."""
    def any_within(packages: tuple[str, ...] | str) -> bool:
        return any(within(name, packages) for name in names)

    if within(module, MASTER) and module != WIRING and any_within(OF_THE_PROJECT):
        return f"the master imports the project only through {WIRING}"
    if module == WIRING and any(within(name, OF_THE_PROJECT) and not within(name, WIRED) for name in names):
        return "the wiring imports the builder and the scenarios only"
    if within(module, MODELS) and any_within(NOT_IN_MODELS):
        return "model code imports no FMI or Gym library"
    if any_within("fmpy") and not within(module, FMPY_USERS) and module != FMPY_HEADERS:
        return f"fmpy is imported only in {FMPY_USERS}"
    return None


def violations(module: str, tree: ast.AST) -> list[str]:
    """What ``module`` imports across a boundary, one line each, naming the module and the import."""
    return [f"{module}, line {line}: {text}: {rule}" for text, names, line in imports(tree)
            if (rule := crossing(module, names))]


@pytest.fixture(scope="module")
def installed() -> dict[str, ast.AST]:
    return {module: ast.parse(package_modules.source(module).read_text())
            for module in package_modules.modules()}


def test_every_module_of_the_package_keeps_to_the_boundaries(installed):
    assert {WIRING, f"{MASTER}.cli", f"{PROJECT}.rl.env", f"{PROJECT}.fish.model"} <= installed.keys()
    assert [line for module, tree in installed.items() for line in violations(module, tree)] == []


def test_the_wiring_is_the_master_s_one_importer_of_the_project_and_small(installed):
    importers = {module for module, tree in installed.items() if within(module, MASTER)
                 and any(within(name, OF_THE_PROJECT) for _, names, _ in imports(tree) for name in names)}
    assert importers == {WIRING}
    assert len(package_modules.source(WIRING).read_text().splitlines()) < 150


@pytest.mark.parametrize("module, source, message", [
    (f"{MASTER}.cli", "def f():\n    from nacpg_cosim.components.build import build_all\n",
     f"{MASTER}.cli, line 2: from nacpg_cosim.components.build import build_all: the master imports"),
    (f"{MASTER}.sweep.runner", "import nacpg_cosim.rl.env\n",
     f"{MASTER}.sweep.runner, line 1: import nacpg_cosim.rl.env: the master imports"),
    (f"{MASTER}.execution", "from nacpg_cosim import fish\n",
     f"{MASTER}.execution, line 1: from nacpg_cosim import fish: the master"),
    (WIRING, "from nacpg_cosim.fish import model\n",
     f"{WIRING}, line 1: from nacpg_cosim.fish import model: the wiring"),
    (f"{PROJECT}.fish.model", "import gymnasium as gym\n",
     f"{PROJECT}.fish.model, line 1: import gymnasium: model code imports no FMI or Gym library"),
    (f"{PROJECT}.nacpg.hopf", "from pythonfmu import Fmi2Slave\n",
     f"{PROJECT}.nacpg.hopf, line 1: from pythonfmu import Fmi2Slave: model code"),
    (f"{MASTER}.system", "from fmpy import extract\n",
     f"{MASTER}.system, line 1: from fmpy import extract: fmpy is imported only"),
    (f"{PROJECT}.rl.swim", "import fmpy.fmi2\n", f"{PROJECT}.rl.swim, line 1: import fmpy.fmi2: fmpy"),
    (f"{MASTER}.fmu", "from fmpy import extract\n", f"{MASTER}.fmu, line 1: from fmpy import extract: fmpy"),
])
def test_a_crossing_fails_naming_the_module_and_the_import(module, source, message):
    found = violations(module, ast.parse(source))
    assert len(found) == 1 and found[0].startswith(message), found


@pytest.mark.parametrize("module, source", [
    (f"{MASTER}.fmi.instance", "from fmpy.fmi2 import fmi2OK\n"),
    (WIRING, "from nacpg_cosim.components.build import BuiltinLocator\nfrom nacpg_cosim import scenarios\n"),
    (f"{PROJECT}.rl.env", "from nacpg_cosim.orchestration.execution import Execution\n"),
    (f"{PROJECT}.components.build", "from nacpg_cosim.orchestration.locks import open_lock\n"),
])
def test_what_the_boundaries_allow_passes(module, source):
    assert violations(module, ast.parse(source)) == []
