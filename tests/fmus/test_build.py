"""orchestrate build: the FMUs carry the digest of their sources, stale ones are rebuilt, and builds
running at once into one folder build each FMU once and never leave half a zip."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orch_fixtures import FIXTURES

from nacpg_cosim.components import build
from nacpg_cosim.components.build import (
    DIGEST_ENTRY,
    BuiltinLocator,
    Component,
    build_component,
    is_current,
    source_digest,
)
from nacpg_cosim.orchestration import system
from nacpg_cosim.orchestration.errors import ConfigError
from nacpg_cosim.orchestration.scenario_file import parse_scenario

pytestmark = pytest.mark.integration


@pytest.fixture
def component(tmp_path) -> Component:
    """A private copy of a small slave with a project folder, as a built-in component."""
    sources = tmp_path / "sources"
    (sources / "helpers").mkdir(parents=True)
    shutil.copy(FIXTURES / "orch_gain.py", sources / "orch_gain.py")
    (sources / "helpers" / "__init__.py").write_text("GAIN = 1.0\n")
    return Component("OrchGain", sources / "orch_gain.py", (sources / "helpers",))


def test_a_build_carries_the_digest_of_its_sources(component, tmp_path):
    fmu = build_component(component, tmp_path / "fmus")
    with zipfile.ZipFile(fmu) as archive:
        assert archive.read(DIGEST_ENTRY).decode().strip() == source_digest(component)
    assert is_current(component, fmu)
    (component.project_files[0] / "__init__.py").write_text("GAIN = 2.0\n")
    assert not is_current(component, fmu)
    assert not is_current(component, tmp_path / "missing.fmu")


def test_the_digest_ignores_caches_but_not_names(component):
    before = source_digest(component)
    cache = component.project_files[0] / "__pycache__"
    cache.mkdir()
    (cache / "x.cpython-311.pyc").write_bytes(b"\0")
    assert source_digest(component) == before
    (component.project_files[0] / "__init__.py").rename(component.project_files[0] / "other.py")
    assert source_digest(component) != before


def test_the_locator_rebuilds_a_stale_builtin_and_names_it(component, tmp_path, monkeypatch):
    monkeypatch.setitem(build.COMPONENTS, "OrchGain", component)
    fmu_dir = tmp_path / "fmus"
    scenario = parse_scenario("name: s\nstop_time: 0.1\ncomponents:\n  g: {fmu: OrchGain}\n")
    building, finding = BuiltinLocator(fmu_dir), BuiltinLocator(fmu_dir, build_missing=False)
    first = system.fmu_path("OrchGain", scenario, building)
    built = first.stat().st_mtime_ns
    assert system.fmu_path("OrchGain", scenario, building).stat().st_mtime_ns == built
    (component.project_files[0] / "__init__.py").write_text("GAIN = 3.0\n")
    with pytest.raises(ConfigError, match="OrchGain is built from other sources"):
        system.fmu_path("OrchGain", scenario, finding)
    assert is_current(component, system.fmu_path("OrchGain", scenario, building))
    assert Path(first).stat().st_mtime_ns != built
    assert building("NoSuchName") is None  # not the locator's: taken as a path by the master


@settings(max_examples=50, deadline=None)
@given(spec=st.text(max_size=30).filter(lambda text: text not in build.COMPONENTS))
def test_the_locator_leaves_every_other_spec_to_the_master_and_builds_nothing(spec):
    fmu_dir = Path(tempfile.gettempdir()) / "never-made-by-the-locator"
    assert BuiltinLocator(fmu_dir)(spec) is None
    assert not fmu_dir.exists()


def test_a_built_in_name_without_a_locator_is_a_clear_error(tmp_path):
    scenario = parse_scenario("name: s\nstop_time: 0.1\ncomponents:\n  c: {fmu: NACPG}\n")
    with pytest.raises(ConfigError) as caught:
        system.resolve(scenario)
    assert caught.value.problems[0].message.startswith("component 'c': FMU file not found: NACPG; 'NACPG' is not a "
                                                     "path to an FMU, and no locator of named components was given")
    known = "NoSuchCPG; not a built-in component either \\(known: NACPG, python/NACPG, fmi3/NACPG, HopfCPG,"
    with pytest.raises(ConfigError, match=known):
        system.resolve(parse_scenario("name: s\nstop_time: 0.1\ncomponents:\n  c: {fmu: NoSuchCPG}\n"),
                       BuiltinLocator(tmp_path))


CONCURRENT_BUILD = """
import logging, sys, time, zipfile
from pathlib import Path
from nacpg_cosim.components.build import build_all

