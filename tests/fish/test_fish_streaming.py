"""fish.streaming and the fish's summary plug-in: the metrics of windows computed as the rows come
are those of the whole arrays (fish.simulation.summarize_arrays), whatever the batches and the
event times, and hold a gait period of rows, not the run."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nacpg_cosim.fish import simulation, streaming
from nacpg_cosim.fish import summary as fish_summary
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.simulation import PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, simulate, sinusoidal_gait
from nacpg_cosim.orchestration.summaries import Request, RunInfo

PARAMS = FishParameters()
SECONDS = 30.0
METRICS = ("mean_speed", "lateral_velocity_swing", "yaw_peak_to_peak", "strouhal_number",
           "body_lengths_per_second", "cost_of_transport", "yaw_rate", "path_curvature", "turning_radius", "path_speed")


@cache
def recorded_swim() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """30 s at the paper's initial gait with the tail bent (a turn of 1.8 m radius to the
    right), as the plug-in's roles; omega 1 Hz, then 0.8 Hz from 12 s on (a recorded driver's
    frequency; the metrics read it at each window's end)."""
    gait = sinusoidal_gait(PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, 1.0, offsets=(0.0, 0.0, 0.05, 0.1))
    trajectory = simulate(gait, SECONDS, PARAMS)
    arrays = {name: trajectory[name] for name in fish_summary.RECORDED if name != "energy"}
    arrays["energy"] = trajectory["shaft_energy"]
    arrays["omega"] = np.where(trajectory.time < 12.0 - 1e-9, 2 * math.pi, 1.6 * math.pi)
    return trajectory.time, arrays


def whole_array_windows(time, arrays, events) -> tuple[list[dict], list[str]]:
    """The windows as the plug-in computed them before it streamed: cut at the events, each from
    its rows (the event's row in both), by summarize_arrays (its notes then printed
    np.float64(1.0) for 1.0)."""
    cuts = [float(t) for t in (time[0], *sorted(t for t in events if time[0] < t < time[-1]), time[-1])]
    windows, notes = [], []
    for start, end in zip(cuts[:-1], cuts[1:]):
        chosen = (time >= start - 1e-9) & (time <= end + 1e-9)
        fish = {name: arrays[name][chosen] for name in arrays}
        fish["theta"] = np.column_stack([fish[f"theta_{k}"] for k in range(1, 5)])
        settle = min(fish_summary.SETTLE, (end - start) / 2)
        period = float(2 * math.pi / arrays["omega"][chosen][-1])  # floats: the notes print plain numbers
        try:
            found = simulation.summarize_arrays(time[chosen], fish, PARAMS, 1.0 / period, start + settle)
        except ValueError as error:
            notes.append(f"window {start:g}-{end:g} s: {error}")
            continue
        windows.append({"from": start + settle, "to": end, "period": period, "mean_speed": found.speed,
                        "lateral_velocity_swing": found.lateral_swing, "yaw_peak_to_peak": found.yaw_peak_to_peak,
                        "strouhal_number": found.strouhal, "body_lengths_per_second": found.body_lengths_per_second,
                        "cost_of_transport": found.cost_of_transport, "yaw_rate": found.yaw_rate,
                        "path_curvature": found.path_curvature, "turning_radius": found.turning_radius,
                        "path_speed": found.path_speed})
    return windows, notes


def streamed_windows(time, arrays, events, batch):
    run = fish_summary.SwimSummary().start(Request("fish", {}), RunInfo(tuple(events), {}))
    for start in range(0, len(time), batch):
        run.add(time[start:start + batch], {name: values[start:start + batch] for name, values in arrays.items()})
    return run.entries()


@settings(max_examples=25)
@given(batch=st.integers(50, 5000), event_steps=st.lists(st.integers(1, 2999), max_size=3))
def test_streamed_windows_are_those_of_the_whole_arrays(batch, event_steps):
    """Equal to 1e-12 relative (the extents are maxima over hull vertices: the same products, a
    rounding apart at most); the bounds, periods and notes exactly."""
    time, arrays = recorded_swim()
    events = [step * 0.01 for step in event_steps]
    expected, expected_notes = whole_array_windows(time, arrays, events)
    windows, notes = streamed_windows(time, arrays, events, batch)
    assert notes == expected_notes
    assert len(windows) == len(expected)
    for window, reference in zip(windows, expected):
        assert [window[key] for key in ("from", "to", "period")] == [reference[key] for key in ("from", "to", "period")]
        for name in METRICS:
            assert window[name] == pytest.approx(reference[name], rel=1e-12, abs=1e-15), name


