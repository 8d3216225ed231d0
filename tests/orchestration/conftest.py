"""Fixtures of the orchestrator's tests."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def fixture_fmus() -> dict[str, Path]:
    """The orchestrator's small test FMUs (tests/fixtures), by model name."""
    from orch_fixtures import all_fixtures

    return all_fixtures()
