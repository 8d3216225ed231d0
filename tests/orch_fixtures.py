"""Small pythonfmu FMUs for testing the generic master, built once per source version.

pythonfmu's ``Real`` declares no unit, min or max, so :func:`build_fixture` writes those into
the model description after the build, as a tool that knows them would.
"""

from __future__ import annotations

import hashlib
import string
import subprocess
import sys
import tempfile
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest
from pythonfmu.builder import FmuBuilder

from nacpg_cosim.components import native_build
from nacpg_cosim.components.build import COMPONENTS, Component, build_component

FIXTURES = Path(__file__).parent / "fixtures"
SINE_GAIN = textwrap.dedent("""\
    name: sine-gain
    stop_time: 1.0
    components:
      src:
        fmu: $OrchSine
        start: {amplitude: 0.5, omega: 1 Hz}
      g:
        fmu: $OrchGain
        start: {k: 3}
    connections:
      - src.y -> g.u
    outputs: [src.y, g.y, g.integral]
    """)
"""A sine into a gain with an integral (the fixture FMUs OrchSine and OrchGain), 1 s: the scenario
of the command line's tests (:func:`write_scenario` fills in the FMUs)."""

ANNOTATIONS: dict[str, dict[str, dict[str, str]]] = {
    "OrchSine": {"amplitude": {"unit": "rad", "min": "0", "max": "100"},
                 "omega": {"unit": "rad/s"}, "y": {"unit": "rad"}, "t": {"unit": "s"}},
    "OrchGain": {"u": {"unit": "rad"}, "y": {"unit": "rad"}, "k": {"min": "-5", "max": "5"}},
    "OrchFail": {"fail_at": {"unit": "s"}, "end_at": {"unit": "s"}, "crash_at": {"unit": "s"}},
    "OrchSlow20": {},
    "OrchTypes2": {"mode": {"enumeration": "Parity"}},
}
"""Per fixture, the attributes added to each variable's type element (``<Real>``, ...);
``enumeration`` turns an Integer into an Enumeration of that declared type (pythonfmu has none),
whose items are odd (1) and even (2)."""

SCRIPTS = {"OrchSine": "orch_sine.py", "OrchGain": "orch_gain.py", "OrchFail": "orch_fail.py",
           "OrchSlow20": "orch_slow20.py", "OrchTypes2": "orch_types2.py"}


