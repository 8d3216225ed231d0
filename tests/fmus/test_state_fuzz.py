"""Fuzzing the native FMUs' restored states (FMI 2.0 and 3.0, every component): a real serialized
state, mutated (bytes flipped; a field overwritten with NaN, infinities, huge or negative values;
truncated or extended), is handed to an instance in a child process (state_fuzz_worker.py), so that
a crash fails the test instead of ending pytest. Whatever the bytes: no crash, an answer within
10 s, a refused state leaves the instance as it was, an accepted one leaves every output finite,
and the step that follows succeeds or is refused cleanly, its outputs readable. HopfCPG also
refuses a step that would leave its state not finite, so its outputs stay finite after it; NACPG
and RoboticFish step as their Python references do, and a finite state far off any run (x_1 =
-1e308) may step to NaN there (components/fmu_native/README.md)."""

from __future__ import annotations

import json
import math
import selectors
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytestmark = pytest.mark.integration

WORKER = Path(__file__).with_name("state_fuzz_worker.py")
ANSWER_TIMEOUT = 10.0  # s: a state that makes the FMU spin longer is a hang
EXAMPLES = max(settings.default.max_examples // 2, 1)  # 50 per build by default; HYPOTHESIS_PROFILE=long: 1500


class Worker:
    """The child process and the state it started from; restarted after a crash or a hang."""

    def __init__(self, fmu: Path, version: str) -> None:
        self.command = [sys.executable, str(WORKER), str(fmu), version]
        self.guards_steps = fmu.stem == "HopfCPG"
        """Whether the FMU refuses a step that would leave its state not finite."""
        self.process: subprocess.Popen | None = None
        self.base = self._start()

    def _start(self) -> bytes:
        self.process = subprocess.Popen(self.command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL, text=True)
        return bytes.fromhex(json.loads(self._read_line(60.0))["base"])

    def _read_line(self, timeout: float) -> str:
        """The child's next line; an AssertionError if it died or took longer than `timeout`."""
        with selectors.DefaultSelector() as selector:
            selector.register(self.process.stdout, selectors.EVENT_READ)
            ready = selector.select(timeout)
        line = self.process.stdout.readline() if ready else ""
        if not line:
            hung = self.process.poll() is None
            self.process.kill()
            code = self.process.wait()
            self._start()
            raise AssertionError(f"the FMU hung for over {timeout} s" if hung else f"the FMU crashed (exit {code})")
        return line

    def ask(self, data: bytes) -> dict:
        self.process.stdin.write(data.hex() + "\n")
        self.process.stdin.flush()
        return json.loads(self._read_line(ANSWER_TIMEOUT))

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=30)


VALUES = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e154, -1.0, 0.0, -0.0, 5e-324,
                          2.0, 1e9, 2.0 ** 63])
INTS = st.sampled_from([-1, 2, 3, 4, 7, 255, 2 ** 31 - 1, -2 ** 31, 1000])


@st.composite
def mutations(draw, base: bytes) -> bytes:
    """`base` with up to four edits: a byte flipped, a double or an int overwritten, then perhaps
    truncated or extended."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "double", "int"]))
        if kind == "flip":
            at = draw(st.integers(0, len(data) - 1))
            data[at] ^= draw(st.integers(1, 255))
        elif kind == "double":
            at = 8 * draw(st.integers(0, len(data) // 8 - 1))
            data[at:at + 8] = struct.pack("<d", draw(VALUES))
        else:
            at = 4 * draw(st.integers(0, len(data) // 4 - 1))
            data[at:at + 4] = struct.pack("<i", draw(INTS))
    size = draw(st.sampled_from(["same", "same", "same", "truncated", "extended"]))
    if size == "truncated":
        del data[draw(st.integers(0, len(data) - 1)):]
    elif size == "extended":
        data += bytes(draw(st.integers(1, 64)))
    return bytes(data)


@pytest.fixture(scope="module", params=[(version, name) for version in ("2.0", "3.0")
                                        for name in ("NACPG", "HopfCPG", "RoboticFish", "HeadingController")],
                ids=lambda p: f"{p[1]}-fmi{p[0][0]}")
def worker(request, fmu_dir):
    version, name = request.param
    made = Worker(fmu_dir / "fmi3" / f"{name}.fmu" if version == "3.0" else fmu_dir / f"{name}.fmu", version)
    yield made
    made.close()


def test_the_unchanged_state_is_accepted_and_steps(worker):
    """The fuzzing starts from a state the FMU takes: the mutations test the checks, not a refusal."""
    assert worker.ask(worker.base) == {"accepted": True, "stepped": True, "finite_after_step": True}


@settings(max_examples=EXAMPLES, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                        HealthCheck.too_slow])
@given(data=st.data())
def test_a_mutated_state_never_crashes_hangs_or_lets_non_finite_outputs_in(worker, data):
    reply = worker.ask(data.draw(mutations(worker.base)))
    assert "problem" not in reply, reply["problem"]
    assert reply["finite_after_step"] or not worker.guards_steps, "a step from an accepted state left NaN or inf"
