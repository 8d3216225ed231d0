"""fish.animation: the GIF lasts as long as the run at 25 fps, a mirrored gait draws mirrored
frames pixel for pixel, a straight fish a symmetric one, and the captions' figures are the metrics'."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from nacpg_cosim.fish import animation, metrics
from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.simulation import PAPER_INITIAL_AMPLITUDES, PAPER_INITIAL_PHASE_LAGS, simulate, sinusoidal_gait

PARAMS = FishParameters()
RECORDED = animation.RECORDED_OUTPUTS + animation.VELOCITY_OUTPUTS


def swim_of(amplitudes, duration: float, params: FishParameters = PARAMS, name: str = "") -> animation.Swim:
    trajectory = simulate(sinusoidal_gait(amplitudes, PAPER_INITIAL_PHASE_LAGS, frequency=1.0), duration, params)
    return animation.Swim.from_arrays(trajectory.time, {key: trajectory[key] for key in RECORDED}, params, name)


@pytest.fixture(scope="module")
def initial_swim() -> animation.Swim:
    return swim_of(PAPER_INITIAL_AMPLITUDES, 3.0)


def scene(frame: Image.Image) -> np.ndarray:
    """The drawn view below the caption, as palette indices."""
    return np.asarray(frame)[frame.height - animation.SCENE_SIZE[1]:]


@pytest.mark.parametrize("every, duration, frames", [(1, 3.0, 75), (1, 2.53, 63), (5, 3.0, 60)])
def test_the_gif_plays_the_run_at_25_frames_per_second(initial_swim, tmp_path, every, duration, frames):
    """Recorded at 100 Hz, a frame every 4th row; at 20 Hz, a row is held for one or two frames,
    which the GIF stores as one frame of 40 or 80 ms: the run plays in real time either way."""
    rows = slice(0, round(duration / 0.01) + 1, every)
    arrays = {key: getattr(initial_swim, key)[rows] for key in ("x", "y", "psi", "theta")}
    written = animation.write_swim_animation(tmp_path, initial_swim.time[rows], arrays, PARAMS, mp4=False)
    assert written == [tmp_path / "swim.gif"]
    with Image.open(written[0]) as gif:
        assert gif.n_frames == frames
        assert gif.size == (animation.SCENE_SIZE[0], animation.SCENE_SIZE[1] + 36)
        durations = []
        for index in range(gif.n_frames):
            gif.seek(index)
            durations.append(gif.info["duration"])
    assert set(durations) == ({40} if every == 1 else {40, 80})
    assert sum(durations) == 40 * math.floor(duration * 25 + 1e-9)  # the run's length, to a frame


def test_frames_show_the_last_row_at_or_before_their_time():
    time = np.arange(0, 201) * 0.01
    np.testing.assert_array_equal(animation.frame_rows(time), 4 * np.arange(50))
    coarse = np.arange(0, 41) * 0.05
    np.testing.assert_array_equal(animation.frame_rows(coarse), np.floor(np.arange(50) * 0.04 / 0.05 + 1e-9))
    assert len(animation.frame_rows(np.array([3.0]))) == 1


def test_a_mirrored_gait_draws_mirrored_frames():
    swim = swim_of(PAPER_INITIAL_AMPLITUDES, 2.0)
    mirror = swim_of([-a for a in PAPER_INITIAL_AMPLITUDES], 2.0)
    np.testing.assert_array_equal(mirror.y, -swim.y)  # the dynamics are mirror-symmetric
    frames, mirrored = animation.swim_frames(swim), animation.swim_frames(mirror)
    assert len(frames) == len(mirrored) == 50
    asymmetric = 0
    for frame, other in zip(frames, mirrored):
        np.testing.assert_array_equal(scene(other), scene(frame)[::-1])
        np.testing.assert_array_equal(np.asarray(other)[:36], np.asarray(frame)[:36])  # same caption
        asymmetric += int(np.count_nonzero(scene(frame) != scene(frame)[::-1]) > 100)
    assert asymmetric > 40  # the swimming body is not symmetric itself: the flip is a real check


def test_a_straight_fish_draws_a_symmetric_body_on_its_axis():
    params = FishParameters(initial_surge_speed=0.3)
    swim = swim_of([0.0] * 4, 1.0, params)
    view_scale = animation.SCENE_SIZE[0] / (animation.VIEW_BODY_LENGTHS * params.body_length)
    for frame in animation.swim_frames(swim)[::10]:
        drawn = scene(frame)
        np.testing.assert_array_equal(drawn, drawn[::-1])
        body_rows = np.flatnonzero(np.isin(drawn, [animation.BODY, animation.EDGE]).any(axis=1))
        assert body_rows.size and np.ptp(body_rows) + 1 == pytest.approx(params.head_width * view_scale, abs=2)


def test_captions_use_the_metrics_over_the_last_window(initial_swim):
    rows = animation.frame_rows(initial_swim.time)
    swings = animation.trailing_lateral_swing(initial_swim, rows, 1.0)
    assert np.isnan(swings[rows < 100]).all()  # less than a period swum
    t, last = initial_swim.time, rows[-1]
    window = slice(last - 100, last + 1)
    expected = metrics.lateral_velocity_swing(t[window], initial_swim.x[window], initial_swim.y[window],
                                              initial_swim.psi[window], *initial_swim.velocity[window].T,
                                              1.0, t[last - 100])
    assert swings[-1] == pytest.approx(expected, rel=1e-12) and 0.05 < expected < 0.3
    sways = animation.trailing_lateral_swing(initial_swim, rows, 1.0, frame="head")
    sway = metrics.velocity_swing(t[window], initial_swim.x[window], initial_swim.y[window],
                                  initial_swim.psi[window], *initial_swim.velocity[window].T, 1.0,
                                  t[last - 100], frame="head")
    assert sways[-1] == pytest.approx(sway, rel=1e-12) and sway < 0.9 * expected  # 0.095 vs 0.125 in the env
    with pytest.raises(ValueError, match="unknown swing frame 'body'"):
        animation.trailing_lateral_swing(initial_swim, rows, 1.0, frame="body")
    time = np.linspace(0.0, 2.0, 201)
    speed = animation.trailing_speed(time, 0.3 * time, 0.4 * time, np.array([0, 50, 200]), 1.0)
    np.testing.assert_allclose(speed, [0.0, 0.5, 0.5], rtol=1e-12)


def test_side_by_side_swims_share_the_time(initial_swim):
    other = swim_of([math.radians(a) for a in (15, 29, 34, 57)], 2.0, name="other")
    frames = animation.swim_frames([initial_swim, other])
    assert len(frames) == 50 and frames[0].size == (2 * animation.SCENE_SIZE[0], animation.SCENE_SIZE[1] + 36)


def test_missing_outputs_are_named():
    with pytest.raises(ValueError, match="without psi, theta_3"):
        animation.Swim.from_arrays(np.arange(3.0), {"x": np.zeros(3), "y": np.zeros(3), "theta_1": np.zeros(3),
                                                    "theta_2": np.zeros(3), "theta_4": np.zeros(3)}, PARAMS)
    with pytest.raises(ValueError, match=r"3 time samples but \{'y': 2\} values"):
        animation.Swim.from_arrays(np.arange(3.0), {key: np.zeros(2 if key == "y" else 3) for key in RECORDED},
                                   PARAMS)
    with pytest.raises(ValueError, match="increase"):
        animation.Swim.from_arrays(np.zeros(3), {key: np.zeros(3) for key in RECORDED}, PARAMS)


def test_the_mp4_is_written_only_where_an_encoder_is(initial_swim, tmp_path, monkeypatch):
    arrays = {"x": initial_swim.x, "y": initial_swim.y, "psi": initial_swim.psi, "theta": initial_swim.theta}
    encoder = animation.video_encoder()
    if encoder is not None:
        written = animation.write_swim_animation(tmp_path, initial_swim.time, arrays, PARAMS)
        assert written == [tmp_path / "swim.gif", tmp_path / "swim.mp4"]
        assert (tmp_path / "swim.mp4").read_bytes()[4:8] == b"ftyp"
        probe = shutil.which("ffprobe", path=str(Path(encoder).parent))
        if probe is not None:  # the video plays the run as the GIF does: 3 s at 25 frames per second
            stream = json.loads(subprocess.run(
                [probe, "-v", "error", "-select_streams", "v:0", "-count_frames", "-show_entries",
                 "stream=codec_name,width,height,avg_frame_rate,nb_read_frames,duration", "-of", "json",
                 str(tmp_path / "swim.mp4")], capture_output=True, text=True, check=True).stdout)["streams"][0]
            assert (stream["codec_name"], stream["avg_frame_rate"]) == ("h264", "25/1")
            assert int(stream["nb_read_frames"]) == 75
            assert float(stream["duration"]) == pytest.approx(3.0)
            with Image.open(tmp_path / "swim.gif") as gif:  # padded to even sizes for yuv420p
                assert (stream["width"], stream["height"]) == (gif.width + gif.width % 2, gif.height + gif.height % 2)
    monkeypatch.setattr(animation, "video_encoder", lambda: None)
    assert animation.write_swim_animation(tmp_path, initial_swim.time, arrays, PARAMS,
                                          name="bare") == [tmp_path / "bare.gif"]
    assert not (tmp_path / "bare.mp4").exists()


def test_the_module_command_animates_a_gait(tmp_path, capsys):
    assert animation.main([str(tmp_path), "--seconds", "1", "--frame", "0.5", "--no-mp4",
                           "--amplitudes", "5", "10", "15", "20"]) == 0
    assert capsys.readouterr().out.split() == [str(tmp_path / "swim.gif"), str(tmp_path / "swim-frame.png")]
    with Image.open(tmp_path / "swim.gif") as gif, Image.open(tmp_path / "swim-frame.png") as frame:
        assert gif.n_frames == 25 and frame.size == gif.size
    with pytest.raises(SystemExit) as exit_info:
        animation.main([str(tmp_path), "--seconds", "-1"])
    assert exit_info.value.code == 2
    assert "--seconds -1.0" in capsys.readouterr().err


def test_cached_glyphs_write_the_ink_of_pils_own_text():
    """No glyph is clipped (a comma reaches left of its origin): as many pixels as ImageDraw.text."""
    from PIL import ImageDraw

    text = "A = [15, 29, 34, 57], dphi = [55, 59, 60], V_range 0.082, 0.1, 0.2, 0.3, 0.4, 0.5 m/s"
    captions = animation._caption_text()
    cached, drawn = Image.new("P", (600, 16)), Image.new("P", (600, 16))
    captions.write(cached, 6, 0, text, 1)
    ImageDraw.Draw(drawn).text((6, 0), text, fill=1, font=captions.font)
    ink, expected = np.count_nonzero(np.asarray(cached)), np.count_nonzero(np.asarray(drawn))
    assert expected > 400 and abs(ink - expected) <= 0.01 * expected  # a clipped comma loses 2 of its 3


def test_the_last_seconds_draw_the_same_pictures_as_the_whole_animation():
    """A bounded animation reads only the rows its frames need, and draws what the whole run's
    animation shows at those times, pixel for pixel (the trail, camera and captions included)."""
    swim = swim_of(PAPER_INITIAL_AMPLITUDES, 7.0)
    whole = animation.swim_frames(swim)
    last = list(animation.iter_swim_frames(swim, last_seconds=1.5))
    assert len(whole) == 175 and len(last) == 37  # floor(1.5 * 25) frames, the last ones
    for frame, expected in zip(last, whole[-37:]):
        np.testing.assert_array_equal(np.asarray(frame), np.asarray(expected))
    assert len(list(animation.iter_swim_frames(swim, last_seconds=60.0))) == 175  # shorter: all of it


def distinct_frames(count: int, size=(40, 30)):
    """Palette frames of :data:`animation.PALETTE`, each with a block in another place."""
    for index in range(count):
        frame = Image.new("P", size, animation.WATER)
        frame.putpalette(animation.PALETTE)
        frame.paste(animation.BODY, (index % size[0], 5, index % size[0] + 3, 12))
        yield frame


def test_the_gif_is_written_frame_by_frame_holding_at_most_one(tmp_path):
    """The writer keeps no reference to a frame once the next one differs: drawing 200 frames holds
    one or two at any time; the GIF still decodes to every frame given, repeats merged."""
    import weakref

    given, alive = [], []
    with animation.GifWriter(tmp_path / "a.gif") as gif:
        for index, frame in enumerate(distinct_frames(200)):
            given.append(np.asarray(frame.convert("RGB")))
            for _ in range(1 + (index == 50)):  # frame 50 twice: one frame of 80 ms
                gif.add(frame)
            alive.append(weakref.ref(frame))
            del frame
            alive = [ref for ref in alive if ref() is not None]
            assert len(alive) <= 1
    with Image.open(tmp_path / "a.gif") as decoded:
        assert decoded.n_frames == 200
        durations = []
        for index in range(200):
            decoded.seek(index)
            durations.append(decoded.info["duration"])
            np.testing.assert_array_equal(np.asarray(decoded.convert("RGB")), given[index])
    assert durations == [40] * 50 + [80] + [40] * 149


def test_an_interrupted_animation_leaves_a_gif_of_the_frames_drawn_and_no_mp4(tmp_path, monkeypatch):
    def interrupted():
        yield from distinct_frames(30)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        animation.write_animation(tmp_path / "swim", interrupted())
    with Image.open(tmp_path / "swim.gif") as gif:
        assert gif.n_frames == 30
    assert not (tmp_path / "swim.mp4").exists()
    assert sorted(path.name for path in tmp_path.iterdir()) == ["swim.gif"]


def test_the_course_map_shows_the_marked_places_and_the_path_swum_and_nothing_else_changes(initial_swim):
    """Each waypoint's circle in WAYPOINT's colour, at its radius from its centre in the map (a
    pixel's rounding); the path up to the frame's time; outside the map, the frame without a course."""
    markers = np.array([[0.5, 0.3, 0.1], [1.0, -0.3, 0.05]])
    course = animation.Course(markers, np.column_stack([initial_swim.time, initial_swim.x, initial_swim.y])[::7])
    with_map = [scene(frame) for frame in animation.iter_swim_frames(initial_swim, course=course)]
    without = [scene(frame) for frame in animation.iter_swim_frames(initial_swim)]
    course_map = animation.CourseMap(course, animation.SCENE_SIZE)
    left, top, right, bottom = course_map.box
    inside = np.zeros(with_map[0].shape, dtype=bool)
    inside[top:bottom + 1, left:right + 1] = True
    for drawn, plain in zip(with_map, without):
        assert np.array_equal(drawn[~inside], plain[~inside])
        assert not (plain == animation.WAYPOINT).any()
    rows, columns = np.nonzero(with_map[-1] == animation.WAYPOINT)
    centres = course_map.pixels(markers[:, :2])
    radii = markers[:, 2] * (animation.MAP_SIZE - 2 * animation.MAP_MARGIN) / np.ptp(
        np.concatenate([course.path[:, 1:], markers[:, :2] - markers[:, 2:], markers[:, :2] + markers[:, 2:]]),
        axis=0).max()
    distances = np.hypot(columns[:, None] + 0.5 - centres[:, 0], rows[:, None] + 0.5 - centres[:, 1])
    assert (np.min(np.abs(distances - radii), axis=1) < 1.5).all()
    assert set(np.argmin(np.abs(distances - radii), axis=1)) == {0, 1}  # both circles drawn
    path_pixels = [np.count_nonzero(frame[inside] == animation.PATH) for frame in with_map]
    assert path_pixels[0] < path_pixels[len(path_pixels) // 2] < path_pixels[-1]  # the path grows
