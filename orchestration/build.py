"""Build the project's FMUs with pythonfmu and make their model descriptions valid FMI 2.0.

pythonfmu 0.7.0 leaves ``ModelStructure/InitialUnknowns`` out, which ``fmpy validate`` rejects:
:func:`add_initial_unknowns` adds every output whose start value is computed by the FMU.
"""

from __future__ import annotations

import logging
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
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


COMPONENTS: dict[str, Component] = {
    "NACPG": Component(
        "NACPG",
        COMPONENTS_DIR / "nacpg_fmu" / "nacpg_slave.py",
        (COMPONENTS_DIR / "nacpg_fmu" / "nacpg", _support()),
    ),
    "HopfCPG": Component(
        "HopfCPG",
        COMPONENTS_DIR / "nacpg_fmu" / "hopf_slave.py",
        (COMPONENTS_DIR / "nacpg_fmu" / "nacpg", _support()),
    ),
}
"""The built-in components by name; scenario files refer to them by these names."""


def add_initial_unknowns(fmu: Path) -> None:
    """Rewrite ``fmu`` so that ModelStructure lists its outputs as InitialUnknowns."""
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: archive.read(info.filename) for info in archive.infolist()}
    root = ET.fromstring(entries["modelDescription.xml"])
    variables = root.find("ModelVariables")
    structure = root.find("ModelStructure")
    assert variables is not None and structure is not None
    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    unknowns = ET.SubElement(structure, "InitialUnknowns")
    for index, variable in enumerate(variables.findall("ScalarVariable"), start=1):
        if variable.get("causality") == "output" and variable.get("initial") != "exact":
            ET.SubElement(unknowns, "Unknown", index=str(index))
    ET.indent(root)
    entries["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)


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
            shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            staged.append(str(target))
        command = [sys.executable, "-m", "pythonfmu", "build", "-f", str(component.script),
                   "-d", str(out_dir), *staged]
        result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(
            f"building {component.name}.fmu failed:\n{result.stdout}\n{result.stderr}"
        )
    fmu = out_dir / f"{component.name}.fmu"
    add_initial_unknowns(fmu)
    logger.info("built %s", fmu)
    return fmu


def build_all(out_dir: Path = DEFAULT_OUT, names: list[str] | None = None) -> list[Path]:
    """Build the named components (all by default) and return the FMU paths."""
    selected = names or list(COMPONENTS)
    unknown = [name for name in selected if name not in COMPONENTS]
    if unknown:
        raise KeyError(f"unknown component(s) {unknown}; known: {sorted(COMPONENTS)}")
    return [build_component(COMPONENTS[name], Path(out_dir)) for name in selected]
