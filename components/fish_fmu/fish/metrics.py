"""Swimming metrics of a recorded trajectory: arrays in, floats out, SI units.

Every metric that averages or takes a peak-to-peak value does so over a whole number of gait
periods, starting at the first sample at or after ``settle`` seconds (to skip the start-up
transient) and ending at the last sample that completes a period. The *mean path* is the
straight line through the head's centre of mass at the window's two ends: the direction of
travel with the in-period wiggle averaged out. Time samples must be increasing; positions,
velocities and angles are those of the head (the FMU's x, y, psi, vx, vy, r).

The turning metrics read the heading unwrapped (the FMU's psi is an integrated state, never
wrapped; a wrapped one is unwrapped first). Over whole periods the gait's own yaw cancels, so the
heading's change is the angle the mean path turned. The head's path is fitted with a circle by
Pratt's algebraic least squares (:func:`fit_circle`), which a straight line fits too, with a zero
curvature: the curvature is the figure that is finite everywhere, its inverse the turning radius
(infinite for a straight line).
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY = 9.81
"""Standard gravity for the cost of transport [m/s2]."""


def whole_periods(time: np.ndarray, period: float, settle: float = 0.0) -> slice:
    """Index slice of the longest whole number of periods starting at ``settle``.

    Raises ValueError if less than one period was recorded after ``settle``.
    """
    time = np.asarray(time, dtype=float)
    if not period > 0.0:
        raise ValueError(f"period = {period!r} must be > 0")
    start = int(np.searchsorted(time, settle - 1e-9 * max(1.0, abs(settle))))
    if start >= len(time):
        raise ValueError(f"no samples after settle = {settle!r} s")
    periods = math.floor((time[-1] - time[start]) / period + 1e-9)
    if periods < 1:
        raise ValueError(f"less than one period of {period!r} s recorded after {settle!r} s")
    end_time = time[start] + periods * period
    end = int(np.searchsorted(time, end_time - 1e-9 * max(1.0, end_time)))
    return slice(start, end + 1)


def mean_path_direction(time: np.ndarray, x: np.ndarray, y: np.ndarray, period: float,
                        settle: float = 0.0) -> np.ndarray:
    """Unit vector from the window's first to its last head position."""
    window = whole_periods(time, period, settle)
    displacement = np.array([x[window][-1] - x[window][0], y[window][-1] - y[window][0]])
    length = float(np.hypot(*displacement))
    if length == 0.0:
        raise ValueError("the head did not move over the window: no mean path")
    return displacement / length


def mean_speed(time: np.ndarray, x: np.ndarray, y: np.ndarray, period: float,
               settle: float = 0.0) -> float:
    """Distance travelled along the mean path per second over whole periods [m/s]."""
    window = whole_periods(time, period, settle)
    t, xs, ys = np.asarray(time)[window], np.asarray(x)[window], np.asarray(y)[window]
    return float(np.hypot(xs[-1] - xs[0], ys[-1] - ys[0]) / (t[-1] - t[0]))


def head_point_offset(name: str, head_length: float, head_joint_offset: float) -> float:
    """Distance ahead of the head's centre of mass of a named point on its axis [m].

    ``"centre_of_mass"`` is 0, ``"joint_1"`` the tail joint behind it, ``"nose"`` the tip.
    """
    offsets = {"centre_of_mass": 0.0, "joint_1": -head_joint_offset,
               "nose": head_length - head_joint_offset}
    if name not in offsets:
        raise ValueError(f"unknown head point {name!r}; known: {sorted(offsets)}")
    return offsets[name]


