"""Build the project's FMUs with pythonfmu.

The slaves complete their own model descriptions (units, ranges, InitialUnknowns; see
``fmu_support``), so a build is pythonfmu's, run in a child interpreter.
"""

from __future__ import annotations

import logging
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

logger = logging.getLogger(__name__)

COMPONENTS_DIR = Path(__file__).resolve().parents[1] / "components"
DEFAULT_OUT = Path("build") / "fmus"


@dataclass(frozen=True)
class Component:
    """One FMU of the project: its slave script and the folders shipped beside it."""

    name: str
    """Model name, which is also the FMU's file name and the slave's class name."""
    script: Path
    """The pythonfmu slave script."""
    project_files: tuple[Path, ...] = field(default=())
    """Packages copied into the FMU's resources, importable by the script."""
    prepare: tuple[str, ...] = field(default=())
    """Arguments to the Python interpreter, run in the staging folder after the project files
    are copied there and before the FMU is packed (e.g. to compile a kernel into a package)."""


def _support() -> Path:
    return COMPONENTS_DIR / "fmu_support"


def _cpg(name: str, script: str) -> Component:
    folder = COMPONENTS_DIR / "nacpg_fmu"
    return Component(name, folder / script, (folder / "nacpg", folder / "cpg_slave.py", _support()))


COMPONENTS: dict[str, Component] = {
    "NACPG": _cpg("NACPG", "nacpg_slave.py"),
    "HopfCPG": _cpg("HopfCPG", "hopf_slave.py"),
    "RoboticFish": Component(
        "RoboticFish",
        COMPONENTS_DIR / "fish_fmu" / "fish_slave.py",
        (COMPONENTS_DIR / "fish_fmu" / "fish", _support()),
        prepare=("-m", "fish.kernel", "fish"),
    ),
}
"""The built-in components by name; scenario files refer to them by these names."""


def build_component(component: Component, out_dir: Path) -> Path:
    """Build one FMU into ``out_dir`` and return its path.

    The pythonfmu builder imports the slave script to read its variables, so the build runs in
    a child interpreter: the caller's ``sys.modules`` never holds a slave module, which would
    otherwise shadow the copy inside the FMU.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="nacpg_build_") as scratch:
        staged = []
        for source in component.project_files:
            target = Path(scratch) / source.name
            if source.is_dir():
                shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            else:
                shutil.copy2(source, target)
            staged.append(str(target))
        if component.prepare:
            _run_checked([sys.executable, *component.prepare], component, "preparing", cwd=scratch)
        command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(component.script),
                   "-d", str(out_dir), *staged]
        _run_checked(command, component, "building")
    fmu = out_dir / f"{component.name}.fmu"
    logger.info("built %s", fmu)
    return fmu


def _run_checked(command: list[str], component: Component, stage: str, cwd: str | None = None) -> None:
    """Run ``command``; log its output, and raise with it if it fails."""
    result = subprocess.run(command, capture_output=True, text=True, cwd=cwd)
    if result.returncode != 0:
        raise RuntimeError(
            f"{stage} {component.name}.fmu failed:\n{result.stdout}\n{result.stderr}"
        )
    if result.stdout.strip():
        logger.info("%s %s: %s", stage, component.name, result.stdout.strip())


def build_all(out_dir: Path = DEFAULT_OUT, names: list[str] | None = None) -> list[Path]:
    """Build the named components (all by default) and return the FMU paths."""
    selected = names or list(COMPONENTS)
    unknown = [name for name in selected if name not in COMPONENTS]
    if unknown:
        raise KeyError(f"unknown component(s) {unknown}; known: {sorted(COMPONENTS)}")
    return [build_component(COMPONENTS[name], Path(out_dir)) for name in selected]
