"""HeadingController.fmu: the native FMI 2.0 and 3.0 flavours compute the pythonfmu reference's
outputs bit for bit, which are the pure law's; its own refusals. The FMI checks every native FMU
passes (misuse, host steps, states, hosts, valgrind) are the parametrized ones of tests/fmus."""

import math

import pytest
from fmi_host import Instance, Instance3

from nacpg_cosim.heading.controller import Course, Gains, HeadingLaw

pytestmark = pytest.mark.integration

COURSE = {"waypoints": 3.0, "acceptance_radius": 0.25, "wp_x_1": 1.0, "wp_y_1": 0.0, "wp_x_2": 1.0, "wp_y_2": 1.0,
          "wp_x_3": 0.0, "wp_y_3": 1.0}
START = {"k_p": 0.8, "k_i": 0.3, "b_max": 0.4, "w_3": 0.5, "w_4": -0.25, "window": 0.37}


def inputs(k: int, waypoints: bool) -> dict[str, float]:
    """A fish that weaves as it turns a circle and a half, a heading step at 1 s, and a head going
    round the course."""
    t = k * 0.01
    angle = 1.5 * math.pi * t / 4.0
    return {"psi": 3 * math.pi * t / 4.0 + 0.25 * math.sin(2 * math.pi * t), "psi_cmd": 2.0 if t >= 1.0 else -0.5,
            **({"x": 0.5 + 0.6 * math.cos(angle - math.pi / 2), "y": 0.5 + 0.6 * math.sin(angle - math.pi / 2)}
               if waypoints else {})}


OUTPUTS = ("b_1", "b_2", "b_3", "b_4", "u", "error", "heading_cmd", "integral", "psi_mean", "reached")


def fmu_run(instance: Instance, waypoints: bool, steps: int = 400) -> list[list[float]]:
    rows = []
    for k in range(steps):
        for name, value in inputs(k, waypoints).items():
            instance.set(name, value)
        instance.step()
        rows.append(instance.get(*OUTPUTS))
    instance.close()
    return rows


def law_run(waypoints: bool, steps: int = 400) -> list[list[float]]:
    gains = Gains(START["k_p"], START["k_i"], START["b_max"], (1.0, 1.0, 0.5, -0.25), START["window"])
    points = tuple((COURSE[f"wp_x_{k}"], COURSE[f"wp_y_{k}"]) for k in (1, 2, 3)) if waypoints else ()
    law = HeadingLaw(gains, Course(points, COURSE["acceptance_radius"]))
    rows = []
    for k in range(steps):
        law.tick(**inputs(k, waypoints), **({} if waypoints else {"x": 0.0, "y": 0.0}))
        rows.append([*law.offsets, law.u, law.error, law.heading_cmd, law.integral, law.psi_mean, law.reached])
    return rows


@pytest.mark.parametrize("waypoints", [False, True], ids=["heading", "waypoints"])
def test_native_fmi2_and_fmi3_and_pythonfmu_give_the_law_bit_for_bit(fmu_dir, waypoints):
    start = {**START, **(COURSE if waypoints else {})}
    expected = law_run(waypoints)
    assert max(abs(row[4]) for row in expected) == START["b_max"]  # the run saturates,
    assert len({row[4] for row in expected}) > 50  # and moves between
    assert expected[-1][-1] == (3.0 if waypoints else 0.0)
    for instance in (Instance(fmu_dir / "python/HeadingController.fmu", start),
                     Instance(fmu_dir / "HeadingController.fmu", start),
                     Instance3(fmu_dir / "fmi3/HeadingController.fmu", start)):
        assert fmu_run(instance, waypoints) == expected, instance.unzipped


@pytest.mark.parametrize("flavour", ["native", "python"])
@pytest.mark.parametrize("name, value, reason", [
    ("b_max", 0.0, "must be > 0"), ("b_max", 1.5, "must be <= 1"), ("waypoints", 2.5, "must be a whole number"),
    ("waypoints", 9.0, "must be <= 8"), ("acceptance_radius", 0.0, "must be > 0"), ("w_2", -1.5, "must be >= -1"),
    ("window", 3.0, "must be <= 2"), ("k_i", -0.1, "must be >= 0"),
])
def test_bad_parameters_are_refused_naming_the_variable_and_the_value(fmu_dir, flavour, name, value, reason):
    folder = fmu_dir if flavour == "native" else fmu_dir / "python"
    instance = Instance(folder / "HeadingController.fmu", initialize=False)
    message = instance.refuse(name, value)
    assert f"{name} = {value!r}" in message and reason in message, message
    instance.initialize()
    instance.close()
