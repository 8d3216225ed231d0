"""The heading summary plug-in on recorded rows whose figures are known: windows cut at events,
the step metrics from the command's change, the course of a waypoint run and its markers; the
figures computed as the rows come equal those of the whole arrays (heading.metrics), whatever
the batches, in memory that does not grow with the run."""

import math
import tracemalloc
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from nacpg_cosim.heading import metrics
from nacpg_cosim.heading.controller import PERIOD
from nacpg_cosim.heading.streaming import LEG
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
    assert run.write_files(tmp_path, alone=True) == []  # the fish's plug-in draws the course
    request = SimpleNamespace(component="controller", variables={"x": ("fish", "x"), "y": ("fish", "y")})
    assert HeadingSummary().markers(request, SimpleNamespace(start_values=start)) == {"fish": [(2.0, 0.0, 0.2)]}
    assert HeadingSummary().markers(request, SimpleNamespace(start_values={})) == {}  # heading mode


def test_missing_recordings_are_a_note():
    run = HeadingSummary().start(SimpleNamespace(component="c"), SimpleNamespace(event_times=(), start_values={}))
    run.add(np.arange(3.0), {"psi_mean": np.zeros(3)})
    assert run.entries() == ([], ["not recorded: heading_cmd, u, reached, x, y; heading metrics skipped"])


def recorded_loop(seed: int, waypoints: int, seconds: float = 30.0, events=()) -> tuple[np.ndarray, dict]:
    """A controller's rows of ``seconds``: the command steps one tick after each event and once
    more between them, psi follows it in a decaying oscillation (in and out of the 5 deg band
    before it settles), u crosses its limit 0.3, the head swims a wavy path and reaches a
    waypoint every few seconds (``waypoints`` of them)."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(seconds / STEP) + 1) * STEP
    changes = sorted([0.0, *(e + STEP for e in events), float(rng.uniform(0.0, seconds))])
    command, since = np.zeros_like(t), np.zeros_like(t)
    for change in changes:
        command[t >= change - 1e-9], since[t >= change - 1e-9] = rng.uniform(-4.0, 4.0), change
    decay, frequency = rng.uniform(0.3, 3.0), rng.uniform(1.0, 6.0)
    psi = command - rng.uniform(-3.0, 3.0) * np.exp(-(t - since) / decay) * np.cos(frequency * (t - since))
    reached = np.zeros_like(t)
    for when in np.sort(rng.uniform(0.0, seconds * 1.2, waypoints)):
        reached += t >= when
    return t, {"psi_mean": psi, "heading_cmd": command, "u": 0.35 * np.sin(0.7 * t + rng.uniform(0, 6)),
               "reached": reached, "x": np.cumsum(0.003 * np.cos(0.2 * t)), "y": np.cumsum(0.003 * np.sin(0.3 * t))}


def whole_array_windows(t, columns, events, waypoints, b_max=0.3) -> list[dict]:
    """The windows as heading.metrics gives them from each window's whole arrays."""
    cuts = [t[0], *events, None]
    windows = []
    for start, end in zip(cuts[:-1], cuts[1:]):
        chosen = (t >= start - 1e-9) & ((t < end - 1e-9) if end is not None else True)
        time, rows = t[chosen], {name: values[chosen] for name, values in columns.items()}
        psi, command, x, y = rows["psi_mean"], rows["heading_cmd"], rows["x"], rows["y"]
        since = time[0] if waypoints else metrics.last_command_change(time, command)
        first = int(np.searchsorted(time, since))
        if waypoints:
            done = np.flatnonzero(rows["reached"] >= len(waypoints))
            stop = done[0] + 1 if len(done) else len(time)
            course, x, y = [(x[0], y[0]), *waypoints], x[:stop], y[:stop]
        else:
            course = [(x[first], y[first]), (x[first] + LEG * math.cos(command[first]),
                                             y[first] + LEG * math.sin(command[first]))]
            x, y = x[first:], y[first:]
        at_limit = np.abs(rows["u"]) >= b_max
        windows.append({"from": start, "to": time[-1] if end is None else end,
                        "rms_heading_error": metrics.rms_heading_error(time, psi, command, since=since),
                        "time_to_within": metrics.time_to_within(time, psi, command, since=since),
                        "settling_time": metrics.settling_time(time, psi, command, since=since),
                        "overshoot": metrics.overshoot(time, psi, command, since=since),
                        "course_error": metrics.course_error(x, y, course),
                        "saturated_time": np.count_nonzero(at_limit) * PERIOD,
                        "limit_hits": np.count_nonzero(at_limit[1:] & ~at_limit[:-1]) + at_limit[0]})
    return windows


def streamed(t, columns, events, start_values, batches) -> list[dict]:
    run = HeadingSummary().start(SimpleNamespace(component="controller"),
                                 SimpleNamespace(event_times=tuple(events), start_values=start_values))
    begin = 0
    while begin < len(t):  # the batch sizes in turn
        for size in batches:
            end = begin + size
            run.add(t[begin:end], {name: values[begin:end] for name, values in columns.items()})
            begin = end
    entries, notes = run.entries()
    assert notes == []
    return entries


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**16), waypoints=st.sampled_from([0, 3]),
       event_steps=st.lists(st.integers(1, 2999), max_size=3, unique=True),
       batches=st.lists(st.integers(1, 800), min_size=1, max_size=8))
@example(seed=1, waypoints=0, event_steps=[1000], batches=[1]).via("every row a batch of its own")
@example(seed=2, waypoints=3, event_steps=[], batches=[2, 3]).via("a batch ends at each sample or next to it")
def test_streamed_windows_are_those_of_the_whole_arrays(seed, waypoints, event_steps, batches):
    """In heading mode (windows cut at the events) and in waypoint mode (one window), whatever
    the batch sizes (taken in turn): equal to 1e-12 relative (the sums' rounding), the bounds
    exactly."""
    events = sorted(step * STEP for step in event_steps)
    t, columns = recorded_loop(seed, waypoints, events=events)
    course = [(1.0, 0.5), (1.5, 2.0), (0.0, 1.0)][:waypoints]
    start = {"waypoints": float(waypoints), **{f"wp_{axis}_{k}": float(point[i]) for k, point in
                                               enumerate(course, start=1) for i, axis in enumerate("xy")}}
    expected = whole_array_windows(t, columns, [] if waypoints else events, course)
    found = streamed(t, columns, events, start, batches)
    assert [(w["from"], w["to"]) for w in found] == [(w["from"], w["to"]) for w in expected]
    for window, reference in zip(found, expected):
        assert window.keys() == reference.keys()
        for name, value in reference.items():
            assert window[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name


def test_an_hour_long_window_takes_the_memory_of_a_minute():
    """The summarizer holds a few numbers, not the rows: an hour of one window (360,000 rows, 7
    floats each, 20 MB kept before it streamed) in batches of 5,000 rows adds under 20 kB."""
    t, columns = recorded_loop(5, 0, seconds=50.0 - STEP)
    run = HeadingSummary().start(SimpleNamespace(component="controller"),
                                 SimpleNamespace(event_times=(), start_values={}))
    tracemalloc.start()
    try:
        for batch in range(72):
            run.add(t + 50.0 * batch, columns)
            if batch == 0:
                after_first, _ = tracemalloc.get_traced_memory()
        held, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert held - after_first < 20_000
    (entry,), _ = run.entries()
    assert entry["to"] == pytest.approx(3600.0 - STEP)
