"""`cpg-rl evaluate` writes gaits.gif: the initial and the optimized gait swimming side by side
from rest, at real time, on a short training run."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from rl_fixtures import TINY_ENV, env_args

from nacpg_cosim.fish import animation as fish_animation
from nacpg_cosim.rl import cli
from nacpg_cosim.rl.config import TrainConfig
from nacpg_cosim.rl.evaluate import EVALUATION_PERIODS, EVALUATION_WARMUP, evaluate_gaits
from nacpg_cosim.rl.swim import PAPER_INITIAL_GAIT

swim_frames = fish_animation.swim_frames

pytestmark = pytest.mark.integration


def test_evaluate_writes_the_gaits_side_by_side(fmu_dir, tmp_path):
    from nacpg_cosim.fish.animation import FPS, SCENE_SIZE

    run = tmp_path / "run"
    assert cli.main(["train", "--episodes", "2", "--out", str(run), *env_args(fmu_dir)]) == 0
    assert cli.main(["evaluate", str(run)]) == 0
    seconds = EVALUATION_WARMUP + EVALUATION_PERIODS * 1.0  # the scenario's CPG runs at 1 Hz
    with Image.open(run / "gaits.gif") as gif:
        assert gif.n_frames == round(seconds * FPS)
        assert gif.size == (2 * SCENE_SIZE[0], SCENE_SIZE[1] + 36)
        assert gif.info["duration"] == 1000 / FPS
        first = np.asarray(gif.convert("P"))[-SCENE_SIZE[1]:]
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"))[-SCENE_SIZE[1]:]
    left, right = first[:, :SCENE_SIZE[0]], first[:, SCENE_SIZE[0]:]
    # Both start from rest, straight, in the same place: the same picture (bar the separator).
    assert np.count_nonzero(left[:, 1:] != right[:, 1:]) == 0
    assert last.std() > 0


@pytest.mark.parametrize("env_id, frame", [("nacpg/FishSwim-v1", "head"), ("nacpg/FishSwim-v0", "world")])
def test_the_captions_read_the_swing_of_the_runs_reward(env_id, frame, fmu_dir, tmp_path, monkeypatch):
    """v1 rewards head-frame sway, v0 world-frame swing: gaits.gif says the one its run used."""
    drawn = []

    def recording(swims, **options):
        drawn.append(options)
        return swim_frames(swims[:1], **options)[:2]

    monkeypatch.setattr(fish_animation, "swim_frames", recording)
    config = TrainConfig(env_id=env_id, env_kwargs={**TINY_ENV, "fmu_dir": str(fmu_dir)})
    evaluate_gaits({"initial": np.array(PAPER_INITIAL_GAIT)}, config, animation=tmp_path / "gaits.gif")
    assert drawn == [{"speed_window": 1.0, "swing_point_offset": 0.0, "swing_frame": frame}]
    assert (tmp_path / "gaits.gif").stat().st_size > 0


def _swim(speed: tuple[float, float]) -> fish_animation.Swim:
    """A straight body gliding at ``speed`` (x, y) [m/s] for 2 s: its trail a straight line."""
    from nacpg_cosim.fish.parameters import FishParameters

    time = np.arange(0.0, 2.0, 0.04)
    return fish_animation.Swim.from_arrays(time, {
        "x": speed[0] * time, "y": speed[1] * time, "psi": np.zeros_like(time),
        "theta": np.zeros((len(time), 4))}, FishParameters())


@pytest.mark.parametrize("speed", [(3.0, 0.0), (-3.0, 0.0), (0.0, 3.0), (2.0, -2.0)])
def test_each_panel_draws_only_inside_its_own_box(speed):
    """A fast swim's trail runs far out of its panel: beside a still one, each panel is the
    picture it is alone (the second's first column is the separator)."""
    from nacpg_cosim.fish.animation import SCENE_SIZE, SwimView, render_frames

    def frame(*swims):
        views = [SwimView(swim, np.array([len(swim.time) - 1]), camera_window=0.2) for swim in swims]
        return np.asarray(render_frames(views, [lambda _: []] * len(views))[0])

    still, fast = _swim((0.0, 0.0)), _swim(speed)
    width = SCENE_SIZE[0]
    for pair, alone in (((still, fast), (frame(still), frame(fast))),
                        ((fast, still), (frame(fast), frame(still)))):
        both = frame(*pair)
        np.testing.assert_array_equal(both[:, :width], alone[0])
        np.testing.assert_array_equal(both[:, width + 1:], alone[1][:, 1:])
