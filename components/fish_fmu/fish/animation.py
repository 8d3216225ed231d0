"""Animations of the swimming fish: the body from above, drawn with PIL, written as GIF and MP4.

Each frame shows the body (:mod:`fish.outline`, the simulated body itself), a fading trail of
the head's centre of mass over the last :data:`TRAIL_SECONDS`, and a caption with the time, the
speed and, where the velocities were recorded, V_range. Playback is real time at :data:`FPS`
frames per second: frame k shows the last recorded row at or before k / FPS seconds, so a run
recorded at 100 Hz is decimated by 4 (a row recorded more coarsely is held, and the GIF stores
the repeats as one longer frame), and the animation lasts as long as the run, or its last
``last_seconds`` (``orchestrate run`` shows the last minute).

**Camera.** It follows the fish (:func:`camera_centres`): its centre is the head's track averaged
over the last gait period (or second), so the body stays large and centred while its sway, yaw
and the tail's travelling wave show against a world-fixed grid that scrolls by. A fixed
frame with the whole path was the other choice: a 20 s swim covers about 6 m, eleven body
lengths, and the tail's wave would be a few pixels wide in it. The view spans
:data:`VIEW_BODY_LENGTHS` body lengths, whatever the fish's size. Given a course (waypoints, and
the whole path decimated), a small map in the corner shows what the view cannot
(:class:`CourseMap`).

Frames are palette images drawn with PIL.ImageDraw (no matplotlib per frame), one at a time
(:func:`iter_swim_frames`), and written as they come (:func:`write_animation`: the GIF by
:class:`GifWriter`, then the MP4 from it by ffmpeg), so no frame is held: a 20 s run's 500
frames draw in about half a second, and with the GIF and the MP4 cost about two
(``benchmarks/bench_animation.py``). The view
maps world y to rows symmetrically about the camera, so a mirrored swim (y, psi and the joint
angles negated) draws the mirrored picture below the caption.
"""

from __future__ import annotations

import logging
import math
import shutil
import subprocess
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from PIL import GifImagePlugin, Image, ImageDraw, ImageFont

from . import metrics
from .bodies import JOINT_COUNT
from .outline import BodyGeometry, Outline, as_geometry, body_outline
from .parameters import FishParameters

logger = logging.getLogger(__name__)

FPS = 25
"""Frames per second of real (simulated) time."""
TRAIL_SECONDS = 3.0
"""How far back the head's trail reaches [s]."""
TRAIL_SHADES = 12
"""Steps of the trail's fading, from the water's colour to the trail's."""
VIEW_BODY_LENGTHS = 2.4
"""Width of the view in body lengths."""
GRID_SPACING = 0.1
"""World-fixed grid lines every this many metres [m]."""
SCENE_SIZE = (400, 221)
"""Width and height of one swimmer's view [px]; the height odd, so that a fish on the camera's
axis lies along the middle of a row of pixels and draws symmetric."""
CAPTION_LINE_HEIGHT = 16
"""[px]"""

RECORDED_OUTPUTS = ("x", "y", "psi", *(f"theta_{k}" for k in range(1, JOINT_COUNT + 1)))
"""The fish outputs an animation needs: the head pose and the joint angles."""
VELOCITY_OUTPUTS = ("vx", "vy", "r")
"""With these too, captions show V_range (the head's lateral velocity swing)."""

WATER, GRID, BODY, EDGE, TEXT, CAPTION, SEPARATOR = range(7)
TRAIL = 7
"""First of the TRAIL_SHADES palette entries of the trail, faintest first."""
WAYPOINT = TRAIL + TRAIL_SHADES
"""The course map's marked places."""
PATH = WAYPOINT - 1
"""The course map's path: the trail's full colour."""
MAP_SIZE = 96
"""Side of the course map [px], in the lower right corner of the view."""
MAP_MARGIN = 4
"""Pixels between the course map and the view's edges, and round the course inside it."""
_COLOURS = {WATER: (232, 241, 250), GRID: (205, 218, 232), BODY: (86, 125, 178), EDGE: (28, 46, 82),
            TEXT: (20, 20, 20), CAPTION: (255, 255, 255), SEPARATOR: (120, 120, 120)}
_TRAIL_COLOUR = (225, 110, 25)
_WAYPOINT_COLOUR = (190, 30, 140)


