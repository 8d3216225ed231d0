"""The env's rgb_array frame: the fish's body at the end of the step, drawn as its animations draw it."""

from __future__ import annotations

import importlib
from collections.abc import Callable

import numpy as np

from nacpg_cosim.rl.swim import FishSwim, GaitMeasurement

LINKS = 4


def fish_animation():
    """The fish package's animation module, imported only once the FMUs are loaded (see
    :func:`nacpg_cosim.rl.swim.fish_metrics`)."""
    return importlib.import_module("fish.animation")


def body_geometry(fish_value: Callable[[str], float]):
    """The fish's ``fish.outline.BodyGeometry`` from its FMU's parameters (``fish_value(name)``)."""
    return importlib.import_module("fish.outline").BodyGeometry.from_scalars(fish_value)


def render_pose(swim: FishSwim, parameters: np.ndarray, measurement: GaitMeasurement) -> np.ndarray:
    """An (H, W, 3) uint8 frame: the body from above (the FMU's own lengths and widths) at the
    swim's current state, the head's trail, and a caption with the time, the gait and its last
    measurement; the camera frames the last gait period as in ``fish.animation``."""
    animation = fish_animation()
    geometry = body_geometry(swim.value)
    recorded = swim.recorded()
    time = recorded.pop("time")
    record = animation.Swim.from_arrays(time, recorded, geometry)
    view = animation.SwimView(record, np.array([len(time) - 1]), camera_window=swim.period)
    degrees = np.round(np.degrees(parameters)).astype(int).tolist()
    caption = [f"t = {swim.time:.2f} s   V = {measurement.speed:.3f} m/s   "
               f"V_range = {measurement.lateral_swing:.3f} m/s",
               f"A = {degrees[:LINKS]} deg   dphi = {degrees[LINKS:]} deg"]
    frame = animation.render_frames([view], [lambda _: caption], caption_lines=2)[0]
    return np.asarray(frame.convert("RGB"))
