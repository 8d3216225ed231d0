"""FMI 3.0 arrays in the orchestrator: recorded a column per element, set whole, connected
whole or one element to a scalar (the pythonfmu3 fixture OrchArrays3)."""

import csv
import textwrap

import fmpy
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orch_fixtures import build_c_fixture, build_fmi3_fixture, write_scenario

from nacpg_cosim.orchestration.cli import main
from nacpg_cosim.orchestration.errors import ConfigError
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.handles import parse_settings
from nacpg_cosim.orchestration.scenario_file import parse_array, parse_assignment, parse_scenario
from nacpg_cosim.orchestration.system import resolve

pytestmark = pytest.mark.integration

GAINS = np.array([1.0, 2.0, 3.0])
"""OrchArrays3's default gains."""


@pytest.fixture(scope="module")
def arrays3():
    return build_fmi3_fixture("OrchArrays3")


def test_array_outputs_are_recorded_a_column_per_element_as_computed(tmp_path, arrays3, capsys):
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.4
        step_size: 0.1
        components:
          a: {fmu: $A, start: {u: [1, -2, 28.6478897565 deg], k: [5, 6, 7], s: 2}}
        events:
          - {at: 0.2, set: {a.gains: [-1, 0.5, 4], a.u: [3, 2, 1]}}
        outputs: [a.y, a.M, a.total, a.k_out, a.positive]
        """, {"A": arrays3})
    assert main(["validate", str(scenario)]) == 0
    assert ("recorded: a.y (Float64[3]), a.M (Float64[2x3]), a.total (Float64), "
            "a.k_out (Int32[3]), a.positive (Boolean[3])") in capsys.readouterr().out
    assert main(["run", str(scenario), "--results", str(tmp_path / "out")]) == 0
    with open(tmp_path / "out" / "timeseries.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["time", "a.y[0]", "a.y[1]", "a.y[2]", "a.M[0,0]", "a.M[0,1]", "a.M[0,2]",
                       "a.M[1,0]", "a.M[1,1]", "a.M[1,2]", "a.total", "a.k_out[0]", "a.k_out[1]",
                       "a.k_out[2]", "a.positive[0]", "a.positive[1]", "a.positive[2]"]
    table = np.array(rows[1:], dtype=float)
    u = np.array([[1, -2, np.deg2rad(28.6478897565)]] * 3 + [[3, 2, 1]] * 2)
    gains = np.array([GAINS] * 3 + [[-1, 0.5, 4]] * 2)  # set before the step from 0.2: seen at 0.3
    y = gains * u
    np.testing.assert_allclose(table[:, 1:4], y, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(table[:, 4:10], np.hstack([u, 2 * u]))  # row-major
    np.testing.assert_allclose(table[:, 10], y.sum(axis=1) + 2, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(table[:, 11:14], np.array([5, 6, 7]) + np.arange(5)[:, None])
    np.testing.assert_array_equal(table[:, 14:17], y > 0)


def test_a_wrong_shape_is_refused_naming_the_expected_one(tmp_path, arrays3, capsys):
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.4
        step_size: 0.1
        components:
          a: {fmu: $A, start: {u: [1, 2], gains: 3, n: 4, s: [1]}}
          b: {fmu: $A}
        connections:
          - a.y -> b.s
          - a.y[3] -> b.s
          - a.total -> b.u
          - a.y[0] -> b.u[1]
        events:
          - {at: 0.2, set: {'a.u[1]': 2, a.gains: [[1, 2, 3]]}}
        outputs: ['a.M[1,2]']
        """, {"A": arrays3})
    assert main(["validate", str(scenario), "--set", "a.k=[1, 2, 3, 4]"]) == 2
    err = capsys.readouterr().err
    for message in (
        "s.yaml:4: a.u is an array of shape 3; [1, 2] is a list of shape 2: give a list of 3 values",
        "s.yaml:4: a.gains is an array of shape 3; 3 is not a list: give a list of 3 values",
        "s.yaml:4: a.n is a structural parameter: arrays take their shapes from it",
        "s.yaml:4: a.s is a scalar; [1] is a list",
        "s.yaml:7: a.y -> b.s: a.y is an array of shape 3 but b.s is a scalar; connect one "
        "element, a.y[0] ...",
        "s.yaml:8: a.y[3]: no such element; a.y has shape 3 (indices count from 0)",
        "s.yaml:9: a.total -> b.u: a.total is a scalar but b.u is an array of shape 3",
        "s.yaml:10: a.y[0] -> b.u[1]: an input array is set whole, by its value reference",
        "s.yaml:12: a.u[1]: FMI sets an array whole, by its value reference; give all of a.u, "
        "a list of 3 values",
        "s.yaml:12: a.gains is an array of shape 3; [[1, 2, 3]] is a list of shape 1x3",
        "s.yaml:13: a.M[1,2]: record the whole array a.M: each of its elements is a column",
        "s.yaml: a.k is an array of shape 3; [1, 2, 3, 4] is a list of shape 4",
    ):
        assert message in err
    assert "Traceback" not in err


