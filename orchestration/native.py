"""Build the native flavour of a component: its C model behind the FMI 2.0 wrapper, no Python.

The pythonfmu flavour's model description is the single source of the interface: the native
FMU takes it as it is (names, value references, causality, variability, units, ranges, start
values, DefaultExperiment) and changes only what differs in truth: the model identifier's
binary, a GUID of its own, no execution tool, serializable state and the ``SourceFiles`` list.
From the same description :func:`variable_sources` generates ``variables.h`` (``VR_<name>``,
``MODEL_GUID``) and ``variables.c`` (the table the wrapper checks every call against), which
travel in ``sources/`` with the wrapper and the model, so any tool can compile the binary again
(for instance with ``fmpy.build.build_platform_binary``, which needs only the FMI headers).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree

NATIVE_DIR = Path(__file__).resolve().parents[1] / "components" / "fmu_native"
WRAPPER_SOURCES = (NATIVE_DIR / "fmi2_wrapper.c", NATIVE_DIR / "model.h", NATIVE_DIR / "variable_table.h")
"""The FMI 2.0 wrapper every native FMU shares."""
REALS_ONLY = NATIVE_DIR / "reals_only.c"
"""The Boolean and String functions of model.h for a model with Real variables only."""
CFLAGS = ("-O2", "-std=c99", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off",
          "-Wall", "-Wextra", "-Werror")
"""No -ffast-math, no fused multiply-add, no -march: the binary matches the Python reference
bit for bit and runs on any machine of its platform."""
GENERATION_TOOL = "nacpg-cosim native FMU build"
NAMESPACE = uuid.UUID("6f1c8a3e-2d4b-4c5e-9a7f-1b2c3d4e5f60")
"""GUIDs are uuid5(NAMESPACE, source digest): the same sources give the same GUID."""

_TYPES = {"Real": "TYPE_REAL", "Integer": "TYPE_INTEGER", "Boolean": "TYPE_BOOLEAN", "String": "TYPE_STRING"}
_CAUSALITIES = {"parameter": "CAUSALITY_PARAMETER", "calculatedParameter": "CAUSALITY_CALCULATED_PARAMETER",
                "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT", "local": "CAUSALITY_LOCAL",
                "independent": "CAUSALITY_INDEPENDENT"}
_VARIABILITIES = {"constant": "VARIABILITY_CONSTANT", "fixed": "VARIABILITY_FIXED", "tunable": "VARIABILITY_TUNABLE",
                  "discrete": "VARIABILITY_DISCRETE", "continuous": "VARIABILITY_CONTINUOUS"}


class NativeBuildError(RuntimeError):
    """The C compiler failed or is missing."""


def c_name(variable_name: str) -> str:
    """The C macro suffix of a variable: ``head.length`` -> ``head_length``."""
    return re.sub(r"\W", "_", variable_name)


def variable_sources(description: ElementTree.Element, guid: str) -> dict[str, str]:
    """``variables.h`` and ``variables.c`` for the model ``description`` (a modelDescription root)."""
    identifier = description.find("CoSimulation").get("modelIdentifier")
    rows, defines = [], []
    variables = description.find("ModelVariables").findall("ScalarVariable")
    for variable in variables:
        name, reference = variable.get("name"), int(variable.get("valueReference"))
        kind = next(child for child in variable if child.tag in _TYPES)
        bounds = [kind.get("min"), kind.get("max")]
        low, high = (f"{float(bound)!r}" if bound is not None else "0.0" for bound in bounds)
        has_low, has_high = (int(bound is not None) for bound in bounds)
        causality = _CAUSALITIES[variable.get("causality", "local")]
        variability = _VARIABILITIES[variable.get("variability", "continuous")]
        rows.append(f'    {{{reference}u, "{name}", {_TYPES[kind.tag]}, {causality}, {variability}, '
                    f'{has_low}, {has_high}, {low}, {high}, "{kind.get("unit", "")}"}},')
        defines.append(f"#define VR_{c_name(name)} {reference}u")
    guard = f"NACPG_COSIM_{identifier.upper()}_VARIABLES_H"
    header = "\n".join([
        f"/* Generated from {identifier}'s model description by {GENERATION_TOOL}; do not edit. */",
        f"#ifndef {guard}", f"#define {guard}", "", '#include "variable_table.h"', "",
        f'#define MODEL_IDENTIFIER "{identifier}"', f'#define MODEL_GUID "{guid}"',
        f"#define VARIABLE_COUNT {len(variables)}u", "", *defines, "",
        "extern const variable_info MODEL_VARIABLES[VARIABLE_COUNT];", "", "#endif", ""])
    table = "\n".join([
        f"/* Generated from {identifier}'s model description by {GENERATION_TOOL}; do not edit. */",
        '#include "variables.h"', "", "const variable_info MODEL_VARIABLES[VARIABLE_COUNT] = {", *rows, "};", ""])
    return {"variables.h": header, "variables.c": table}


def native_description(python_description: bytes, guid: str, sources: list[str]) -> bytes:
    """The pythonfmu flavour's model description, made true for the native binary."""
    root = ElementTree.fromstring(python_description)
    root.set("guid", guid)
    root.set("generationTool", GENERATION_TOOL)
    cosim = root.find("CoSimulation")
    for key, value in (("needsExecutionTool", "false"), ("canSerializeFMUstate", "true"),
                       ("canGetAndSetFMUstate", "true"), ("canNotUseMemoryManagementFunctions", "false"),
                       ("canHandleVariableCommunicationStepSize", "true")):
        cosim.set(key, value)
    for old in cosim.findall("SourceFiles"):
        cosim.remove(old)
    listed = ElementTree.SubElement(cosim, "SourceFiles")
    for name in sources:
        if name.endswith(".c"):
            ElementTree.SubElement(listed, "File", name=name)
    ElementTree.indent(root, "\t")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ElementTree.tostring(root, encoding="utf-8")


