"""Fixtures of the RL tests: SB3 and torch kept out of the system temp folder, one fish per module."""

from __future__ import annotations

import pytest

from nacpg_cosim.rl.swim import FishSwim


@pytest.fixture(autouse=True)
def scratch_tmpdir(tmp_path, monkeypatch):
    """SB3 and torch leave folders in TMPDIR: keep them in the test's own folder."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setenv("TMPDIR", str(scratch))


@pytest.fixture(scope="module", name="swim")
def swim_fixture(fmu_dir):
    """The default fish on the session's FMUs, restarted by each test that swims it."""
    swim = FishSwim(fmu_dir=fmu_dir)
    yield swim
    swim.close()