def _palette() -> list[int]:
    colours = [_COLOURS[i] for i in range(TRAIL)]
    water, trail = np.array(_COLOURS[WATER]), np.array(_TRAIL_COLOUR)
    for shade in range(1, TRAIL_SHADES + 1):
        colours.append(tuple(np.round(water + (trail - water) * shade / TRAIL_SHADES).astype(int)))
    colours.append(_WAYPOINT_COLOUR)
    flat = [channel for colour in colours for channel in colour]
    return flat + [0] * (3 * 32 - len(flat))  # 32 colours: 5-bit GIF codes, faster to encode


PALETTE = _palette()
"""The frames' palette of 32 colours: the entries named above, the trail's shades, then :data:`WAYPOINT`'s."""


class _Caption:
    """Text from glyphs rendered once: FreeType costs a millisecond per string, a frame has two to
    four. Glyphs are two-level masks, as PIL draws text on palette images."""

    def __init__(self) -> None:
        try:
            self.font = ImageFont.load_default(size=12)
        except (TypeError, ImportError, OSError):  # Pillow without FreeType: its bitmap font
            self.font = ImageFont.load_default()
        self._glyphs: dict[str, tuple[Image.Image, float]] = {}

    MARGIN = 3
    """Pixels around a glyph's advance: some (a comma) reach left of their origin."""

    def _glyph(self, character: str) -> tuple[Image.Image, float]:
        if character not in self._glyphs:
            advance = self.font.getlength(character)
            mask = Image.new("1", (int(np.ceil(advance)) + 2 * self.MARGIN, CAPTION_LINE_HEIGHT))
            ImageDraw.Draw(mask).text((self.MARGIN, 0), character, fill=1, font=self.font)
            self._glyphs[character] = mask, advance
        return self._glyphs[character]

    def write(self, image: Image.Image, left: float, top: int, text: str, colour: int) -> None:
        for character in text:
            mask, advance = self._glyph(character)
            if not character.isspace():
                image.paste(colour, (round(left) - self.MARGIN, top), mask)
            left += advance


_caption_text = cache(_Caption)


@dataclass(frozen=True)
class Swim:
    """One recorded swim: what an animation draws, SI units."""

    time: np.ndarray
    """[s], increasing, shape (n,)."""
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    theta: np.ndarray
    """Joint angles, shape (n, 4) [rad]."""
    geometry: BodyGeometry
    name: str = ""
    velocity: np.ndarray | None = None
    """vx, vy, r, shape (n, 3), where recorded: captions then show V_range."""

    @classmethod
    def from_arrays(cls, time: np.ndarray, arrays: Mapping[str, np.ndarray],
                    body: BodyGeometry | FishParameters, name: str = "") -> Swim:
        """From recorded columns: ``x``, ``y``, ``psi`` and ``theta`` (n x 4) or ``theta_1..4``;
        ``vx``, ``vy`` and ``r`` too if there."""
        missing = [key for key in ("x", "y", "psi") if key not in arrays]
        if "theta" in arrays:
            theta = np.asarray(arrays["theta"], dtype=float)
        else:
            names = RECORDED_OUTPUTS[3:]
            missing += [key for key in names if key not in arrays]
            theta = None if missing else np.column_stack([arrays[key] for key in names])
        if missing:
            raise ValueError(f"cannot animate the fish without {', '.join(missing)}")
        time = np.asarray(time, dtype=float)
        if len(time) == 0 or np.any(np.diff(time) <= 0.0):
            raise ValueError("time must hold at least one sample and increase")
        velocity = (np.column_stack([arrays[key] for key in VELOCITY_OUTPUTS])
                    if all(key in arrays for key in VELOCITY_OUTPUTS) else None)
        lengths = {key: len(arrays[key]) for key in ("x", "y", "psi")} | {"theta": len(theta)}
        if velocity is not None:
            lengths["vx, vy, r"] = len(velocity)
        wrong = {key: length for key, length in lengths.items() if length != len(time)}
        if wrong:
            raise ValueError(f"{len(time)} time samples but {wrong} values")
        return cls(time, *(np.asarray(arrays[key], dtype=float) for key in ("x", "y", "psi")), theta,
                   as_geometry(body), name, velocity)

    def since(self, row: int) -> Swim:
        """The swim from ``row`` on."""
        velocity = None if self.velocity is None else self.velocity[row:]
        return Swim(self.time[row:], self.x[row:], self.y[row:], self.psi[row:], self.theta[row:],
                    self.geometry, self.name, velocity)

    def mirrored(self) -> Swim:
        """The same swim reflected in the x axis: y, psi and the joint angles negated."""
        velocity = None if self.velocity is None else self.velocity * [1.0, -1.0, -1.0]
        return Swim(self.time, self.x, -self.y, -self.psi, -self.theta, self.geometry, self.name, velocity)


