"""FixedStepAlgorithm against fake slaves (pure Python, no FMU), as libcosim tests its algorithm
against a mock slave: the order of the calls, the values each slave sees at each step under
Jacobi and Gauss-Seidel, and decimation's held outputs."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nacpg_cosim.orchestration.algorithm import FixedStepAlgorithm, Slave
from nacpg_cosim.orchestration.errors import FmuCallError
from nacpg_cosim.orchestration.system import Connection

START, STEP = 1.0, 0.25
"""Binary fractions: every time below is exact."""


def time_of(step: int) -> float:
    return START + step * STEP


@dataclass(frozen=True)
class FakeVariable:
    """The part of a model description's variable the algorithm reads."""

    name: str
    value_reference: int
    type: str = "Float64"
    size: int = 1

    @property
    def is_signal(self) -> bool:
        return self.type == "Float64"


U, Y = FakeVariable("u", 0), FakeVariable("y", 1)
"""Each fake slave's input and output."""


class FakePort:
    def __init__(self, value_references, values: np.ndarray) -> None:
        self.value_references = list(value_references)
        self.values = values
        self.size = len(self.value_references)


class FakeSlave:
    """A slave whose output after each step is ``rule(input, steps taken)``; it logs every call
    the algorithm makes into ``calls``, shared by all the slaves of a test."""

    def __init__(self, name: str, calls: list, rule: Callable[[float, int], float],
                 start: float = 0.0) -> None:
        self.name, self.calls, self.rule = name, calls, rule
        self.values = {U.value_reference: 0.0, Y.value_reference: start}
        self.steps = 0

    def port(self, value_references, values=None, variable_type=None, sizes=None) -> FakePort:
        if values is None:
            values = np.zeros(len(value_references), np.int32)
        return FakePort(value_references, values)

    def read(self, port: FakePort) -> None:
        self.calls.append(("read", self.name))
        port.values[:] = [self.values[vr] for vr in port.value_references]

    def write(self, port: FakePort) -> None:
        self.calls.append(("write", self.name, *port.values.tolist()))
        self.values.update(zip(port.value_references, port.values.tolist()))

    read_port, write_port = read, write

    def do_step(self, time: float, step_size: float) -> None:
        self.calls.append(("step", self.name, time, step_size, self.values[U.value_reference]))
        self.steps += 1
        self.values[Y.value_reference] = self.rule(self.values[U.value_reference], self.steps)

    def recent_log(self, count: int = 3) -> list[str]:
        return [f"{self.name} failed"][-count:]


def loop(rules: dict[str, Callable[[float, int], float]], algorithm: str = "jacobi",
         order=None, decimations=None, starts=None) -> tuple[FixedStepAlgorithm, list]:
    """Two slaves, a and b, each one's y driving the other's u; initialized, outputs read and
    the calls so far forgotten, as the execution leaves them before the first step."""
    calls: list = []
    slaves = {name: FakeSlave(name, calls, rule, (starts or {}).get(name, 0.0))
              for name, rule in rules.items()}
    connections = [Connection("a", Y, "b", U), Connection("b", Y, "a", U)]
    master = FixedStepAlgorithm(slaves, decimations or {"a": 1, "b": 1},
                                [("a", Y), ("b", Y)], connections, STEP, time_of, algorithm, order)
    master.initialize()
    master.read_outputs()
    calls.clear()
    return master, calls


def signals(master: FixedStepAlgorithm) -> dict[str, float]:
    return {name: float(master.signals[master.index[(name, "y")]]) for name in ("a", "b")}


PLUS_ONE, TIMES_TEN = (lambda u, steps: u + 1), (lambda u, steps: 10 * u)


def test_fake_slaves_are_slaves():
    """The protocol lists what the algorithm calls; the fake has each of it."""
    members = {name for name in vars(Slave) if not name.startswith("_")}
    assert members == {"port", "read", "write", "read_port", "write_port", "do_step", "recent_log"}
    assert all(callable(getattr(FakeSlave("a", [], PLUS_ONE), name)) for name in members)


def test_initialize_settles_inputs_on_the_initial_outputs():
    master, _ = loop({"a": PLUS_ONE, "b": TIMES_TEN}, starts={"a": 1.0, "b": 2.0})
    assert signals(master) == {"a": 1.0, "b": 2.0}
    slaves = {slot.name: slot.instance for slot in master.slots}
    assert slaves["a"].values[U.value_reference] == 2.0 and slaves["b"].values[U.value_reference] == 1.0