def test_an_array_output_drives_an_array_input_and_one_element_a_scalar(tmp_path, arrays3):
    arrays, (b_u,) = simulate(tmp_path, arrays3, 0.5, """\
        components:
          a: {fmu: $A, start: {u: [0.5, -1, 2], k: [1, 2, 3]}}
          b: {fmu: $A, start: {gains: [10, 100, 1000]}}
        connections:
          - a.y -> b.u
          - a.y[2] -> b.s
          - a.k_out -> b.k
        events:
          - {at: 0.2, set: {a.u: [1, 2, 3]}}
        outputs: [a.y, b.y, b.total, b.k_out]
        """, ["b.u"])
    assert b_u.tolist() == arrays3_y(arrays, "a", -1).tolist()  # a handle reads a whole array
    a_y = arrays3_y(arrays, "a")
    b_y = arrays3_y(arrays, "b")
    gains = np.array([10, 100, 1000])
    np.testing.assert_array_equal(b_y[1:], gains * a_y[:-1])  # Jacobi: the inputs before the step
    np.testing.assert_array_equal(arrays["b.total"][1:], b_y[1:].sum(axis=1) + a_y[:-1, 2])
    a_k = np.array([1, 2, 3]) + np.arange(6)[:, None]
    b_k = np.array([arrays[f"b.k_out[{i}]"] for i in range(3)]).T
    np.testing.assert_array_equal(b_k[1:], a_k[:-1] + np.arange(1, 6)[:, None])