def fmi_include_dir() -> Path:
    """The FMI 2.0 headers that fmpy ships (fmi2Functions.h, ...)."""
    import fmpy  # the headers only: nothing of fmpy runs here

    return Path(fmpy.__file__).parent / "c-code"


def platform_folder() -> str:
    """FMI 2.0's binaries/ folder name for this machine."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    if sys.platform.startswith("win"):
        return f"win{bits}"
    return f"darwin{bits}" if sys.platform == "darwin" else f"linux{bits}"


def shared_library_suffix() -> str:
    return {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")


def find_compiler() -> str:
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise NativeBuildError("no C compiler found ($CC, cc or gcc) to build the native FMUs")
    return compiler


def compile_binary(sources: Path, identifier: str, target: Path) -> None:
    """Compile every .c file in ``sources`` into the shared library ``target``."""
    files = sorted(str(path) for path in sources.glob("*.c"))
    command = [find_compiler(), *CFLAGS, f"-I{sources}", f"-I{fmi_include_dir()}", "-o", str(target), *files, "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise NativeBuildError(f"compiling {identifier}'s native binary failed:\n{' '.join(command)}\n{result.stderr}")


def build_native(python_fmu: Path, model_sources: tuple[Path, ...], digest: str, target: Path,
                 digest_entry: str) -> Path:
    """The native FMU ``target`` for the component whose pythonfmu build is ``python_fmu``."""
    with zipfile.ZipFile(python_fmu) as archive:
        python_description = archive.read("modelDescription.xml")
    identifier = ElementTree.fromstring(python_description).find("CoSimulation").get("modelIdentifier")
    guid = "{" + str(uuid.uuid5(NAMESPACE, digest)) + "}"
    with tempfile.TemporaryDirectory(prefix="nacpg_native_") as scratch:
        sources = Path(scratch) / "sources"
        sources.mkdir()
        for path in (*WRAPPER_SOURCES, *model_sources):
            shutil.copy2(path, sources / path.name)
        description = ElementTree.fromstring(python_description)
        for name, text in variable_sources(description, guid).items():
            (sources / name).write_text(text)
        binary = Path(scratch) / "binaries" / platform_folder() / f"{identifier}{shared_library_suffix()}"
        binary.parent.mkdir(parents=True)
        compile_binary(sources, identifier, binary)
        names = sorted(path.name for path in sources.iterdir())
        target.parent.mkdir(parents=True, exist_ok=True)
        handle, packed = tempfile.mkstemp(suffix=".fmu", dir=target.parent)
        os.close(handle)
        with zipfile.ZipFile(packed, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("modelDescription.xml", native_description(python_description, guid, names))
            for name in names:
                archive.write(sources / name, f"sources/{name}")
            archive.write(binary, f"binaries/{platform_folder()}/{binary.name}")
            archive.writestr(digest_entry, digest + "\n")
        os.replace(packed, target)
    return target