def test_a_window_holds_a_gait_period_of_rows_whatever_its_length():
    """Until the window has lasted twice the settle time, every row is held (a shorter window
    settles for half its length); then the last period's and a margin (1 % and a row)."""
    time, arrays = recorded_swim()
    columns = {name: arrays[name][:1200] for name in streaming.COLUMNS}
    columns["theta"] = np.column_stack([arrays[f"theta_{k}"][:1200] for k in range(1, 5)])
    window = streaming.RunningWindow(PARAMS, 0.0, 5.0)
    held = []
    for start in range(0, 1200, 100):
        window.add(time[start:start + 100], {name: values[start:start + 100] for name, values in columns.items()})
        held.append(window.held_rows)
    assert held[:10] == [100 * (k + 1) for k in range(10)]  # until 10 s: the settle time is not known
    assert held[-1] <= 103  # a period of 100 rows, 1 % and the row at its start
    entry = window.metrics()
    reference = simulation.summarize_arrays(time[:1200], {**{n: arrays[n][:1200] for n in arrays},
                                                          "theta": columns["theta"]}, PARAMS, 1.0, 5.0)
    assert entry["mean_speed"] == pytest.approx(reference.speed, rel=1e-12)


def test_hull_points_keep_every_directions_extremes():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(500, 2))
    hull = streaming.hull_points(points)
    assert len(hull) < 40
    for angle in np.linspace(0.0, math.pi, 37):
        direction = np.array([math.cos(angle), math.sin(angle)])
        assert np.ptp(hull @ direction) == np.ptp(points @ direction)
    line = np.column_stack([np.linspace(-1.0, 2.0, 50), np.zeros(50)])  # a straight swim: no hull
    assert sorted(streaming.hull_points(line)[:, 0].tolist()) == [-1.0, 2.0]


def test_the_plugin_keeps_what_the_animation_of_the_last_seconds_reads(tmp_path):
    """Its tail (the last seconds, ANIMATION_HISTORY and a period before) gives the GIF that the
    whole arrays give, byte for byte; what it keeps does not grow with the run."""
    from nacpg_cosim.fish import animation

    time, arrays = recorded_swim()
    run = fish_summary.SwimSummary().start(Request("fish", {}), RunInfo((), {}, animation_seconds=2.0))
    kept = []
    for start in range(0, len(time), 500):
        run.add(time[start:start + 500], {name: values[start:start + 500] for name, values in arrays.items()})
        kept.append(len(run._tail["time"]))
    assert max(kept[4:]) <= 100 * (2.0 + fish_summary.ANIMATION_HISTORY + 1.25) + 500
    (tmp_path / "streamed").mkdir()
    assert run.write_files(tmp_path / "streamed", alone=True) == [tmp_path / "streamed" / "swim.gif",
                                                                   tmp_path / "streamed" / "swim.mp4"] \
        or not animation.video_encoder()
    animation.write_swim_animation(tmp_path, time, arrays, PARAMS, speed_window=1.25, mp4=False, last_seconds=2.0)
    assert (tmp_path / "streamed" / "swim.gif").read_bytes() == (tmp_path / "swim.gif").read_bytes()
    for period in (0.5, 1.0, 4.0):  # the tail covers what the first frame reads
        assert animation.history(period) <= fish_summary.ANIMATION_HISTORY + period


@settings(max_examples=25)
@given(rows=st.integers(1, 20_000), batch=st.integers(1, 3000), capacity=st.integers(2, 500))
def test_a_decimated_track_keeps_every_stride_th_row_and_the_last_within_its_capacity(rows, batch, capacity):
    time = np.arange(rows) * 0.01
    track = streaming.DecimatedTrack(capacity)
    for start in range(0, rows, batch):
        part = slice(start, start + batch)
        track.add(time[part], 2 * time[part], -time[part])
    stride = 1
    while math.ceil(rows / stride) > capacity:  # the smallest power of two that fits
        stride *= 2
    assert track.stride == stride
    expected = np.unique(np.concatenate([time[::stride], time[-1:]]))
    assert np.array_equal(track.points(), np.column_stack([expected, 2 * expected, -expected]))


def test_the_plugin_draws_the_marked_course_in_the_animation_and_course_png(tmp_path):
    """With markers (the heading controller's waypoints): course.png, and the GIF's frames show
    them in WAYPOINT's colour, drawn from a track of at most 2,049 points; without: neither."""
    from PIL import Image

    from nacpg_cosim.fish import animation

    time, arrays = recorded_swim()
    written = {}
    for name, markers in (("marked", ((1.0, 0.5, 0.2), (2.0, -1.0, 0.2))), ("plain", ())):
        run = fish_summary.SwimSummary().start(Request("fish", {}), RunInfo((), {}, 1.0, markers))
        for start in range(0, len(time), 700):
            run.add(time[start:start + 700], {key: values[start:start + 700] for key, values in arrays.items()})
        (tmp_path / name).mkdir()
        written[name] = {path.name for path in run.write_files(tmp_path / name, alone=True)}
        with Image.open(tmp_path / name / "swim.gif") as gif:
            gif.seek(gif.n_frames - 1)
            colour = animation.PALETTE[3 * animation.WAYPOINT:3 * animation.WAYPOINT + 3]
            written[name, "waypoint pixels"] = np.count_nonzero((np.asarray(gif.convert("RGB")) == colour).all(axis=-1))
        if markers:
            assert len(run._track.points()) <= run._track.capacity + 1
    assert {"course.png", "swim.gif"} <= written["marked"] and written[("marked", "waypoint pixels")] > 20
    assert "course.png" not in written["plain"] and written[("plain", "waypoint pixels")] == 0
