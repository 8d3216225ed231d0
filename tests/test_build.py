"""orchestrate build: the FMUs carry the digest of their sources, and stale ones are rebuilt."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest
from nacpg_cosim.orchestration import build, system
from nacpg_cosim.orchestration.build import DIGEST_ENTRY, Component, build_component, is_current, source_digest
from nacpg_cosim.orchestration.config import parse_scenario
from nacpg_cosim.orchestration.errors import ConfigError
from orch_fixtures import FIXTURES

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


def test_a_scenario_rebuilds_a_stale_builtin_and_validate_names_it(component, tmp_path, monkeypatch):
    monkeypatch.setitem(build.COMPONENTS, "OrchGain", component)
    fmu_dir = tmp_path / "fmus"
    scenario = parse_scenario("name: s\nstop_time: 0.1\ncomponents:\n  g: {fmu: OrchGain}\n")
    first = system.fmu_path("OrchGain", scenario, fmu_dir, build_missing=True)
    built = first.stat().st_mtime_ns
    assert system.fmu_path("OrchGain", scenario, fmu_dir, build_missing=True).stat().st_mtime_ns == built
    (component.project_files[0] / "__init__.py").write_text("GAIN = 3.0\n")
    with pytest.raises(ConfigError, match="OrchGain is built from other sources"):
        system.fmu_path("OrchGain", scenario, fmu_dir, build_missing=False)
    assert is_current(component, system.fmu_path("OrchGain", scenario, fmu_dir, build_missing=True))
    assert Path(first).stat().st_mtime_ns != built
