"""Values with units, and --set assignments: parsing user input."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nacpg_cosim.orchestration.scenario_file import parse_assignment, parse_value
from nacpg_cosim.orchestration.units import (
    UNITS,
    Quantity,
    UnitDefinitions,
    UnitError,
    dimensions_match,
    parse_quantity,
)

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)


def test_degrees_and_hertz_become_radians_and_radians_per_second():
    assert parse_quantity("30 deg").to("rad") == pytest.approx(math.pi / 6, rel=1e-15)
    assert parse_quantity("1 Hz").to("rad/s") == pytest.approx(2 * math.pi, rel=1e-15)
    with pytest.raises(UnitError, match="declares no unit"):  # not taken as SI
        parse_quantity("1 Hz").to(None)
    assert parse_quantity("10 ms").to("s") == pytest.approx(0.01, rel=1e-15)


def test_bare_numbers_pass_unchanged_in_the_variables_unit():
    assert parse_quantity(0.25).to("rad") == 0.25
    assert parse_quantity("1e-3").to("s") == 0.001
    assert parse_quantity(3).to(None) == 3.0


def test_a_unit_of_another_dimension_is_refused():
    with pytest.raises(UnitError, match="does not fit"):
        parse_quantity("10 deg").to("rad/s")
    with pytest.raises(UnitError, match="does not fit"):
        parse_quantity("2 m").to("rad")


@pytest.mark.parametrize("text", ["ten deg", "10 fur longs", "", "deg", "1..2 rad"])
def test_unreadable_values_are_refused(text):
    with pytest.raises(UnitError):
        parse_quantity(text)


def test_a_unit_name_unknown_here_waits_for_the_fmus_definitions():
    quantity = parse_quantity("10 furlongs")  # an FMU may define it; resolving the scenario checks
    assert quantity == Quantity(10, "furlongs")
    with pytest.raises(UnitError, match="unknown unit 'furlongs'; known units: rad, deg"):
        quantity.to("m")


def test_units_connect_when_equal_or_undeclared():
    assert dimensions_match("N.m", "N m")
    assert dimensions_match(None, "rad")
    assert not dimensions_match("rad", "rad/s")


@given(finite, st.sampled_from(sorted(UNITS)))
def test_a_value_written_in_any_unit_reads_back_in_that_unit(number, unit):
    quantity = parse_quantity(f"{number!r} {unit}")
    assert quantity == Quantity(number, unit)
    assert quantity.to(unit) == pytest.approx(number, rel=1e-12, abs=1e-300)


@given(finite)
def test_degrees_scale_by_pi_over_180(number):
    assert parse_quantity(f"{number!r} deg").to("rad") == pytest.approx(
        number * math.pi / 180, rel=1e-12, abs=1e-300)


names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,8}", fullmatch=True)


@given(names, names, finite, st.sampled_from(["", " deg", " Hz", " rad"]))
def test_set_assignments_parse_component_variable_and_value(component, variable, number, unit):
    setting = parse_assignment(f"{component}.{variable}={number!r}{unit}")
    assert (setting.target.component, setting.target.variable) == (component, variable)
    assert setting.value == Quantity(number, unit.strip() or None)


@pytest.mark.parametrize("text", ["cpg.A_1", "A_1=3", "cpg.A_1=", ".x=1", "1cpg.x=2"])
def test_bad_set_assignments_are_refused(text):
    with pytest.raises(ValueError):
        parse_assignment(text)


def test_text_that_is_not_a_number_is_kept_for_string_variables():
    assert parse_assignment("cpg.scheme=paper").value == "paper"


@given(st.integers(-2**64, 2**64))
def test_whole_numbers_stay_exact_for_64_bit_integer_variables(number):
    for written in (number, str(number), f"{number:+d}"):
        value = parse_quantity(written).to(None)
        assert value == number and isinstance(value, int)
    assert isinstance(parse_quantity(f"{number}.0").magnitude, float)  # a decimal point: a float


def test_text_for_string_variables_is_kept_as_written():
    number, word = parse_assignment("s.label=12"), parse_assignment("s.label=paper")
    assert (number.text, word.text) == ("12", "paper")
    assert isinstance(number.value, Quantity) and word.value == "paper"
    assert parse_value("") == ""  # empty text, for a String variable


@given(st.floats(1e-6, 1e6) | st.floats(-1e6, -1e-6), st.floats(-1e6, 1e6), finite)
def test_a_display_unit_of_the_fmu_converts_as_fmpy_does(factor, offset, shown):
    """``shown = factor * value + offset`` (FMI's DisplayUnit), so the start value is its inverse."""
    definitions = UnitDefinitions(base={"K": (1.0, 0.0, (0, 0, 0, 0, 1, 0, 0, 0))},
                                  display={"K": {"shown": (factor, offset)}})
    value = Quantity(shown, "shown").to("K", definitions)
    assert value == pytest.approx((shown - offset) / factor, rel=1e-15, abs=1e-300)


@given(finite)
def test_units_with_the_same_base_unit_convert_through_si(number):
    fahrenheit = (5 / 9, 255.3722222222222, (0, 0, 0, 0, 1, 0, 0, 0))
    definitions = UnitDefinitions(base={"K": (1.0, 0.0, fahrenheit[2]), "degF": fahrenheit})
    assert Quantity(number, "degF").to("K", definitions) == pytest.approx(
        5 / 9 * number + 255.3722222222222, rel=1e-12, abs=1e-9)
    with pytest.raises(UnitError, match="does not fit"):
        Quantity(number, "degF").to("m", definitions)