def frame_rows(time: np.ndarray, fps: float = FPS, start: float | None = None) -> np.ndarray:
    """Row shown in each frame: the last at or before ``start`` + k / fps (``start``: the first
    time, or an earlier one, the run's, for a recording of its end: the frames keep the run's
    times), for as many frames as the recording lasts from ``start`` (at least one), from the
    first at or after the first time."""
    time = np.asarray(time, dtype=float)
    start = time[0] if start is None else start
    count = max(1, int(np.floor((time[-1] - start) * fps + 1e-9)))
    first = min(count - 1, max(0, math.ceil((time[0] - start) * fps - 1e-9)))
    frame_times = start + np.arange(first, count) / fps
    return np.searchsorted(time, frame_times + 1e-9 * max(1.0, abs(time[-1])), side="right") - 1


def trailing_speed(time: np.ndarray, x: np.ndarray, y: np.ndarray, rows: np.ndarray,
                   window: float) -> np.ndarray:
    """Speed of the head at each of ``rows``: its displacement over the last ``window`` seconds
    (or since the start) per second [m/s]; 0 at the first row."""
    start = np.searchsorted(time, time[rows] - window - 1e-9)
    elapsed = time[rows] - time[start]
    distance = np.hypot(x[rows] - x[start], y[rows] - y[start])
    return np.divide(distance, elapsed, out=np.zeros_like(distance), where=elapsed > 0.0)


def trailing_lateral_swing(swim: Swim, rows: np.ndarray, period: float,
                           point_offset: float = 0.0, frame: str = "world") -> np.ndarray:
    """V_range in ``frame`` (:func:`fish.metrics.velocity_swing`: ``"world"`` perpendicular to the
    mean path, ``"head"`` across the head's axis) over the period that ends at each of ``rows``,
    NaN before a whole period was swum or while the head has not moved [m/s]."""
    if frame not in metrics.SWING_FRAMES:
        raise ValueError(f"unknown swing frame {frame!r}; known: {list(metrics.SWING_FRAMES)}")
    time = swim.time
    swings = np.full(len(rows), np.nan)
    for i, row in enumerate(rows):
        first = int(np.searchsorted(time, time[row] - period - 1e-9))
        if time[row] - time[first] < period - 1e-9:
            continue
        window = slice(first, row + 1)
        try:
            swings[i] = metrics.velocity_swing(
                time[window], swim.x[window], swim.y[window], swim.psi[window], *swim.velocity[window].T,
                period, time[first], frame, point_offset)
        except ValueError:  # the head did not move
            pass
    return swings


