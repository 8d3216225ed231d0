"""The time plots' axis when a curve diverges (fig2d-hopf's joint angles reach 1e227 deg)."""

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from nacpg_cosim.orchestration.plots import DIVERGED, SHOWN, divergence

TIME = np.round(np.arange(0, 1001) * 0.01, 2)


def sines(amplitudes: list[float], step_at: float, step: float) -> dict[str, np.ndarray]:
    return {f"c.theta_{k}": amplitude * np.sin(2 * np.pi * TIME + k) * np.where(TIME < step_at, 1.0, step)
            for k, amplitude in enumerate(amplitudes)}


def test_fig2d_hopfs_axis_holds_the_first_three_seconds_and_marks_where_it_diverges():
    """The run of scenarios/fig2d-hopf.yaml: 3 s within 22 deg, then 150 deg asked at 3 Hz, and the
    state grows each step until the FMU refuses it at 3.11 s."""
    time = TIME[:312]
    before = 22.0 * np.sin(2 * np.pi * time[:301])
    after = np.array([1.59, 15.6, 40.4, 101.4, -84.9, 243.1, -16908.7, 6.1e9, -2.9e26, 3.0e76, -3.5e226])
    steady = {"cpg.theta_2": 21.0 * np.cos(2 * np.pi * time)}
    shown = divergence(time, {"cpg.theta_1": np.concatenate([before, after]), **steady})
    assert shown.leaves == {"cpg.theta_1": 3.07}  # the first sample past 20 x its 90th percentile (~21 deg)
    assert (shown.low, shown.high) == (-84.9, 243.1)
    assert shown.peak == 3.5e226


@given(st.lists(st.floats(1e-6, 1e6), min_size=1, max_size=8), st.floats(0.0, 10.0), st.floats(0.02, 50.0))
def test_curves_that_stay_bounded_are_drawn_whole(amplitudes, step_at, step):
    """Any amplitudes side by side, any step of up to 50 x in them: no curve is called diverging."""
    assert divergence(TIME, sines(amplitudes, step_at, step)) is None


@given(st.lists(st.floats(1e-6, 1e6), min_size=1, max_size=8), st.data())
def test_a_curve_that_blows_up_is_clipped_and_every_other_one_kept_whole(amplitudes, data):
    """A blow-up at the end of a run (the FMU refuses the step where the state stops being finite,
    so a run that diverges ends soon after), by up to 1e300 in 1 to 50 steps."""
    columns = sines(amplitudes, 10.0, 1.0)
    name = data.draw(st.sampled_from(sorted(columns)))
    start = len(TIME) - data.draw(st.integers(1, 50))
    growth = data.draw(st.floats(1.5, 1e6))
    columns[name] = columns[name].copy()
    columns[name][start:] = amplitudes[int(name[-1])] * np.minimum(
        growth ** np.arange(1, len(TIME) - start + 1), 1e300)
    assume(np.abs(columns[name]).max() > DIVERGED * max(amplitudes))
    shown = divergence(TIME, columns)
    assert set(shown.leaves) == {name} and shown.leaves[name] >= TIME[start]
    assert np.abs(columns[name][TIME < shown.leaves[name]]).max() <= SHOWN * max(amplitudes)
    others = np.concatenate([values for other, values in columns.items() if other != name] + [columns[name][:start]])
    assert shown.low <= others.min() and shown.high >= others.max()
    assert max(-shown.low, shown.high) <= SHOWN * max(amplitudes)
    assert shown.peak == np.abs(columns[name]).max()