def edit_description(fmu: Path, edit: Callable[[ET.Element], None]) -> None:
    """Rewrite ``fmu`` with its model description changed in place by ``edit(root)``."""
    with zipfile.ZipFile(fmu) as archive:
        entries = {info.filename: archive.read(info.filename) for info in archive.infolist()}
    root = ET.fromstring(entries["modelDescription.xml"])
    edit(root)
    entries["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in entries.items():
            archive.writestr(name, data)


def annotate(fmu: Path, attributes: dict[str, dict[str, str]]) -> None:
    """Add unit/min/max attributes to the variables of ``fmu``'s model description, and make
    Enumerations."""
    edit_description(fmu, lambda root: _annotate(root, attributes))


def _annotate(root: ET.Element, attributes: dict[str, dict[str, str]]) -> None:
    units, enumerations = set(), set()
    for variable in root.iter("ScalarVariable"):
        element = variable[0]
        for key, value in attributes.get(variable.get("name"), {}).items():
            if key == "enumeration":
                element.tag = "Enumeration"
                element.set("declaredType", value)
                enumerations.add(value)
                continue
            element.set(key, value)
            if key == "unit":
                units.add(value)
    position = list(root).index(root.find("CoSimulation")) + 1  # the schema's order follows
    if units:
        definitions = ET.Element("UnitDefinitions")
        for unit in sorted(units):
            ET.SubElement(definitions, "Unit", name=unit)
        root.insert(position, definitions)
        position += 1
    if enumerations:
        types = ET.Element("TypeDefinitions")
        for name in sorted(enumerations):
            items = ET.SubElement(ET.SubElement(types, "SimpleType", name=name), "Enumeration")
            for item, value in (("odd", "1"), ("even", "2")):
                ET.SubElement(items, "Item", name=item, value=value)
        root.insert(position, types)


def build_fixture(name: str) -> Path:
    """The fixture FMU ``name``, built into a cache folder keyed by its sources."""
    script = FIXTURES / SCRIPTS[name]
    digest = hashlib.sha256()
    for source in (script, Path(__file__)):
        digest.update(source.read_bytes())
    out = Path(tempfile.gettempdir()) / "orch_fixture_fmus" / digest.hexdigest()[:16]
    fmu = out / f"{name}.fmu"
    if not fmu.exists():
        staging = out / "staging"
        built = build_component(Component(name, script), staging)
        annotate(built, ANNOTATIONS[name])
        built.replace(fmu)
    return fmu


def all_fixtures() -> dict[str, Path]:
    """Every fixture FMU by model name (conftest's ``fixture_fmus``)."""
    if not FmuBuilder.has_binary():
        pytest.skip("pythonfmu has no binary for this platform")
    return {name: build_fixture(name) for name in SCRIPTS}


def native_counter(folder: Path, once_per_process: bool) -> Path:
    """OrchCounter built natively into ``folder`` (its C model counts steps in a global variable),
    declaring canBeInstantiatedOnlyOncePerProcess as ``once_per_process`` says."""
    component = Component("OrchCounter", FIXTURES / "orch_counter.py",
                          native_sources=(FIXTURES / "orch_counter.c", native_build.REALS_ONLY))
    fmu = build_component(component, folder)
    flag = "true" if once_per_process else "false"
    edit_description(fmu, lambda root: root.find("CoSimulation").set("canBeInstantiatedOnlyOncePerProcess", flag))
    return fmu


def write_scenario(folder: Path, text: str, fmus: dict[str, Path], name: str = "s.yaml") -> Path:
    """Write a scenario whose ``$OrchSine``-style placeholders become the fixture FMU paths."""
    path = folder / name
    path.write_text(string.Template(textwrap.dedent(text)).substitute(fmus))
    return path


def require_fish() -> None:
    """Skip unless RoboticFish is a built-in component (it is built on demand)."""
    if "RoboticFish" not in COMPONENTS:
        pytest.skip("RoboticFish is not a built-in component yet (the fish branch is not merged)")


FMI3_SCRIPTS = {"OrchTypes3": "orch_types3.py", "OrchArrays3": "orch_arrays3.py"}
"""The FMI 3.0 fixtures, built with pythonfmu3."""


def build_fmi3_fixture(name: str) -> Path:
    """The FMI 3.0 fixture FMU ``name`` (pythonfmu3), built into a cache folder keyed by its
    source; skips the test if pythonfmu3 is missing or has no binary for this platform."""
    builder = pytest.importorskip("pythonfmu3.builder", reason="pythonfmu3 is not installed")
    if not builder.FmuBuilder.has_binary():
        pytest.skip("pythonfmu3 has no binary for this platform")
    script = FIXTURES / FMI3_SCRIPTS[name]
    out = Path(tempfile.gettempdir()) / "orch_fixture_fmus" / hashlib.sha256(script.read_bytes()).hexdigest()[:16]
    fmu = out / f"{name}.fmu"
    if not fmu.exists():
        staging = out / "staging"
        staging.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, "-m", "pythonfmu3", "build", "-f", str(script), "-d", str(staging)],
                       check=True, capture_output=True)
        (staging / fmu.name).replace(fmu)
    return fmu


C_FIXTURES = {"OrchBinary3": "orch_binary3"}
"""The FMI 3.0 fixtures written in C (what pythonfmu3 cannot declare): a folder of .c files and
the modelDescription.xml."""


def build_c_fixture(name: str) -> Path:
    """The C fixture FMU ``name``, compiled as the project's native FMUs are
    (:func:`nacpg_cosim.components.native_build.compile_binary`, FMI 3.0), into a cache folder keyed by
    its sources; skips the test if there is no C compiler."""
    from nacpg_cosim.components.native_build import (
        NativeBuildError,
        compile_binary,
        platform_folder,
        shared_library_suffix,
    )

    folder = FIXTURES / C_FIXTURES[name]
    digest = hashlib.sha256()
    for source in sorted(folder.iterdir()):
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    fmu = Path(tempfile.gettempdir()) / "orch_fixture_fmus" / digest.hexdigest()[:16] / f"{name}.fmu"
    if not fmu.exists():
        fmu.parent.mkdir(parents=True, exist_ok=True)
        library = fmu.parent / f"{name}{shared_library_suffix()}"
        try:
            compile_binary(folder, name, library)
        except NativeBuildError as error:
            pytest.skip(str(error))
        staging = fmu.with_suffix(".part")
        with zipfile.ZipFile(staging, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.write(folder / "modelDescription.xml", "modelDescription.xml")
            archive.write(library, f"binaries/{platform_folder('3.0')}/{library.name}")
            for source in folder.glob("*.c"):
                archive.write(source, f"sources/{source.name}")
        staging.replace(fmu)
    return fmu


def description_only_fmu(folder: Path, name: str, variables: str, extra: str = "") -> Path:
    """An FMI 3.0 co-simulation FMU that is only a model description (no binary): enough for
    what ``validate`` checks before instantiating. ``variables`` is the ModelVariables' XML."""
    text = (f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiModelDescription fmiVersion="3.0" modelName="{name}" instantiationToken="{{{name}}}">\n'
            f'<CoSimulation modelIdentifier="{name}"/>\n{extra}\n'
            f'<ModelVariables>\n{textwrap.dedent(variables)}\n</ModelVariables>\n'
            '<ModelStructure/>\n</fmiModelDescription>\n')
    path = folder / f"{name}.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml", text)
    return path