def head_point_velocity(vx: np.ndarray, vy: np.ndarray, psi: np.ndarray, r: np.ndarray,
                        offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """World velocity of the head point ``offset`` metres ahead of the centre of mass [m/s]."""
    vx, vy, psi, r = map(np.asarray, (vx, vy, psi, r))
    return vx - r * offset * np.sin(psi), vy + r * offset * np.cos(psi)


def lateral_velocity_swing(time: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray,
                           vx: np.ndarray, vy: np.ndarray, r: np.ndarray, period: float,
                           settle: float = 0.0, point_offset: float = 0.0) -> float:
    """Peak-to-peak head velocity perpendicular to the mean path [m/s]: the paper's V_range
    read in the world frame (:func:`velocity_swing` chooses the frame).

    Measured at the head point ``point_offset`` metres ahead of the centre of mass (see
    :func:`head_point_offset`); the figure depends strongly on that choice.
    """
    window = whole_periods(time, period, settle)
    normal = mean_path_direction(time, x, y, period, settle) @ np.array([[0.0, 1.0], [-1.0, 0.0]])
    px, py = head_point_velocity(vx, vy, psi, r, point_offset)
    return float(np.ptp(px[window] * normal[0] + py[window] * normal[1]))


SWING_FRAMES = ("head", "world")
"""Where the lateral (sway) velocity of a swing is taken: across the head's own axis, as an
IMU fixed to the head measures it, or perpendicular to the mean path, as a camera above the
tank sees it."""


def head_frame_sway_velocity(psi: np.ndarray, vx: np.ndarray, vy: np.ndarray, r: np.ndarray,
                             offset: float = 0.0) -> np.ndarray:
    """Velocity across the head's axis (to its left) of the head point ``offset`` metres ahead
    of the centre of mass [m/s]: n . v_C + r offset, with n the head's left normal.

    This is the sway an IMU fixed to the head reads (the FMU's ``v`` output at the centre of
    mass): a yaw about the point itself moves it along the axis only and reads zero.
    """
    psi, vx, vy, r = map(np.asarray, (psi, vx, vy, r))
    return -np.sin(psi) * vx + np.cos(psi) * vy + r * offset


def velocity_swing(time: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray,
                   vx: np.ndarray, vy: np.ndarray, r: np.ndarray, period: float,
                   settle: float = 0.0, frame: str = "world", point_offset: float = 0.0) -> float:
    """Peak-to-peak lateral velocity of a head point over whole periods [m/s]: V_range in
    ``frame`` (one of :data:`SWING_FRAMES`) at ``point_offset`` metres ahead of the centre of
    mass. ``"world"`` is :func:`lateral_velocity_swing`; ``"head"`` the peak-to-peak of
    :func:`head_frame_sway_velocity`.
    """
    if frame == "world":
        return lateral_velocity_swing(time, x, y, psi, vx, vy, r, period, settle, point_offset)
    if frame != "head":
        raise ValueError(f"unknown swing frame {frame!r}; known: {list(SWING_FRAMES)}")
    window = whole_periods(time, period, settle)
    sway = head_frame_sway_velocity(psi, vx, vy, r, point_offset)
    return float(np.ptp(sway[window]))


def yaw_peak_to_peak(time: np.ndarray, psi: np.ndarray, period: float, settle: float = 0.0) -> float:
    """Peak-to-peak heading over whole periods [rad]."""
    return float(np.ptp(np.asarray(psi)[whole_periods(time, period, settle)]))


def lateral_excursion(time: np.ndarray, x: np.ndarray, y: np.ndarray, point_x: np.ndarray,
                      point_y: np.ndarray, period: float, settle: float = 0.0) -> float:
    """Peak-to-peak sideways displacement of a point (e.g. the tail tip) from the mean path [m]."""
    window = whole_periods(time, period, settle)
    normal = mean_path_direction(time, x, y, period, settle) @ np.array([[0.0, 1.0], [-1.0, 0.0]])
    return float(np.ptp(np.asarray(point_x)[window] * normal[0] + np.asarray(point_y)[window] * normal[1]))


def strouhal_number(frequency: float, tail_excursion: float, speed: float) -> float:
    """St = f A / U with A the peak-to-peak tail-tip excursion [1]; efficient swimmers sit near 0.2-0.4."""
    if not speed > 0.0:
        raise ValueError(f"speed = {speed!r} must be > 0 for a Strouhal number")
    return frequency * tail_excursion / speed


def body_lengths_per_second(speed: float, body_length: float) -> float:
    """Speed in body lengths per second [1/s]."""
    return speed / body_length


def cost_of_transport(time: np.ndarray, x: np.ndarray, y: np.ndarray, shaft_energy: np.ndarray,
                      mass: float, period: float, settle: float = 0.0) -> float:
    """Shaft work over whole periods divided by mass x gravity x distance along the mean path [1].

    ``shaft_energy`` is the cumulative shaft work [J] (the swimmer's ``shaft_energy`` output),
    not sampled power: power jumps inside every communication step when a new command arrives,
    and samples at the communication points miss that. Net work: phases where the water drives
    the joints count against the others.
    """
    window = whole_periods(time, period, settle)
    work = np.asarray(shaft_energy)[window]
    t = np.asarray(time)[window]
    distance = mean_speed(time, x, y, period, settle) * (t[-1] - t[0])
    if not distance > 0.0:
        raise ValueError("no distance travelled: cost of transport undefined")
    return float((work[-1] - work[0]) / (mass * GRAVITY * distance))


def turned_angle(time: np.ndarray, psi: np.ndarray, period: float, settle: float = 0.0) -> float:
    """The heading's change over whole periods, unwrapped [rad]: positive turning left."""
    heading = np.unwrap(np.asarray(psi, dtype=float)[whole_periods(time, period, settle)])
    return float(heading[-1] - heading[0])


def mean_yaw_rate(time: np.ndarray, psi: np.ndarray, period: float, settle: float = 0.0) -> float:
    """The heading's mean rate of change over whole periods [rad/s]: positive turning left."""
    t = np.asarray(time)[whole_periods(time, period, settle)]
    return turned_angle(time, psi, period, settle) / float(t[-1] - t[0])


def circle_moments(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The 4 x 4 sums Z^T Z over the points, Z's rows being (x^2 + y^2, x, y, 1): all that
    :func:`fit_circle` reads, and the sum of the parts' for a path split in parts."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    rows = np.column_stack([x * x + y * y, x, y, np.ones_like(x)])
    return rows.T @ rows


PRATT_CONSTRAINT = np.array([[0.0, 0.0, 0.0, -2.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [-2.0, 0.0, 0.0, 0.0]])
"""N in a^T N a = B^2 + C^2 - 4 A D = 1, Pratt's normalization of the circle a = (A, B, C, D)."""


def fit_circle(moments: np.ndarray) -> np.ndarray:
    """Pratt's fit of the circle A (x^2 + y^2) + B x + C y + D = 0 to the points of
    :func:`circle_moments`: the a = (A, B, C, D) with B^2 + C^2 - 4 A D = 1 that minimizes the
    algebraic residual a^T M a, the eigenvector of M a = eta N a with a^T N a > 0 of least residual.

    Its radius is 1 / (2 abs(A)) and its centre -(B, C) / (2 A); a straight line is A = 0.
    Raises ValueError for fewer than three distinct points.
    """
    _, vectors = np.linalg.eig(np.linalg.solve(PRATT_CONSTRAINT, moments))
    best, least = None, math.inf
    for vector in np.real(vectors).T:
        norm = vector @ PRATT_CONSTRAINT @ vector
        if norm > 0.0:
            vector = vector / math.sqrt(norm)
            residual = vector @ moments @ vector
            if residual < least:
                best, least = vector, residual
    if best is None or moments[3, 3] < 3:
        raise ValueError("fewer than three points: no circle fit")
    return best


def signed_curvature(moments: np.ndarray, turned: float) -> float:
    """The curvature of the circle fitted to :func:`circle_moments` [1/m], with the sign of the
    angle ``turned`` (positive turning left); 0 for a straight path."""
    return math.copysign(2.0 * abs(float(fit_circle(moments)[0])), turned)


def path_curvature(time: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray, period: float,
                   settle: float = 0.0) -> float:
    """The signed curvature of the head's path over whole periods [1/m]: the inverse of the
    turning radius, positive turning left, 0 on a straight line. The points are taken relative
    to the first (the fit's sums stay well conditioned however far the fish swam)."""
    window = whole_periods(time, period, settle)
    xs, ys = np.asarray(x, dtype=float)[window], np.asarray(y, dtype=float)[window]
    return signed_curvature(circle_moments(xs - xs[0], ys - ys[0]), turned_angle(time, psi, period, settle))


def turning_radius(curvature: float) -> float:
    """1 / abs(curvature) [m]: infinite on a straight line."""
    return math.inf if curvature == 0.0 else 1.0 / abs(curvature)


def arc_length(chord: float, turned: float, curvature: float) -> float:
    """The length of a circular arc [m] from its chord [m], the angle it turns [rad] and its
    curvature [1/m]: the chord lengthened by (turned / 2) / sin(turned / 2) for half a turn or
    less (a straight line's chord unchanged, whatever the curvature fitted), abs(turned) /
    abs(curvature) beyond, where the chord no longer tells the length (none after a whole turn)."""
    half = abs(turned) / 2
    if half == 0.0:
        return chord
    if half <= math.pi / 2:
        return chord * half / math.sin(half)
    return abs(turned) / abs(curvature)


def path_speed(time: np.ndarray, x: np.ndarray, y: np.ndarray, psi: np.ndarray, period: float,
               settle: float = 0.0) -> float:
    """The speed along the head's path over whole periods [m/s]: its :func:`arc_length` per
    second (:func:`mean_speed` on a straight swim, more than it when the fish turns)."""
    t = np.asarray(time)[whole_periods(time, period, settle)]
    elapsed = float(t[-1] - t[0])
    chord = mean_speed(time, x, y, period, settle) * elapsed
    return arc_length(chord, turned_angle(time, psi, period, settle),
                      path_curvature(time, x, y, psi, period, settle)) / elapsed