def test_export_ssp_refuses_arrays(tmp_path, arrays3, capsys):
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.3
        step_size: 0.1
        components: {a: {fmu: $A, start: {u: [1, 2, 3]}}, b: {fmu: $A}}
        connections: [a.total -> b.s]
        outputs: [b.total]
        """, {"A": arrays3})
    assert main(["export-ssp", str(scenario), str(tmp_path / "s.ssp")]) == 2
    err = capsys.readouterr().err
    assert "s.yaml: SSP 1.0 has no arrays: start value a.u = [1, 2, 3] cannot go in the package" in err
    assert "1 problem" in err and not (tmp_path / "s.ssp").exists()


def simulate(tmp_path, fmu, stop_time: float, body: str, read=()) -> tuple[dict, list]:
    """Run a scenario of OrchArrays3 (``$A``) in 0.1 s steps: what it recorded, and the values of
    ``read`` at the end."""
    scenario = write_scenario(tmp_path, f"stop_time: {stop_time}\nstep_size: 0.1\n{textwrap.dedent(body)}",
                              {"A": fmu})
    with Execution.from_scenario(scenario) as execution:
        execution.run()
        return execution.recorder.arrays(), [execution.variable(name).get() for name in read]


def arrays3_y(arrays: dict, component: str, row: slice | int = slice(None)) -> np.ndarray:
    """The recorded ``component.y`` as rows of its three elements."""
    return np.array([arrays[f"{component}.y[{i}]"] for i in range(3)]).T[row]


def test_a_handle_sets_and_reads_a_whole_array(tmp_path, arrays3):
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.3
        step_size: 0.1
        components: {a: {fmu: $A}}
        outputs: [a.M]
        """, {"A": arrays3})
    with Execution.from_scenario(scenario) as execution:
        execution.variable("a.u").set(np.array([0.25, 0.5, 1.0]))
        execution.set_values({"a.gains": [1, 2, 4]})
        execution.step()
        np.testing.assert_array_equal(execution.variable("a.y").get(), [0.25, 1.0, 4.0])
        np.testing.assert_array_equal(execution.variable("a.M").get(), [[0.25, 0.5, 1.0], [0.5, 1.0, 2.0]])
        with pytest.raises(ConfigError, match=r"a.u is an array of shape 3; \[1, 2\] is a list of shape 2"):
            execution.variable("a.u").set([1, 2])
        with pytest.raises(ConfigError, match="a.M is a Float64 array of shape 2x3: a group reads"):
            execution.handles(["a.M"])


def test_the_orchestrator_equals_fmpy_on_arrays(tmp_path, arrays3):
    ours, _ = simulate(tmp_path, arrays3, 0.3, """\
        components:
          a: {fmu: $A, start: {u: [1, -2, 0.5], gains: [0.1, 0.2, 0.3]}}
        outputs: [a.y, a.M]
        """)
    theirs = fmpy.simulate_fmu(str(arrays3), stop_time=0.3, step_size=0.1, output_interval=0.1,
                               start_values={"u": [1, -2, 0.5], "gains": [0.1, 0.2, 0.3]},
                               output=["y", "M"])
    np.testing.assert_array_equal(arrays3_y(ours, "a"), theirs["y"])
    for index in np.ndindex(2, 3):
        np.testing.assert_array_equal(ours[f"a.M[{index[0]},{index[1]}]"], theirs["M"][:, index[0], index[1]])


nested = st.integers(1, 3).flatmap(lambda rank: st.lists(st.integers(0, 4), min_size=rank, max_size=rank))


@settings(max_examples=60, deadline=None)
@given(shape=nested, data=st.data())
def test_a_list_value_reads_as_its_shape_and_row_major_items(shape, data):
    values = np.array(data.draw(st.lists(st.floats(-1e6, 1e6), min_size=int(np.prod(shape)),
                                         max_size=int(np.prod(shape))))).reshape(shape)
    unit = data.draw(st.sampled_from(["", " deg", " rad"]))
    items = np.vectorize(lambda v: f"{v!r}{unit}" if unit else float(v), otypes=[object])(values)
    parsed = parse_array(items.tolist())
    hidden = shape.index(0) + 1 if 0 in shape else len(shape)  # [] has no rows to say more
    assert parsed.shape == tuple(shape[:hidden])
    assert [item.magnitude for item in parsed.items] == values.ravel().tolist()
    assert {item.unit for item in parsed.items} <= {unit.strip() or None}
    if values.ndim == 1:  # --set takes the same list, as YAML flow text
        setting = parse_assignment(f"a.u=[{', '.join(map(str, items.tolist()))}]")
        assert [item.magnitude for item in setting.value.items] == values.tolist()


@settings(max_examples=40, deadline=None)
@given(rows=st.lists(st.integers(0, 4), min_size=2, max_size=4).filter(lambda r: len(set(r)) > 1))
def test_a_ragged_list_is_refused(rows):
    with pytest.raises(ValueError, match="a ragged list"):
        parse_array([[1.0] * length for length in rows])


# --- Binary: the C fixture OrchBinary3 ---------------------------------------------------------
@pytest.fixture(scope="module")
def binary3():
    return build_c_fixture("OrchBinary3")


