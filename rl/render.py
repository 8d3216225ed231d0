"""The env's rgb_array frame: the fish's body at the end of the step, drawn as its animations draw it."""

from __future__ import annotations

import numpy as np

from nacpg_cosim.fish import animation
from nacpg_cosim.fish.outline import BodyGeometry
from nacpg_cosim.rl.swim import FishSwim, GaitMeasurement

LINKS = 4


def render_pose(swim: FishSwim, parameters: np.ndarray, measurement: GaitMeasurement,
                swing_frame: str) -> np.ndarray:
    """An (H, W, 3) uint8 frame: the body from above (the FMU's own lengths and widths) at the
    swim's current state, the head's trail, and a caption with the time, the gait and its last
    measurement; the camera frames the last gait period as in ``fish.animation``."""
    geometry = BodyGeometry.from_scalars(swim.value)
    recorded = swim.recorded()
    time = recorded.pop("time")
    record = animation.Swim.from_arrays(time, recorded, geometry)
    view = animation.SwimView(record, np.array([len(time) - 1]), camera_window=swim.period)
    degrees = np.round(np.degrees(parameters)).astype(int).tolist()
    caption = [f"t = {swim.time:.2f} s   V = {measurement.speed:.3f} m/s   "
               f"{animation.SWING_CAPTIONS[swing_frame]} = {measurement.lateral_swing:.3f} m/s",
               f"A = {degrees[:LINKS]} deg   dphi = {degrees[LINKS:]} deg"]
    frame = animation.render_frames([view], [lambda _: caption], caption_lines=2)[0]
    return np.asarray(frame.convert("RGB"))
