"""Nothing is computed at import: importing every module of the package reads no C source and
resolves no FMU folder; the per-user cache is resolved when first used, once per process."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import package_modules
import platformdirs

from nacpg_cosim.components import build

IMPORT_EVERYTHING = """
import importlib, json, sys

opened = []
sys.addaudithook(lambda event, args: opened.append(str(args[0]))
                 if event == "open" and str(args[0]).endswith((".c", ".h")) else None)
from nacpg_cosim.components import build

modules = sys.argv[1:]
for name in modules:
    importlib.import_module(name)
at_import = (list(opened), build.cache_dir.cache_info().misses)
folder = build.cache_dir()
print(json.dumps({"modules": modules, "sources_read": at_import[0], "resolved": at_import[1],
                  "read_when_used": len(opened), "folder": str(folder)}))
"""


def test_importing_every_module_reads_no_source_and_resolves_no_folder():
    command = [sys.executable, "-c", IMPORT_EVERYTHING, *package_modules.modules()]
    found = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert {"nacpg_cosim.components.build", "nacpg_cosim.orchestration.cli", "nacpg_cosim.rl.env",
            "nacpg_cosim.rl.swim", "nacpg_cosim.components.embedded"} <= set(found["modules"])
    assert found["sources_read"] == []
    assert found["resolved"] == 0
    # the audit hook does see the sources read: resolving the folder hashes every C source
    assert found["read_when_used"] >= len({path for component in build.COMPONENTS.values()
                                           for path in component.native_sources})
    assert Path(found["folder"]) == build.cache_dir()  # the same folder in every process


def test_the_default_folder_is_the_per_user_cache_keyed_by_the_sources_and_resolved_once():
    folder = build.cache_dir()
    assert folder.parent == Path(platformdirs.user_cache_dir("nacpg-cosim")) / "fmus"
    assert len(folder.name) == 16 and int(folder.name, 16) >= 0
    misses = build.cache_dir.cache_info().misses
    assert build.BuiltinLocator().fmu_dir == folder == build.fmu_folder(None)
    assert build.cache_dir.cache_info().misses == misses  # not hashed again
    assert build.BuiltinLocator(Path("elsewhere")).fmu_dir == Path("elsewhere")
