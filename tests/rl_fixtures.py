"""Shared by the RL tests: tiny env settings, and SB3/torch kept out of the system temp folder."""

from __future__ import annotations

import math

import pytest

TINY_ENV = {"warmup_time": 1.0, "settle_time": 0.5, "measure_periods": 1, "max_actions": 3}
"""An episode of 6.5 simulated seconds (a few tens of ms): enough to exercise everything."""


@pytest.fixture(autouse=True)
def scratch_tmpdir(tmp_path, monkeypatch):
    """SB3 and torch leave folders in TMPDIR: keep them in the test's own folder."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setenv("TMPDIR", str(scratch))


def deg(*values: float) -> tuple[float, ...]:
    return tuple(math.radians(v) for v in values)
