"""`cpg-rl evaluate` writes gaits.gif: the initial and the optimised gait swimming side by side
from rest, at real time, on a short training run."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from rl_fixtures import env_args

from nacpg_cosim.rl import cli
from nacpg_cosim.rl.evaluate import EVALUATION_PERIODS, EVALUATION_WARMUP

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