def test_jacobi_feeds_all_then_steps_all_then_reads_all_from_the_outputs_before_the_step():
    master, calls = loop({"a": PLUS_ONE, "b": TIMES_TEN}, starts={"a": 1.0, "b": 2.0})
    master.do_step(0)
    assert calls == [("write", "a", 2.0), ("write", "b", 1.0),
                     ("step", "a", 1.0, 0.25, 2.0), ("step", "b", 1.0, 0.25, 1.0),
                     ("read", "a"), ("read", "b")]
    assert signals(master) == {"a": 3.0, "b": 10.0}
    master.do_step(1)
    assert signals(master) == {"a": 11.0, "b": 30.0}  # a: 10 + 1, b: 10 x 3
    master.do_step(2)
    assert signals(master) == {"a": 31.0, "b": 110.0}
    assert [c[2] for c in calls if c[0] == "step"] == [1.0, 1.0, 1.25, 1.25, 1.5, 1.5]


@pytest.mark.parametrize("order, after_two", [(["a", "b"], {"a": 31.0, "b": 310.0}),
                                              (["b", "a"], {"a": 111.0, "b": 110.0})])
def test_gauss_seidel_steps_each_in_order_on_the_outputs_of_those_before_it(order, after_two):
    master, calls = loop({"a": PLUS_ONE, "b": TIMES_TEN}, "gauss-seidel", order,
                            starts={"a": 1.0, "b": 2.0})
    master.do_step(0)
    first, second = order
    assert [c[:2] for c in calls] == [("write", first), ("step", first), ("read", first),
                                      ("write", second), ("step", second), ("read", second)]
    seen = {c[1]: c[4] for c in calls if c[0] == "step"}
    assert seen == ({"a": 2.0, "b": 3.0} if first == "a" else {"b": 1.0, "a": 10.0})
    master.do_step(1)
    assert signals(master) == after_two


def test_a_decimated_slave_steps_every_k_master_steps_and_its_output_holds_until_its_step_ends():
    master, calls = loop({"a": PLUS_ONE, "b": TIMES_TEN}, decimations={"a": 1, "b": 3},
                            starts={"a": 1.0, "b": 2.0})
    history, read_b = [], []
    for step in range(7):
        calls_before = len(calls)
        master.do_step(step)
        history.append(signals(master))
        read_b.append(("read", "b") in calls[calls_before:])
    assert [h["b"] for h in history] == [2.0, 2.0, 10.0, 10.0, 10.0, 30.0, 30.0]
    assert [h["a"] for h in history] == [3.0, 3.0, 3.0, 11.0, 11.0, 11.0, 31.0]
    assert [step for step, read in enumerate(read_b) if read] == [2, 5]
    assert [c[2:] for c in calls if c[:2] == ("step", "b")] == [(1.0, 0.75, 1.0), (1.75, 0.75, 3.0),
                                                                (2.5, 0.75, 11.0)]


def test_a_failing_slave_raises_with_its_name_time_and_log():
    def fail(u, steps):
        if steps == 3:
            raise FmuCallError("fmi2DoStep", 3)
        return u

    master, _ = loop({"a": PLUS_ONE, "b": fail})
    master.do_step(0)
    master.do_step(1)
    with pytest.raises(FmuCallError) as raised:
        master.do_step(2)
    assert (raised.value.component, raised.value.time, raised.value.log) == ("b", 1.5, ("b failed",))


def published(steps_ended: int, decimation: int) -> int:
    """How many of a slave's steps have ended, and so been published, after ``steps_ended``
    master steps: its output (its step count, below) from then."""
    return steps_ended // decimation


@given(steps=st.integers(1, 40), k_a=st.integers(1, 6), k_b=st.integers(1, 6),
       algorithm=st.sampled_from(["jacobi", "gauss-seidel"]))
def test_each_slave_steps_on_its_grid_and_sees_what_the_other_published(steps, k_a, k_b, algorithm):
    """Each slave outputs how many steps it has taken. A slave of decimation k steps at master
    steps 0, k, 2k, ... from that step's time by k x h; what it sees of the other is the other's
    count published by the master step before (Jacobi, or Gauss-Seidel for a before b), or
    including this one (Gauss-Seidel, b after a)."""
    count = lambda u, taken: float(taken)  # noqa: E731
    master, calls = loop({"a": count, "b": count}, algorithm, decimations={"a": k_a, "b": k_b})
    for step in range(steps):
        master.do_step(step)
        assert signals(master) == {"a": published(step + 1, k_a), "b": published(step + 1, k_b)}
    stepped = {name: [c[2:] for c in calls if c[:2] == ("step", name)] for name in ("a", "b")}
    for name, k, other in (("a", k_a, k_b), ("b", k_b, k_a)):
        due = range(0, steps, k)
        assert [t for t, _, _ in stepped[name]] == [time_of(n) for n in due]
        assert {size for _, size, _ in stepped[name]} == {k * STEP}
        ahead = algorithm == "gauss-seidel" and name == "b"
        assert [u for _, _, u in stepped[name]] == [published(n + ahead, other) for n in due]