out, ready, go = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout)
ready.touch()
while not go.exists():  # every process starts building at the same moment
    time.sleep(0.01)
for fmu in build_all(out, ["python/HopfCPG", "HopfCPG", "fmi3/HopfCPG"]):
    with zipfile.ZipFile(fmu) as archive:  # read at once, while the others may still be building
        assert archive.testzip() is None, fmu
"""


def test_processes_building_one_empty_folder_at_once_build_each_fmu_once(tmp_path):
    out, processes = tmp_path / "fmus", []
    for index in range(4):
        ready = tmp_path / f"ready-{index}"
        processes.append((ready, subprocess.Popen(
            [sys.executable, "-c", CONCURRENT_BUILD, str(out), str(ready), str(tmp_path / "go")],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)))
    while not all(ready.exists() for ready, _ in processes):
        time.sleep(0.01)
    (tmp_path / "go").touch()
    logs = [process.communicate(timeout=600)[0] for _, process in processes]
    assert [process.returncode for _, process in processes] == [0, 0, 0, 0], logs
    built = [line for log in logs for line in log.splitlines() if line.startswith("built ")]
    assert sorted(built) == sorted(f"built {out / name}.fmu" for name in ("python/HopfCPG", "HopfCPG", "fmi3/HopfCPG"))
    fmus = sorted(out.rglob("*.fmu"))
    assert [path.relative_to(out).as_posix() for path in fmus] == ["HopfCPG.fmu", "fmi3/HopfCPG.fmu",
                                                                   "python/HopfCPG.fmu"]
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as archive:
            names = archive.namelist()
            assert archive.testzip() is None and len(names) == len(set(names)), fmu
        assert is_current(build.COMPONENTS[fmu.relative_to(out).with_suffix("").as_posix()], fmu)
    umask = os.umask(0)
    os.umask(umask)
    assert {fmu.stat().st_mode & 0o777 for fmu in fmus} == {0o666 & ~umask}  # any new file's: for other users
    assert sorted(path.name for path in out.rglob("*") if path.is_file()) == sorted(
        [build.LOCK_FILE, "HopfCPG.fmu", "HopfCPG.fmu", "HopfCPG.fmu"])  # no temporary file left


def test_a_failed_build_leaves_no_fmu_and_no_temporary_file(tmp_path):
    broken = tmp_path / "orch_broken.py"
    broken.write_text("raise ImportError('no such slave')\n")
    with pytest.raises(RuntimeError, match="building OrchBroken.fmu failed"):
        build_component(Component("OrchBroken", broken), tmp_path / "fmus")
    assert [path.name for path in (tmp_path / "fmus").rglob("*")] == [build.LOCK_FILE]


@pytest.mark.integration
@pytest.mark.parametrize("flavour", ["", "python/", "fmi3/"])
def test_every_real_declares_a_unit_whose_base_unit_the_master_reads_alike(fmu_dir, flavour):
    """A host converts with the BaseUnit: each of our units declares one, and its SI exponents are
    those the master gives the unit's name (``1`` for a dimensionless value, never no unit)."""
    from fmpy import read_model_description

    from nacpg_cosim.orchestration.units import DIMENSIONS, SI_EXPONENTS, UNITS

    for name in ("NACPG", "HopfCPG", "HeadingController", "RoboticFish"):  # the fish last: its N s/m2 below
        description = read_model_description(str(fmu_dir / f"{flavour}{name}.fmu"))
        reals = [v for v in description.modelVariables if v.type in ("Real", "Float64")]
        assert [v.name for v in reals if not v.unit] == [], name
        declared = {unit.name: unit.baseUnit for unit in description.unitDefinitions}
        assert {v.unit for v in reals} <= set(declared), name
        for unit, base in declared.items():
            if unit in UNITS:
                assert _exponents(base) == DIMENSIONS[UNITS[unit][1]], (name, unit)
            assert float(base.factor) == 1.0 and float(base.offset) == 0.0, (name, unit)
    assert dict(zip(SI_EXPONENTS, _exponents(declared["N s/m2"]))) == {
        "kg": 1, "m": -1, "s": -1, "A": 0, "K": 0, "mol": 0, "cd": 0, "rad": 0}


def _exponents(base) -> tuple[int, ...]:
    from nacpg_cosim.orchestration.units import SI_EXPONENTS

    return tuple(int(getattr(base, si)) for si in SI_EXPONENTS)
