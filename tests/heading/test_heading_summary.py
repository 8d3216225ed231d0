"""The heading summary plug-in on recorded rows whose figures are known: windows cut at events,
the step metrics from the command's change, the course of a waypoint run, and course.png."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from nacpg_cosim.heading.summary import HeadingSummary

STEP = 0.01


def rows(duration: float, psi, command, x, y, u, reached=None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    t = np.arange(round(duration / STEP) + 1) * STEP
    columns = {"psi_mean": psi(t), "heading_cmd": command(t), "x": x(t), "y": y(t), "u": u(t),
               "reached": np.zeros_like(t) if reached is None else reached(t)}
    return t, columns


def test_a_heading_step_window_is_measured_from_the_commands_change(tmp_path):
    # holds 0, then at 10 s the command steps to 1 rad and psi follows 1 - exp(-(t - 10)): the
    # error is within 5 deg ln(1 / 0.0873) = 2.44 s later; the head swims along x at 0.3 m/s and
    # drifts off its line at 0.02 m/s
    t, columns = rows(20.0, lambda t: np.where(t >= 10, 1 - np.exp(-(t - 10)), 0.0),
                      lambda t: np.where(t >= 10, 1.0, 0.0), lambda t: 0.3 * t, lambda t: 0.02 * t,
                      lambda t: np.where((t >= 10) & (t < 11), 0.3, 0.0))
    run = HeadingSummary().start(SimpleNamespace(component="controller"),
                                 SimpleNamespace(event_times=(10.0,), start_values={}))
    for part in np.array_split(np.arange(len(t)), 7):  # the rows come in batches
        run.add(t[part], {name: values[part] for name, values in columns.items()})
    (held, stepped), notes = run.entries()
    assert notes == [] and (held["from"], held["to"], stepped["from"], stepped["to"]) == (0.0, 10.0, 10.0, 20.0)
    mean_square_time = 1e-4 * 999 * 1000 * 1999 / 6 / 1000  # of t = 0, 0.01, .. 9.99 s
    assert held["rms_heading_error"] == 0.0
    assert held["course_error"] == pytest.approx(0.02 * math.sqrt(mean_square_time), rel=1e-9)
    expected = math.log(1 / math.radians(5))
    assert expected <= stepped["time_to_within"] <= expected + STEP
    assert stepped["settling_time"] == stepped["time_to_within"] and stepped["overshoot"] == 0.0
    assert (stepped["saturated_time"], stepped["limit_hits"]) == pytest.approx((1.0, 1.0))
    assert run.write_files(tmp_path, True) == []  # no course figure in heading mode


def test_a_waypoint_run_is_one_window_with_its_course_until_the_last_waypoint(tmp_path):
    # a head 0.1 m to the left of the leg (0, 0) -> (2, 0), then far off once the waypoint is reached
    t, columns = rows(10.0, lambda t: 0 * t, lambda t: 0 * t, lambda t: 0.25 * t,
                      lambda t: np.where(t <= 8.0, 0.1, 5.0), lambda t: 0 * t,
                      lambda t: np.where(t >= 8.0, 1.0, 0.0))
    columns["y"][0] = 0.0
    start = {"waypoints": 1.0, "wp_x_1": 2.0, "wp_y_1": 0.0, "acceptance_radius": 0.2}
    run = HeadingSummary().start(SimpleNamespace(component="controller"),
                                 SimpleNamespace(event_times=(5.0,), start_values=start))
    run.add(t, columns)
    (entry,), _ = run.entries()
    assert (entry["from"], entry["to"]) == (0.0, 10.0)
    assert entry["course_error"] == pytest.approx(0.1 * math.sqrt(800 / 801))  # the first sample is on it
    (figure,) = run.write_files(tmp_path, alone=True)
    assert figure == tmp_path / "course.png" and figure.read_bytes()[:4] == b"\x89PNG"


def test_missing_recordings_are_a_note():
    run = HeadingSummary().start(SimpleNamespace(component="c"), SimpleNamespace(event_times=(), start_values={}))
    run.add(np.arange(3.0), {"psi_mean": np.zeros(3)})
    assert run.entries() == ([], ["not recorded: heading_cmd, u, reached, x, y; heading metrics skipped"])
