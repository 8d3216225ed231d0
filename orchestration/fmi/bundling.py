"""The Python modules that pythonfmu FMUs bring into the host's one interpreter.

pythonfmu imports an FMU's modules by name (its slave script, its project packages) into the one
interpreter of the process, so two FMUs that bundle a module of the same name share whichever
copy was imported first. That is right only if both bundle the same files: the master refuses
an FMU whose module differs from one already in the process (:func:`bundled_conflict`). The
host's own code is ``nacpg_cosim.*`` and never takes an FMU's place.
"""

from __future__ import annotations

import hashlib
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from nacpg_cosim.orchestration.errors import ConfigError, Problem
from nacpg_cosim.orchestration.pythonfmu_exit import RUNTIMES

if TYPE_CHECKING:
    from nacpg_cosim.orchestration.fmi.description import FmuModel

PYTHONFMU_MARKER = "resources/slavemodule.txt"
"""The file that makes an FMU a pythonfmu (or pythonfmu3) one."""

_BUNDLED: dict[str, tuple[str, Path]] = {}
"""Each Python module that a pythonfmu FMU instantiated in this process bundles, with its digest
and that FMU (the first to bring it): see :func:`claim_bundled_modules`."""


def bundled_modules(path: Path) -> dict[str, str]:
    """For the pythonfmu FMU at ``path``, each top-level Python module it bundles in resources/
    (its slave script, its project packages) with a digest of its files; empty for any other FMU.
    The runtime that pythonfmu and pythonfmu3 bundle in every FMU is left out."""
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        if PYTHONFMU_MARKER not in names:
            return {}
        digests: dict[str, hashlib._Hash] = {}
        for name in sorted(names):
            parts = name.split("/")
            if parts[0] != "resources" or len(parts) < 2 or "__pycache__" in parts:
                continue
            top = parts[1].removesuffix(".py") if len(parts) == 2 else parts[1]
            if top in (*RUNTIMES, "binaries") or (len(parts) == 2 and not parts[1].endswith(".py")):
                continue
            digest = digests.setdefault(top, hashlib.sha256())
            digest.update(name.encode() + b"\0" + archive.read(name))
    return {top: digest.hexdigest() for top, digest in digests.items()}


def bundled_conflict(model: FmuModel, neighbours: Sequence[FmuModel] = ()) -> str | None:
    """Why the pythonfmu FMU ``model`` cannot run beside ``neighbours`` and the FMUs already
    instantiated in this process; None if it can."""
    seen = dict(_BUNDLED)
    for neighbour in neighbours:
        for module, digest in neighbour.python_modules.items():
            seen.setdefault(module, (digest, neighbour.path))
    for module, digest in model.python_modules.items():
        first_digest, first = seen.get(module, (digest, model.path))
        if first_digest != digest:
            return (f"{model.path} and {first} bundle different versions of the Python module '{module}': "
                    f"pythonfmu imports both into the one interpreter of a process, where {model.path.name} "
                    f"would run the copy of {first.name}; build both from the same sources")
    return None


def claim_bundled_modules(model: FmuModel) -> None:
    """Register the Python modules the pythonfmu FMU ``model`` brings into the process, after
    :func:`bundled_conflict` found none that clashes; ConfigError if one does."""
    conflict = bundled_conflict(model)
    if conflict is not None:
        raise ConfigError([Problem(conflict)])
    for module, digest in model.python_modules.items():
        _BUNDLED.setdefault(module, (digest, model.path))