def test_binary_values_are_set_from_hex_recorded_as_hex_and_connected(tmp_path, binary3):
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.3
        step_size: 0.1
        components:
          a: {fmu: $B, start: {b_in: '0x0102'}}
          b: {fmu: $B}
        connections: [a.b_out -> b.b_in]
        events:
          - {at: 0.1, set: {a.b_in: '0xDEADbeef'}}
          - {at: 0.2, set: {a.b_in: '0x'}}
        """, {"B": binary3})
    assert main(["run", str(scenario), "--results", str(tmp_path / "out"), "--set", "b.b_in=0xaa"]) == 0
    with open(tmp_path / "out" / "timeseries.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    a_in = [b"\x01\x02", b"\x01\x02", b"\xde\xad\xbe\xef", b""]  # what a holds during each row's step
    assert [row["a.b_out"] for row in rows] == ["0x" + data[::-1].hex() for data in a_in]
    assert [row["a.twice"] for row in rows] == ["0x" + (2 * data).hex() for data in a_in]
    assert [float(row["a.n_bytes"]) for row in rows] == [len(data) for data in a_in]
    # b's input is a's output at the step's start (Jacobi), its start value 0xaa replaced from
    # initialization on by a's b_out then (zeros: a computes it on leaving initialization mode)
    b_in = [b"\0\0", *(data[::-1] for data in a_in[:-1])]
    assert [row["b.b_out"] for row in rows] == ["0x" + data[::-1].hex() for data in b_in]


@settings(max_examples=60, deadline=None)
@given(data=st.binary(max_size=6), upper=st.booleans())
def test_a_binary_value_reads_from_hex_text_within_its_max_size(binary3, data, upper):
    system = resolve(parse_scenario(f"stop_time: 0.1\nstep_size: 0.1\ncomponents: {{a: {{fmu: {binary3}}}}}\n"))
    try:
        text = "0x" + (data.hex().upper() if upper else data.hex())
        settings = parse_settings([("a.b_in", text)])
        if len(data) <= 4:
            (assignment,) = system.assignments(settings)
            assert assignment.value == data and str(assignment) == f"a.b_in = 0x{data.hex()}"
        else:
            with pytest.raises(ConfigError, match=f"is {len(data)} bytes, more than its declared maxSize 4"):
                system.assignments(settings)
    finally:
        system.close()


def test_binary_values_are_checked_against_hex_and_max_size(tmp_path, binary3, capsys):
    scenario = write_scenario(tmp_path, """\
        stop_time: 0.3
        step_size: 0.1
        components:
          a: {fmu: $B, start: {b_in: 0x0102}}
          b: {fmu: $B}
        connections: [a.twice -> b.b_in, a.n_bytes -> b.b_in]
        events:
          - {at: 0.1, set: {a.b_in: '0x0102030405'}}
          - {at: 0.2, set: {a.b_in: '0x123'}}
        """, {"B": binary3})
    assert main(["validate", str(scenario), "--set", "b.b_in=12"]) == 2
    err = capsys.readouterr().err
    for message in (
        "s.yaml:4: a.b_in is a Binary; 258 is not hex text 0x0102ab... (quote it: YAML reads an "
        "unquoted 0x... as a number)",
        "s.yaml:6: a.twice -> b.b_in: twice may hold any number of bytes, more than b_in's maxSize 4",
        "s.yaml:6: a.n_bytes -> b.b_in: a Float64 output cannot drive a Binary input without loss",
        "s.yaml:8: a.b_in = 0x0102030405 is 5 bytes, more than its declared maxSize 4",
        "s.yaml:9: a.b_in is a Binary; '0x123' is not 0x followed by two hex digits a byte",
        "s.yaml: b.b_in is a Binary; 12 is not hex text",
    ):
        assert message in err
    assert "7 problems" in err  # and b.b_in is driven twice
