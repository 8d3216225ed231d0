"""The env's rgb_array frame: the fish seen from above, and its joint angles against the amplitudes."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from nacpg_cosim.rl.swim import FishSwim, GaitMeasurement

LINKS = 4


def body_outline(swim: FishSwim) -> np.ndarray:
    """Points nose, joint 1, ..., joint 4, fin tip of the fish's current pose, world frame [m]."""
    x, y, psi = swim.value("x"), swim.value("y"), swim.value("psi")
    head_length, joint_offset = swim.value("head.length"), swim.value("head.joint_offset")
    fin_chord = swim.value("fin.area") / swim.value("fin.span")
    forward = np.array([math.cos(psi), math.sin(psi)])
    points = [np.array([x, y]) + (head_length - joint_offset) * forward,
              np.array([x, y]) - joint_offset * forward]
    angle = psi
    lengths = [swim.value(f"link_{k}.length") for k in range(1, LINKS + 1)]
    lengths[-1] += fin_chord
    for k, length in enumerate(lengths, start=1):
        angle += swim.value(f"theta_{k}")
        points.append(points[-1] - length * np.array([math.cos(angle), math.sin(angle)]))
    return np.array(points)


def render_pose(swim: FishSwim, parameters: np.ndarray, measurement: GaitMeasurement,
                size: tuple[float, float] = (6.4, 3.2), dpi: int = 100) -> np.ndarray:
    """An (H, W, 3) uint8 frame: the body over the head's path, and theta_k against +/- A_k."""
    figure = Figure(figsize=size, dpi=dpi)
    canvas = FigureCanvasAgg(figure)
    top, joints = figure.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    path = swim.recorded()
    outline = body_outline(swim)
    top.plot(path["x"], path["y"], color="0.7", lw=1)
    top.plot(outline[:, 0], outline[:, 1], "-o", color="tab:blue", lw=3, ms=3)
    centre = outline[1]
    top.set_xlim(centre[0] - 0.6, centre[0] + 0.6)
    top.set_ylim(centre[1] - 0.3, centre[1] + 0.3)
    top.set_aspect("equal")
    top.set_title(f"t = {swim.time:.1f} s  V = {measurement.speed:.3f} m/s  "
                  f"V_range = {measurement.lateral_swing:.3f} m/s", fontsize=8)
    top.set_xlabel("x [m]", fontsize=8)
    names = [f"θ{k}" for k in range(1, LINKS + 1)]
    angles = [math.degrees(swim.value(f"theta_{k}")) for k in range(1, LINKS + 1)]
    amplitudes = np.degrees(parameters[:LINKS])
    joints.bar(names, angles, color="tab:orange")
    joints.errorbar(names, np.zeros(LINKS), yerr=amplitudes, fmt="none", ecolor="k", capsize=4)
    joints.set_ylim(-65, 65)
    joints.set_ylabel("joint angle [deg]", fontsize=8)
    figure.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
