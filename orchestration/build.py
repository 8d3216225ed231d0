"""Build the project's FMUs with pythonfmu.

The slaves complete their own model descriptions (units, ranges, InitialUnknowns; see
``fmu_support``), so a build is pythonfmu's, run in a child interpreter. Each FMU carries a
digest of the sources it was built from (``resources/sources.sha256``): :func:`is_current` tells
a stale build, which matters more than usual because pythonfmu runs every FMU in the host's
interpreter, where an FMU built from other sources than its neighbours' shares their modules.
"""

from __future__ import annotations

import hashlib
import logging
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

logger = logging.getLogger(__name__)

COMPONENTS_DIR = Path(__file__).resolve().parents[1] / "components"
DEFAULT_OUT = Path("build") / "fmus"
DIGEST_ENTRY = "resources/sources.sha256"


@dataclass(frozen=True)
class Component:
    """One FMU of the project: its slave script and the folders shipped beside it."""

    name: str
    """Model name, which is also the FMU's file name and the slave's class name."""
    script: Path
    """The pythonfmu slave script."""
    project_files: tuple[Path, ...] = field(default=())
    """Packages copied into the FMU's resources, importable by the script."""
    handles_state: bool = False
    """The slave implements snapshot/restore: declare canGetAndSetFMUstate."""
    prepare: tuple[str, ...] = field(default=())
    """Arguments to the Python interpreter, run in the staging folder after the project files
    are copied there and before the FMU is packed (e.g. to compile a kernel into a package)."""


def _support() -> Path:
    return COMPONENTS_DIR / "fmu_support"


def _cpg(name: str, script: str) -> Component:
    folder = COMPONENTS_DIR / "nacpg_fmu"
    return Component(name, folder / script, (folder / "nacpg", folder / "cpg_slave.py", _support()),
                     handles_state=True)


COMPONENTS: dict[str, Component] = {
    "NACPG": _cpg("NACPG", "nacpg_slave.py"),
    "HopfCPG": _cpg("HopfCPG", "hopf_slave.py"),
    "RoboticFish": Component(
        "RoboticFish",
        COMPONENTS_DIR / "fish_fmu" / "fish_slave.py",
        (COMPONENTS_DIR / "fish_fmu" / "fish", _support()),
        handles_state=True,
        prepare=("-m", "fish.kernel", "fish"),
    ),
}
"""The built-in components by name; scenario files refer to them by these names."""


def source_digest(component: Component) -> str:
    """SHA-256 of the script, every project file and the prepare step, in a stable order."""
    digest = hashlib.sha256(" ".join([*component.prepare, str(component.handles_state)]).encode())
    for root in (component.script, *component.project_files):
        files = sorted(root.rglob("*")) if root.is_dir() else [root]
        for path in files:
            if path.is_file() and "__pycache__" not in path.parts and path.suffix not in (".pyc", ".so"):
                digest.update(str(path.relative_to(root.parent)).encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()


def is_current(component: Component, fmu: Path) -> bool:
    """True if ``fmu`` was built from the sources ``component`` has now."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            return archive.read(DIGEST_ENTRY).decode().strip() == source_digest(component)
    except (OSError, KeyError, zipfile.BadZipFile):
        return False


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
                   "-d", str(out_dir), *(["--handle-state"] if component.handles_state else []), *staged]
        _run_checked(command, component, "building")
    fmu = out_dir / f"{component.name}.fmu"
    with zipfile.ZipFile(fmu, "a") as archive:
        archive.writestr(DIGEST_ENTRY, source_digest(component) + "\n")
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
