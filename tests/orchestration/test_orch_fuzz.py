"""Scenario files damaged at random, read by ``orchestrate validate`` in a child process: whatever
the file says, the command answers within 10 s with status 0 or 2 and a message, never a
traceback, a crash or a hang, and writes nothing, in its folder or outside it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytestmark = pytest.mark.integration

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SHIPPED = sorted(SCENARIOS.glob("*.yaml"))
ORCHESTRATE = str(Path(sys.executable).parent / "orchestrate")
HOSTILE = ["nan", "-inf", "1e400", "-1e308", "0", "-1", "2**64", "[", "]", "{", "}", ":", "- -", "&a [*a, *a]",
           "*undefined", "!!python/object/apply:os.system ['touch pwned']", "!!binary AAAA", "\x00", "\t",
           "../../../outside", "/dev/zero", "deg", "Hz", "1 Hz", "1e3 deg", "'", '"', "~", "yes", "a" * 5000,
           "{a: {b: {c: {d: [1, [2, [3]]]}}}}", "NACPG", "python/RoboticFish", "theta_1 -> theta_cmd_1"]
"""What goes in place of a token: numbers no scenario takes, YAML syntax, tags, aliases, control
characters, paths, units, names of other parts."""


@st.composite
def damaged(draw) -> str:
    """A shipped scenario with a few of its tokens, lines or bytes changed."""
    lines = draw(st.sampled_from(SHIPPED)).read_text().splitlines()
    for _ in range(draw(st.integers(1, 4))):
        row = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["token", "drop", "repeat", "cut", "indent"]))
        words = lines[row].split(" ")
        if action == "token" and words:
            words[draw(st.integers(0, len(words) - 1))] = draw(st.sampled_from(HOSTILE) | st.text(max_size=12))
            lines[row] = " ".join(words)
        elif action == "drop":
            del lines[row]
        elif action == "repeat":
            lines.insert(row, lines[row])
        elif action == "cut":
            lines[row] = lines[row][:draw(st.integers(0, len(lines[row])))]
        else:
            lines[row] = " " * draw(st.integers(1, 5)) + lines[row]
        if not lines:
            lines = [""]
    return "\n".join(lines) + "\n"


def tree(folder: Path) -> dict[str, int]:
    """Every file below ``folder`` and its size."""
    return {str(path.relative_to(folder)): path.stat().st_size for path in folder.rglob("*") if path.is_file()}


@settings(max_examples=max(settings.default.max_examples // 10, 1), suppress_health_check=[HealthCheck.too_slow,
                                                                                         HealthCheck.data_too_large])
@given(text=damaged())
def test_a_damaged_scenario_is_valid_or_exit_2_with_a_message_and_nothing_is_written(tmp_path_factory, text):
    sandbox = tmp_path_factory.mktemp("fuzz")
    work, temporary = sandbox / "work", sandbox / "tmp"
    work.mkdir()
    temporary.mkdir()
    (work / "scenario.yaml").write_text(text, encoding="utf-8", errors="surrogateescape")
    before, shipped = tree(sandbox), tree(SCENARIOS)
    result = subprocess.run([ORCHESTRATE, "validate", "scenario.yaml"], cwd=work, capture_output=True, text=True,
                            errors="replace", timeout=10, env={**os.environ, "TMPDIR": str(temporary)})
    assert result.returncode in (0, 2), result.stderr[-2000:]
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    if result.returncode == 2:
        assert "scenario.yaml" in result.stderr or "orchestrate validate" in result.stderr, result.stderr[-2000:]
    assert tree(sandbox) == before  # validate writes nothing: no result, no extracted FMU left
    assert tree(SCENARIOS) == shipped
    assert not (work / "pwned").exists() and not (sandbox / "outside").exists()
