"""Shared by the RL tests: tiny env settings and scenarios."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

from nacpg_cosim.rl.swim import DEFAULT_SCENARIO

TINY_ENV = {"warmup_time": 1.0, "settle_time": 0.5, "measure_periods": 1, "max_episode_steps": 3}
"""An episode of 6.5 simulated seconds (a few tens of ms): enough to exercise everything."""


def env_args(fmu_dir) -> list[str]:
    """``--env KEY=VALUE`` of the tiny env on the session's FMUs."""
    pairs = {**TINY_ENV, "fmu_dir": str(fmu_dir)}
    return [arg for k, v in pairs.items() for arg in ("--env", f"{k}={v}")]


def deg(*values: float) -> tuple[float, ...]:
    return tuple(math.radians(v) for v in values)


def diverging_scenario(folder: Path, change_at: float = 3.0) -> Path:
    """The fish driven by the Hopf CPG, which diverges after a drastic change (Fig. 2(d)): its
    FMU refuses the step about 0.1 s later; at 3 s that is inside a tiny episode's first step."""
    scenario = folder / "hopf-fish.yaml"
    scenario.write_text(DEFAULT_SCENARIO.read_text().replace("fmu: NACPG", "fmu: HopfCPG")
                        + textwrap.dedent("""
                        events:
                          - {at: CHANGE_AT, set: {cpg.A_1: 150 deg, cpg.A_2: 150 deg, cpg.A_3: 150 deg,
                                            cpg.A_4: 150 deg, cpg.omega: 3 Hz}}
                        """).replace("CHANGE_AT", str(change_at)))
    return scenario