def _trailing_mean(time: np.ndarray, values: np.ndarray, window: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean of each column of ``values`` (n, k) over the last ``window`` seconds at each row (since
    the start, early on), and the row where each window starts."""
    sums = np.concatenate([np.zeros((1, values.shape[1])), np.cumsum(values, axis=0)])
    first = np.searchsorted(time, time - window - 1e-9)
    last = np.arange(1, len(time) + 1)
    return (sums[last] - sums[first]) / (last - first)[:, None], first


def camera_centres(swim: Swim, window: float) -> np.ndarray:
    """(n, 2): where the camera looks at each row, from that row and the ``window`` seconds before
    it only (so two swims from the same start begin in the same picture).

    The head's mean position over the window lags the fish by half the window; adding half the
    window's displacement puts it back on the head's average track (exactly so for steady swimming
    and a window of whole gait periods), with the sway and yaw left to show. The camera looks at the
    middle of the body, had it lain straight along the window's mean heading.
    """
    mean, first = _trailing_mean(swim.time, np.column_stack([swim.x, swim.y, np.cos(swim.psi),
                                                             np.sin(swim.psi)]), window)
    head = np.column_stack([swim.x, swim.y])
    track = mean[:, :2] + (head - head[first]) / 2
    heading = mean[:, 2:] / np.hypot(mean[:, 2], mean[:, 3])[:, None]
    geometry = swim.geometry
    behind = geometry.body_length / 2 - (geometry.head_length - geometry.head_joint_offset)
    return track - behind * heading


@dataclass(frozen=True)
class Course:
    """A course to show in a corner of the view: the places marked on it and the path swum."""

    markers: np.ndarray
    """(k, 3): x, y and radius [m] of each marked place (waypoints), in order."""
    path: np.ndarray
    """(m, 3): time [s], x, y [m] of the head over the whole run, in time order (a decimated,
    bounded record: :class:`fish.streaming.DecimatedTrack`)."""


class CourseMap:
    """The course map in the view's lower right corner, :data:`MAP_SIZE` pixels square, north up:
    the legs from the path's start through the marked places (grid lines), each place's circle
    (:data:`WAYPOINT`), the path up to the frame's time and the head's position. It spans the
    whole course and the whole path, so it holds still while the fish swims."""

    def __init__(self, course: Course, view_size: tuple[int, int]) -> None:
        width, height = view_size
        self.box = (width - MAP_SIZE - MAP_MARGIN, height - MAP_SIZE - MAP_MARGIN,
                    width - MAP_MARGIN - 1, height - MAP_MARGIN - 1)
        markers, path = np.asarray(course.markers, dtype=float), np.asarray(course.path, dtype=float)
        radius = markers[:, 2:3]
        extent = np.concatenate([path[:, 1:], markers[:, :2] - radius, markers[:, :2] + radius])
        low, high = extent.min(axis=0), extent.max(axis=0)
        span = float(np.max(high - low))
        self._scale = (MAP_SIZE - 2 * MAP_MARGIN) / span if span > 0.0 else 1.0
        self._centre = (low + high) / 2
        pixels = self.pixels(path[:, 1:])
        moved = np.concatenate([[True], (np.diff(np.floor(pixels), axis=0) != 0.0).any(axis=1)])
        self._time = path[moved, 0]
        """The times of the path's points that enter another pixel: the others draw nothing new."""
        self._path = pixels[moved].ravel().tolist()
        self._legs = self.pixels(np.concatenate([path[:1, 1:], markers[:, :2]])).ravel().tolist()
        self._circles = [[*(centre - size), *(centre + size)] for centre, size in
                         zip(self.pixels(markers[:, :2]), np.maximum(2.0, markers[:, 2] * self._scale))]

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """World points (n, 2) [m] to (col, row) in the view's box."""
        left, top, right, bottom = self.box
        return np.column_stack([(left + right + 1) / 2 + (points[:, 0] - self._centre[0]) * self._scale,
                                (top + bottom + 1) / 2 - (points[:, 1] - self._centre[1]) * self._scale])

    def draw(self, draw: ImageDraw.ImageDraw, time: float, x: float, y: float, left: int, top: int) -> None:
        """The map at ``time`` [s], the head at ``x``, ``y`` [m], into the view drawn at (left, top)."""
        def shifted(values: list[float]) -> list[float]:
            return [value + (left if i % 2 == 0 else top) for i, value in enumerate(values)]

        draw.rectangle(shifted(list(self.box)), fill=CAPTION, outline=SEPARATOR)
        draw.line(shifted(self._legs), fill=GRID)
        for circle in self._circles:
            draw.ellipse(shifted(circle), outline=WAYPOINT)
        head = self.pixels(np.array([[x, y]]))[0].tolist()
        shown = int(np.searchsorted(self._time, time, side="right"))
        draw.line(shifted(self._path[:2 * shown] + head), fill=PATH)
        draw.ellipse(shifted([head[0] - 2, head[1] - 2, head[0] + 2, head[1] + 2]), fill=EDGE)


class SwimView:
    """One swimmer's scene: the body at the rows shown, its trail and the following camera, and
    the course map if given a course."""

    def __init__(self, swim: Swim, rows: np.ndarray, camera_window: float = 1.0,
                 size: tuple[int, int] = SCENE_SIZE, course: Course | None = None):
        self.swim = swim
        self.rows = rows
        self.size = size
        self.course_map = None if course is None else CourseMap(course, size)
        self.scale = size[0] / (VIEW_BODY_LENGTHS * swim.geometry.body_length)
        """[px/m]"""
        self.camera = camera_centres(swim, camera_window)[rows]
        self.outline: Outline = body_outline(swim.geometry, swim.x[rows], swim.y[rows], swim.psi[rows],
                                             swim.theta[rows])
        self._trail_start = np.searchsorted(swim.time, swim.time[rows] - TRAIL_SECONDS - 1e-9)
        polygons = self.outline.polygons()
        self._polygon_ends = np.cumsum([len(polygon[0]) for polygon in polygons])
        corners = self._pixels(np.concatenate(polygons, axis=1), self.camera[:, None])
        # Each edge drawn from left to right: PIL's lines depend on their direction, and a
        # mirrored body has the opposite winding.
        ends = np.concatenate([np.roll(corners[:, start:end], -1, axis=1) for start, end
                               in zip([0, *self._polygon_ends[:-1]], self._polygon_ends)], axis=1)
        swap = corners[..., :1] > ends[..., :1]
        self._corners = corners
        self._edges = np.where(swap, np.concatenate([ends, corners], axis=-1),
                               np.concatenate([corners, ends], axis=-1))

    def _pixels(self, points: np.ndarray, camera: np.ndarray) -> np.ndarray:
        """World points (..., 2) to (col, row) in the view's box: world y up, rows down, the
        camera at the centre. PIL fills pixel i over [i, i + 1), so row = height/2 - y flips to
        height - row: a mirrored swim flips the rows exactly."""
        width, height = self.size
        return np.stack([width / 2 + (points[..., 0] - camera[..., 0]) * self.scale,
                         height / 2 - (points[..., 1] - camera[..., 1]) * self.scale], axis=-1)

    def draw(self, draw: ImageDraw.ImageDraw, frame: int, left: int, top: int) -> None:
        """Frame ``frame`` into the box of :attr:`size` at (left, top)."""
        width, height = self.size
        draw.rectangle([left, top, left + width - 1, top + height - 1], fill=WATER)
        self._draw_grid(draw, frame, left, top)
        self._draw_trail(draw, frame, left, top)
        corners = (self._corners[frame] + [left, top]).tolist()
        edges = (self._edges[frame] + [left, top, left, top]).tolist()
        start = 0
        for end in self._polygon_ends:
            draw.polygon([value for corner in corners[start:end] for value in corner], fill=BODY)
            for edge in edges[start:end]:
                draw.line(edge, fill=EDGE)
            start = end
        if self.course_map is not None:
            row = self.rows[frame]
            self.course_map.draw(draw, self.swim.time[row], self.swim.x[row], self.swim.y[row], left, top)

    def _draw_grid(self, draw: ImageDraw.ImageDraw, frame: int, left: int, top: int) -> None:
        width, height = self.size
        half = np.array([width / 2, height / 2]) / self.scale
        low, high = self.camera[frame] - half, self.camera[frame] + half
        camera = self.camera[frame]
        for axis in (0, 1):
            values = np.arange(np.ceil(low[axis] / GRID_SPACING), np.floor(high[axis] / GRID_SPACING) + 1)
            points = np.tile(camera, (len(values), 1))
            points[:, axis] = values * GRID_SPACING
            # A 1-pixel line on a pixel boundary has no mirror image: put each on the pixel that
            # the mirrored line would take on the other side of the centre.
            centre = self.size[axis] / 2
            offset = self._pixels(points, camera)[:, axis] - centre
            for position in (centre - 0.5 + np.sign(offset) * np.floor(np.abs(offset) + 0.5)).tolist():
                draw.line([left + position, top, left + position, top + height] if axis == 0
                          else [left, top + position, left + width, top + position], fill=GRID)

    def _draw_trail(self, draw: ImageDraw.ImageDraw, frame: int, left: int, top: int) -> None:
        row, first = self.rows[frame], self._trail_start[frame]
        if row == first:
            return
        points = self._pixels(np.column_stack([self.swim.x[first:row + 1], self.swim.y[first:row + 1]]),
                              self.camera[frame]) + [left, top]
        age = self.swim.time[row] - self.swim.time[first:row + 1]
        shade = np.ceil(TRAIL_SHADES * (1.0 - age / TRAIL_SECONDS)).clip(1, TRAIL_SHADES).astype(int)
        bounds = np.flatnonzero(np.diff(shade)) + 1
        for start, end in zip([0, *bounds], [*bounds, len(points)]):
            piece = points[max(start - 1, 0):end]  # overlap one point: no gaps between shades
            if len(piece) > 1:
                draw.line(piece.ravel().tolist(), fill=TRAIL - 1 + int(shade[start]),
                          width=3)  # odd: PIL draws even widths off-centre


Caption = Callable[[int], Sequence[str]]
"""Frame index to the caption's lines."""


def iter_frames(views: Sequence[SwimView], captions: Sequence[Caption],
                caption_lines: int = 1) -> Iterator[Image.Image]:
    """Palette frames with the views side by side, each under its caption and clipped to its
    own box, drawn one at a time."""
    header = caption_lines * CAPTION_LINE_HEIGHT + 4
    width = sum(view.size[0] for view in views)
    height = header + max(view.size[1] for view in views)
    panels = [Image.new("P", view.size) for view in views]  # drawn apart: none spills into another
    for frame in range(len(views[0].rows)):
        image = Image.new("P", (width, height), CAPTION)
        image.putpalette(PALETTE)
        draw = ImageDraw.Draw(image)
        left = 0
        for view, caption, panel in zip(views, captions, panels):
            view.draw(ImageDraw.Draw(panel), frame, 0, 0)  # its first fill covers the whole panel
            image.paste(panel, (left, header))
            for line, text in enumerate(caption(frame)):
                _caption_text().write(image, left + 6, 2 + line * CAPTION_LINE_HEIGHT, text, TEXT)
            if left:
                draw.line([left, 0, left, height - 1], fill=SEPARATOR)
            left += view.size[0]
        yield image


def render_frames(views: Sequence[SwimView], captions: Sequence[Caption],
                  caption_lines: int = 1) -> list[Image.Image]:
    """:func:`iter_frames` as a list (for a few frames: a run's animation streams them)."""
    return list(iter_frames(views, captions, caption_lines))


def iter_swim_frames(swims: Swim | Sequence[Swim], fps: float = FPS, speed_window: float = 1.0,
                     swing_point_offset: float = 0.0, swing_frame: str = "world",
                     last_seconds: float | None = None, start: float | None = None,
                     course: Course | None = None) -> Iterator[Image.Image]:
    """The frames of one swim, or of several side by side at the same times (as many frames as
    the shortest lasts), drawn one at a time; ``last_seconds``: only the frames of that many
    seconds at the end (the frames keep their times; ``start``: the time of frame 0, see
    :func:`frame_rows`); ``course``: a course map in each view's corner (:class:`CourseMap`).
    Each caption gives the swim's name, the
    time, its speed over the last ``speed_window`` seconds (pass the gait period to average the
    wiggle out) and, for a swim with velocities, its V_range over that window in ``swing_frame``
    (``"world"``: "V_range"; ``"head"``: "head sway", as the head's IMU reads it) taken
    ``swing_point_offset`` metres ahead of the head's centre of mass (see
    :func:`fish.metrics.head_point_offset`).

    Only the rows the frames show and the :func:`history` before them are read, so the cost
    and the memory are those of the frames drawn, whatever the swim's length."""
    swims = [swims] if isinstance(swims, Swim) else list(swims)
    all_rows = [frame_rows(swim.time, fps, start) for swim in swims]
    count = min(len(rows) for rows in all_rows)
    shown = count if last_seconds is None else min(count, max(1, math.floor(last_seconds * fps + 1e-9)))
    views, captions = [], []
    for swim, rows in zip(swims, all_rows):
        rows = rows[count - shown:count]
        first = int(np.searchsorted(swim.time, swim.time[rows[0]] - history(speed_window)))
        swim, rows = swim.since(first), rows - first
        views.append(SwimView(swim, rows, camera_window=speed_window, course=course))
        captions.append(_caption(swim, rows, speed_window, swing_point_offset, swing_frame))
    del all_rows
    yield from iter_frames(views, captions, caption_lines=2)


def history(speed_window: float) -> float:
    """Seconds before a frame that its picture depends on: the trail, and the camera's, the
    speed's and V_range's window, with a second to spare [s]."""
    return TRAIL_SECONDS + speed_window + 1.0


def swim_frames(swims: Swim | Sequence[Swim], fps: float = FPS, speed_window: float = 1.0,
                swing_point_offset: float = 0.0, swing_frame: str = "world") -> list[Image.Image]:
    """:func:`iter_swim_frames` as a list (for short swims: ``cpg-rl evaluate``'s gaits)."""
    return list(iter_swim_frames(swims, fps, speed_window, swing_point_offset, swing_frame))


SWING_CAPTIONS = {"world": "V_range", "head": "head sway"}
"""How a caption names the swing of each frame."""


def _caption(swim: Swim, rows: np.ndarray, window: float, swing_point_offset: float,
             swing_frame: str) -> Caption:
    speed = trailing_speed(swim.time, swim.x, swim.y, rows, window)
    swing = (None if swim.velocity is None
             else trailing_lateral_swing(swim, rows, window, swing_point_offset, swing_frame))
    label = f"{swim.name}   " if swim.name else ""
    swing_name = SWING_CAPTIONS[swing_frame]

    def caption(frame: int) -> list[str]:
        second = f"speed {speed[frame]:.3f} m/s"
        if swing is not None:
            second += f"   {swing_name} " + ("-" if np.isnan(swing[frame]) else f"{swing[frame]:.3f} m/s")
        return [f"{label}t = {swim.time[rows[frame]]:5.2f} s", second]

    return caption


class GifWriter:
    """An endlessly looping GIF at ``fps``, written a frame at a time (its durations are whole
    centiseconds: 25 fps is 40 ms). It holds one frame, the last given: a frame equal to it
    lengthens it instead (as PIL's ``save_all`` merges repeats), and each other frame is stored as
    the box where it differs from the one before. Every write is of whole frames, and
    :meth:`close` ends the file: the GIF is valid up to the last frame given, however the
    writing stops (an interrupt included)."""

    def __init__(self, path: Path, fps: float = FPS) -> None:
        self.path = path
        self.frame_ms = round(1000 / fps)
        self.frames = 0
        """Frames written or held (repeats merged)."""
        self._file = open(path, "wb")  # noqa: SIM115 (closed by close)
        self._held: tuple[Image.Image, np.ndarray, tuple[int, int, int, int] | None] | None = None
        self._held_ms = 0
        self._previous: np.ndarray | None = None

    def __enter__(self) -> GifWriter:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def add(self, frame: Image.Image) -> None:
        """Append ``frame`` (a palette image of :data:`PALETTE`, the first one's size)."""
        pixels = np.asarray(frame)
        if self._held is not None and np.array_equal(pixels, self._held[1]):
            self._held_ms += self.frame_ms
            return
        self._write_held()
        box = None if self._previous is None else _changed_box(self._previous, pixels)
        self._held, self._held_ms = (frame, pixels, box), self.frame_ms
        self.frames += 1

    def _write_held(self) -> None:
        if self._held is None:
            return
        frame, pixels, box = self._held
        parts = []
        if box is None:  # the first frame: the file's header, then the whole picture
            parts += GifImagePlugin.getheader(frame, info={"loop": 0, "duration": self._held_ms})[0]
            parts += GifImagePlugin.getdata(frame, duration=self._held_ms, loop=0)
        else:
            parts += GifImagePlugin.getdata(frame.crop(box), offset=box[:2], duration=self._held_ms)
        self._file.write(b"".join(parts))
        self._previous, self._held = pixels, None

    def close(self) -> None:
        """Write the frame held and the trailer, and close the file; once."""
        if self._file.closed:
            return
        try:
            self._write_held()
            self._file.write(b";")
        finally:
            self._file.close()


def _changed_box(before: np.ndarray, after: np.ndarray) -> tuple[int, int, int, int]:
    """(left, top, right, bottom) of the pixels that differ (one pixel if none do)."""
    changed = before != after
    rows, columns = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
    if len(rows) == 0:
        return 0, 0, 1, 1
    return int(columns[0]), int(rows[0]), int(columns[-1]) + 1, int(rows[-1]) + 1


def write_gif(path: Path, frames: Iterable[Image.Image], fps: float = FPS) -> Path:
    """The ``frames`` as an endlessly looping GIF at ``fps`` (:class:`GifWriter`: streamed)."""
    with GifWriter(path, fps) as gif:
        for frame in frames:
            gif.add(frame)
    return path


def video_encoder() -> str | None:
    """An ffmpeg executable: on PATH, else imageio-ffmpeg's if that package is installed."""
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def write_mp4(path: Path, gif: Path, fps: float = FPS) -> Path | None:
    """The GIF ``gif`` as an H.264 MP4 at ``fps`` through ffmpeg (:func:`video_encoder`; it reads
    the finished GIF faster than a pipe of frames from this process: 4.3-5.0 s against 7-10 s
    for a 20 s run on the busy 2-core machine); None, logged, when there is no encoder. ffmpeg
    runs in a process group of its own (a Ctrl-C reaches this process only); on an interrupt
    it is stopped and the MP4 removed (an MP4 is readable only once finished)."""
    encoder = video_encoder()
    if encoder is None:
        logger.info("no ffmpeg on PATH nor imageio-ffmpeg installed: %s not written", path)
        return None
    command = [encoder, "-y", "-loglevel", "error", "-i", str(gif), "-c:v", "libx264", "-preset", "superfast",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p", "-r", str(fps),
               "-movflags", "+faststart", str(path)]
    try:
        result = subprocess.run(command, capture_output=True, text=True, process_group=0)
    except BaseException:  # run() has killed ffmpeg
        path.unlink(missing_ok=True)
        raise
    if result.returncode != 0:
        raise RuntimeError(f"{encoder} failed writing {path}: {result.stderr.strip()}")
    return path


def write_animation(stem: Path, frames: Iterable[Image.Image], fps: float = FPS,
                    mp4: bool = True) -> list[Path]:
    """``stem``.gif from ``frames`` as they come (:class:`GifWriter`: none is held), then
    ``stem``.mp4 from it where an encoder is found (:func:`write_mp4`). On an interrupt the GIF
    is closed whole, with the frames given so far, and no MP4 is left. Returns the paths written."""
    gif = write_gif(stem.with_suffix(".gif"), frames, fps)
    video = write_mp4(stem.with_suffix(".mp4"), gif, fps) if mp4 else None
    return [gif, video] if video else [gif]


def write_swim_animation(folder: Path, time: np.ndarray, arrays: Mapping[str, np.ndarray],
                         body: BodyGeometry | FishParameters, *, speed_window: float = 1.0,
                         mp4: bool = True, name: str = "swim",
                         last_seconds: float | None = None, start: float | None = None,
                         course: Course | None = None) -> list[Path]:
    """``folder``/swim.gif (and swim.mp4) of a recorded run, its last ``last_seconds`` (None:
    all of it) in real time: ``arrays`` holds the fish's :data:`RECORDED_OUTPUTS` sampled at
    ``time`` (the end of a run that started at ``start``, if given); ``body`` is its geometry
    or parameters; ``course``, if given, is drawn in a corner (:class:`CourseMap`)."""
    frames = iter_swim_frames(Swim.from_arrays(time, arrays, body), speed_window=speed_window,
                              last_seconds=last_seconds, start=start, course=course)
    return write_animation(Path(folder) / name, frames, mp4=mp4)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m nacpg_cosim.fish.animation OUT``: swim a sinusoidal gait with the pure model and animate it."""
    import argparse

    from .simulation import simulate, sinusoidal_gait

    parser = argparse.ArgumentParser(prog="python -m nacpg_cosim.fish.animation", description=main.__doc__)
    parser.add_argument("out", type=Path, help="folder for swim.gif (and swim.mp4)")
    parser.add_argument("--amplitudes", type=float, nargs=4, default=(10, 15, 20, 25), metavar="DEG")
    parser.add_argument("--phase-lags", type=float, nargs=3, default=(30, 15, 15), metavar="DEG")
    parser.add_argument("--frequency", type=float, default=1.0, metavar="HZ")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--frame", type=float, metavar="SECONDS", help="also write swim-frame.png at this time")
    parser.add_argument("--no-mp4", action="store_true")
    args = parser.parse_args(argv)
    if not (args.frequency > 0 and args.seconds > 0):
        parser.error(f"--frequency {args.frequency} and --seconds {args.seconds} must be > 0")
    params = FishParameters()
    gait = sinusoidal_gait([math.radians(a) for a in args.amplitudes],
                           [math.radians(a) for a in args.phase_lags], args.frequency)
    trajectory = simulate(gait, args.seconds, params)
    arrays = {name: trajectory[name] for name in RECORDED_OUTPUTS + VELOCITY_OUTPUTS}
    swim = Swim.from_arrays(trajectory.time, arrays, params)
    frames = swim_frames(swim, speed_window=1.0 / args.frequency)
    args.out.mkdir(parents=True, exist_ok=True)
    written = write_animation(args.out / "swim", frames, mp4=not args.no_mp4)
    if args.frame is not None:
        index = min(len(frames) - 1, max(0, round(args.frame * FPS)))
        written.append(args.out / "swim-frame.png")
        frames[index].save(written[-1], optimize=True)
    print("\n".join(str(path) for path in written))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
