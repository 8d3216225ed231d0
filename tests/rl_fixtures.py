"""Shared by the RL tests: tiny env settings, and SB3/torch kept out of the system temp folder."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from rl.swim import DEFAULT_SCENARIO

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


def diverging_scenario(folder: Path) -> Path:
    """The fish driven by the Hopf CPG, which diverges after a drastic change at t = 3 s (Fig.
    2(d)): its FMU refuses the step at about 3.1 s, inside the first step of a tiny episode."""
    scenario = folder / "hopf-fish.yaml"
    scenario.write_text(DEFAULT_SCENARIO.read_text().replace("fmu: NACPG", "fmu: HopfCPG")
                        + textwrap.dedent("""
                        events:
                          - {at: 3.0, set: {cpg.A_1: 150 deg, cpg.A_2: 150 deg, cpg.A_3: 150 deg,
                                            cpg.A_4: 150 deg, cpg.omega: 3 Hz}}
                        """))
    return scenario
