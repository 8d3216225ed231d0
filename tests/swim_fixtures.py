"""Shared by the swing, reward and landscape tests: one co-simulated fish per test module."""

from __future__ import annotations

import pytest

from nacpg_cosim.rl.swim import FishSwim


@pytest.fixture(scope="module", name="swim")
def swim_fixture(fmu_dir):
    """The default fish on the session's FMUs, restarted by each test that swims it."""
    swim = FishSwim(fmu_dir=fmu_dir)
    yield swim
    swim.close()
