"""Scenario YAML to dataclasses: the paper-initial-gait scenario, and every problem with its line."""

import math
import textwrap

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.orchestration.errors import ConfigError, ErrorCode
from nacpg_cosim.orchestration.scenario_file import Scenario, VariableRef, parse_scenario

PAPER_EXAMPLE = textwrap.dedent("""\
    name: paper-initial-gait
    stop_time: 20.0
    step_size: 0.01
    components:
      cpg:
        fmu: NACPG                 # a built-in component, or a path to any .fmu
        start: {omega: 1 Hz, A_1: 10 deg, A_2: 15 deg, A_3: 20 deg, A_4: 25 deg,
                dphi_1: 30 deg, dphi_2: 15 deg, dphi_3: 15 deg}
      fish:
        fmu: RoboticFish
    connections:
      - cpg.theta_1 -> fish.theta_cmd_1
      - cpg.theta_2 -> fish.theta_cmd_2
      - cpg.theta_3 -> fish.theta_cmd_3
      - cpg.theta_4 -> fish.theta_cmd_4
    events:
      - {at: 10.0, set: {cpg.A_4: 30 deg}}
    outputs: [cpg.theta_1, cpg.theta_2, cpg.theta_3, cpg.theta_4, fish.x, fish.y, fish.vx, fish.vy, fish.u, fish.v]
    results: results/paper-initial-gait
    """)


def test_the_paper_initial_gait_scenario_reads_into_dataclasses():
    scenario = parse_scenario(PAPER_EXAMPLE)
    assert isinstance(scenario, Scenario)
    assert (scenario.name, scenario.stop_time, scenario.step_size) == ("paper-initial-gait", 20.0, 0.01)
    cpg, fish = scenario.components
    assert (cpg.name, cpg.fmu, fish.fmu) == ("cpg", "NACPG", "RoboticFish")
    start = {s.target.variable: s.value.to("rad/s" if s.target.variable == "omega" else "rad")
             for s in cpg.start}
    assert start["omega"] == pytest.approx(2 * math.pi)
    assert start["A_4"] == pytest.approx(math.radians(25))
    assert start["dphi_1"] == pytest.approx(math.radians(30))
    assert [str(c.source) for c in scenario.connections] == [f"cpg.theta_{k}" for k in range(1, 5)]
    assert scenario.connections[2].line == 14
    (event,) = scenario.events
    assert event.time == 10.0 and event.line == 17
    assert event.settings[0].target == VariableRef("cpg", "A_4", 17)
    assert len(scenario.outputs) == 10 and str(scenario.outputs[-1]) == "fish.v"
    assert str(scenario.results) == "results/paper-initial-gait"


def test_leaving_out_outputs_means_record_everything():
    text = "stop_time: 1\ncomponents:\n  a: {fmu: x.fmu}\n"
    assert parse_scenario(text).outputs is None


def test_every_problem_is_reported_at_once_with_its_line():
    text = textwrap.dedent("""\
        name: broken
        stop_time: -1
        step_size: 0
        algorithm: newton
        colour: blue
        components:
          cpg:
            start: {A_1: 10 par secs}
            decimation: 0
        connections:
          - cpg.theta_1 => fish.theta_cmd_1
          - theta_1 -> fish.theta_cmd_1
        events:
          - {set: {cpg.A_1: 1}}
        """)
    with pytest.raises(ConfigError) as caught:
        parse_scenario(text)
    error = caught.value
    assert error.code is ErrorCode.INVALID_CONFIG
    found = {(p.line, p.message.split(":")[0].split(" ")[0]) for p in error.problems}
    lines = sorted(p.line for p in error.problems)
    assert lines == [2, 3, 4, 5, 7, 8, 9, 11, 12, 14], error
    assert (5, "unknown") in found
    messages = str(error)
    for fragment in ("must be positive", "'newton' is not one of", "missing required key 'fmu'",
                     "unknown unit 'par secs'", "whole number >= 1", "comp.output -> comp.input",
                     "missing required key 'at'", "stop_time -1 must be after start_time 0"):
        assert fragment in messages


def test_malformed_yaml_names_its_line():
    with pytest.raises(ConfigError) as caught:
        parse_scenario("name: x\ncomponents:\n  a: {fmu: a.fmu\nstop_time: 1\n")
    (problem,) = caught.value.problems
    assert problem.message.startswith("malformed YAML") and problem.line == 4


