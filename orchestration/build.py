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


def _support() -> Path:
    return COMPONENTS_DIR / "fmu_support"


def _cpg(name: str, script: str) -> Component:
    folder = COMPONENTS_DIR / "nacpg_fmu"
    return Component(name, folder / script, (folder / "nacpg", folder / "cpg_slave.py", _support()))


COMPONENTS: dict[str, Component] = {
    "NACPG": _cpg("NACPG", "nacpg_slave.py"),
    "HopfCPG": _cpg("HopfCPG", "hopf_slave.py"),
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
        command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(component.script),
                   "-d", str(out_dir), *staged]
        result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(
            f"building {component.name}.fmu failed:\n{result.stdout}\n{result.stderr}"
        )
    fmu = out_dir / f"{component.name}.fmu"
    logger.info("built %s", fmu)
    return fmu


def build_all(out_dir: Path = DEFAULT_OUT, names: list[str] | None = None) -> list[Path]:
    """Build the named components (all by default) and return the FMU paths."""
    selected = names or list(COMPONENTS)
    unknown = [name for name in selected if name not in COMPONENTS]
    if unknown:
        raise KeyError(f"unknown component(s) {unknown}; known: {sorted(COMPONENTS)}")
    return [build_component(COMPONENTS[name], Path(out_dir)) for name in selected]