def test_duplicate_keys_are_problems():
    with pytest.raises(ConfigError) as caught:
        parse_scenario("stop_time: 1\nstop_time: 2\ncomponents: {a: {fmu: a.fmu}}\n")
    assert [(p.line, p.message) for p in caught.value.problems] == [(2, "duplicate key 'stop_time'")]


scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=False),
                    st.text(max_size=12), st.sampled_from(["10 deg", "1 Hz", "a.b -> c.d", "x.y"]))
trees = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.sampled_from(["name", "stop_time", "components", "fmu", "start", "at",
                                     "set", "events", "connections", "outputs", "cpg", "order",
                                     "decimation", "step_size", "algorithm", "x"]),
                    inner, max_size=5)), max_leaves=20)


@settings(max_examples=200, deadline=None)
@given(trees)
def test_any_yaml_document_gives_a_scenario_or_a_config_error(tree):
    try:
        parse_scenario(yaml.safe_dump(tree))
    except ConfigError as error:
        assert error.problems and all(p.message for p in error.problems)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_any_text_gives_a_scenario_or_a_config_error(text):
    try:
        parse_scenario(text)
    except ConfigError as error:
        assert error.problems


def problems_of(text):
    with pytest.raises(ConfigError) as caught:
        parse_scenario(text)
    return [(p.line, p.message) for p in caught.value.problems]


def test_non_finite_times_are_refused_each_with_its_line():
    problems = problems_of("name: x\nstop_time: .inf\nstep_size: .nan\nstart_time: nan s\n"
                           "output_interval: -.inf\ncomponents: {a: {fmu: a.fmu}}\n"
                           "events:\n  - {at: inf, set: {a.k: 1}}\n")
    assert sorted(line for line, _ in problems) == [2, 3, 4, 5, 8]
    assert all("must be a finite number" in message for _, message in problems), problems


def test_a_step_count_or_a_decimation_cycle_beyond_the_bounds_is_refused():
    assert problems_of("stop_time: 20\nstep_size: 1e-8\ncomponents: {a: {fmu: a.fmu}}\n") == [
        (1, "stop_time 20 is 2e+09 steps of 1e-08 s after start_time 0; at most 1e+09 steps are "
            "allowed")]
    assert problems_of("stop_time: 1\ncomponents:\n  a: {fmu: a.fmu, decimation: 1000000000000}\n") \
        == [(3, "'decimation': must be a whole number >= 1 and <= 100000, got 1000000000000")]
    assert problems_of("stop_time: 1\ncomponents:\n  a: {fmu: a.fmu, decimation: 99991}\n"
                       "  b:\n    fmu: b.fmu\n    decimation: 99989\n") == [
        (6, "decimation 99989 makes the cycle of the decimations 9998000099, more than 100000")]


def test_a_yaml_alias_bomb_and_a_recursive_alias_are_refused():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 10)}]\n" for i in range(8))
    ((line, message),) = problems_of(bomb)
    assert message == ("YAML aliases reach more than 100 nodes again (the last one starts here); write "
                       "the values out") and line == 1
    assert problems_of("stop_time: &s [1, *s]\n") == [(1, "a YAML alias refers to a node that contains it")]
    assert parse_scenario("stop_time: &t 2\nstep_size: *t\ncomponents: {a: {fmu: a.fmu}}\n").step_size == 2


def test_a_number_beyond_any_fmu_integer_is_refused():
    digits = "9" * 400
    problems = problems_of(f"stop_time: {digits}\ncomponents:\n  a: {{fmu: a.fmu, start: {{k: {digits}}}}}\n")
    assert [line for line, _ in problems] == [1, 3]
    assert all("(400 digits) is beyond +-2**64" in message for _, message in problems), problems
    ((line, message),) = problems_of(f"stop_time: {'9' * 5000}\n")
    assert line == 1 and message.startswith("cannot read '99999999999999999999'...")


@pytest.mark.parametrize("name", ["../../x", "a/b", "a\\b", "..", " "])
def test_a_name_that_would_leave_the_results_folder_is_refused(name):
    ((line, message),) = problems_of(f"name: {name!r}\nstop_time: 1\ncomponents: {{a: {{fmu: a.fmu}}}}\n")
    assert line == 1 and message.startswith("'name': must be a file name without '/', '\\' or '..'")


def test_yaml_true_is_text_for_a_boolean_not_a_number():
    (setting,) = parse_scenario("stop_time: 1\ncomponents: {a: {fmu: a.fmu, start: {on: true}}}\n") \
        .components[0].start
    assert setting.value == "true"
