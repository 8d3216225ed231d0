"""The paper's experiments as scenario files, run by the orchestrator, give the expected figures.

Each test runs a file of scenarios/ through the same path as ``orchestrate run`` and measures
the recorded trajectories. The CPG tests need NACPG.fmu and HopfCPG.fmu (built on demand); the
fish tests need RoboticFish.fmu and skip until that component is part of the build.
"""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from orch_fixtures import require_fish

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.orchestration import cli
from nacpg_cosim.orchestration.errors import FmuCallError
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import load_scenario, parse_assignment

pytestmark = pytest.mark.integration

SCENARIOS = Path(__file__).parents[2] / "scenarios"
SMOOTHNESS = 1.25
"""A transition's largest per-step change, relative to the steady state's on either side."""


def run(name, *settings):
    """Record a scenario of scenarios/ to its stop time, with ``--set``-style overrides."""
    scenario = load_scenario(SCENARIOS / f"{name}.yaml").with_overrides(
        settings=[parse_assignment(text) for text in settings])
    with Execution.from_scenario(scenario, BuiltinLocator()) as execution:
        execution.run()
        return execution.recorder.arrays(), [event.time for event in scenario.events]


def largest_step(theta, time, start, end):
    chosen = (time[1:] > start + 1e-9) & (time[1:] <= end + 1e-9)
    return float(np.max(np.abs(np.diff(theta)[chosen])))


def assert_smooth_transitions(arrays, events, settle=1.0, transition=3.0):
    """At every event, each joint's per-step change stays within SMOOTHNESS x the steady state's
    largest per-step change before the event or at the end of the next segment."""
    time = arrays["time"]
    ends = [*events[1:], time[-1]]
    for k in range(1, 5):
        theta = arrays[f"cpg.theta_{k}"]
        for event, end in zip(events, ends):
            before = largest_step(theta, time, event - settle, event)
            after = largest_step(theta, time, end - settle, end)
            during = largest_step(theta, time, event, min(event + transition, end))
            bound = SMOOTHNESS * max(before, after)
            assert during <= bound, (k, event, during, bound)


def zero_crossings(time, values):
    index = np.where(np.diff(np.sign(values)) != 0)[0]
    return time[index] - values[index] * (time[index + 1] - time[index]) / (
        values[index + 1] - values[index])


def uniform_phase(angle, asymmetry):
    """The oscillator's phase, uniform in time, from its cycle angle: the upper half (y > b)
    lasts pi (1 + h_a) of each 2 pi, as the NA-CPG's asymmetry (eq. 3) makes it."""
    angle = np.mod(angle, 2 * np.pi)
    return np.where(angle < np.pi, angle * (1 + asymmetry),
                    np.pi * (1 + asymmetry) + (angle - np.pi) * (1 - asymmetry))


def test_fig7a_asymmetry_splits_the_period_in_the_ratio_of_h_a():
    arrays, _ = run("fig7a-asymmetry")
    crossings = zero_crossings(arrays["time"], arrays["cpg.theta_1"])
    crossings = crossings[crossings > 3.0]
    halves = np.diff(crossings)
    upper, lower = (halves[0::2], halves[1::2]) if arrays["cpg.theta_1"][
        np.searchsorted(arrays["time"], crossings[0]) + 1] > 0 else (halves[1::2], halves[0::2])
    count = min(len(upper), len(lower))
    assert count >= 5
    h_a = 0.4
    np.testing.assert_allclose(lower[:count] / upper[:count], (1 - h_a) / (1 + h_a), rtol=0.01)
    np.testing.assert_allclose(upper[:count] + lower[:count], 1.0, rtol=0.01)


def test_fig7b_amplitude_error_is_within_1_percent_and_the_paper_scheme_near_5():
    amplitudes = np.radians([10, 15, 20, 25])

    def errors(*settings):
        arrays, _ = run("fig7b-precision", *settings)
        steady = arrays["time"] > 5.0
        return np.array([np.max(np.abs(arrays[f"cpg.theta_{k + 1}"][steady])) / amplitudes[k] - 1
                         for k in range(4)])

    assert np.max(np.abs(errors())) <= 0.01
    paper = errors("cpg.scheme=paper")
    assert 0.03 <= np.mean(paper) <= 0.08, paper  # the paper: 5.3 %, 4.85 % +/- 3.14 %


def test_fig7c_drastic_changes_give_smooth_bounded_outputs():
    arrays, events = run("fig7c-smooth")
    assert_smooth_transitions(arrays, events)
    for k in range(1, 5):
        assert np.max(np.abs(arrays[f"cpg.theta_{k}"])) <= 1.05 * math.radians(40)


def test_fig8_transition_sequence_is_smooth_overshoot_free_and_locks_the_lag():
    arrays, events = run("fig8-transitions")
    assert events == [2.0, 4.0, 5.5, 7.0, 8.5]
    assert_smooth_transitions(arrays, events)
    time = arrays["time"]
    after_a2 = (time > 5.5) & (time <= 7.0)
    assert np.max(np.abs(arrays["cpg.theta_2"][after_a2])) <= 1.05 * math.radians(20)
    offset = np.where(time > 7.0 + 1e-9, 0.3, 0.0)
    phase = [uniform_phase(np.arctan2(arrays[f"cpg.y_{k}"] - offset, arrays[f"cpg.x_{k}"]), 0.3)
             for k in (1, 2)]
    lag = np.degrees(np.angle(np.exp(1j * (phase[0] - phase[1]))))
    assert np.max(np.abs(lag[(time > 6.0) & (time <= 7.0)] - 90.0)) <= 1.0
    assert np.max(np.abs(lag[time >= 8.5 + 3.0] - 45.0)) <= 1.0


def test_fig2c_the_hopf_cpg_spikes_where_the_na_cpg_stays_smooth():
    hopf, events = run("fig2c-hopf")
    nacpg, _ = run("fig2c-nacpg")
    target = math.radians(120)
    window = (hopf["time"] > 3.0) & (hopf["time"] <= 6.0)
    assert np.max(np.abs(hopf["cpg.theta_1"][window])) >= 1.15 * target
    assert np.max(np.abs(nacpg["cpg.theta_1"][window])) <= 1.05 * target
    assert largest_step(hopf["cpg.theta_1"], hopf["time"], 3.0, 6.0) >= \
        2 * largest_step(nacpg["cpg.theta_1"], nacpg["time"], 3.0, 6.0)
    assert_smooth_transitions(nacpg, events)


def test_fig2d_the_hopf_cpg_diverges_where_the_na_cpg_stays_bounded(tmp_path, capsys):
    scenario = load_scenario(SCENARIOS / "fig2d-hopf.yaml")
    with Execution.from_scenario(scenario, BuiltinLocator()) as execution:
        with pytest.raises(FmuCallError) as caught:
            execution.run()
    assert caught.value.component == "cpg" and 3.0 < caught.value.time < 4.0
    assert any("diverges" in line for line in caught.value.log)
    nacpg, events = run("fig2d-nacpg")
    assert np.all(np.isfinite(nacpg["cpg.theta_1"]))
    assert np.max(np.abs(nacpg["cpg.theta_1"])) <= 1.05 * math.radians(150)
    assert_smooth_transitions(nacpg, events)
    out = tmp_path / "hopf"
    assert cli.main(["run", str(SCENARIOS / "fig2d-hopf.yaml"), "--results", str(out)]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["failure"]["component"] == "cpg"
    assert "diverges" in capsys.readouterr().err


def test_the_fish_swims_at_the_papers_initial_gait(tmp_path):
    require_fish()
    out = tmp_path / "fish"
    assert cli.main(["run", str(SCENARIOS / "fish-initial-gait.yaml"), "--results", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    (window,) = summary["metrics"]["fish"]
    assert window["from"] == 5.0 and window["to"] == 20.0
    assert window["mean_speed"] == pytest.approx(0.30, rel=0.05)
    assert window["lateral_velocity_swing"] == pytest.approx(0.127, rel=0.10)
    from nacpg_cosim.fish.parameters import FishParameters
    from nacpg_cosim.fish.simulation import simulate, sinusoidal_gait, summarize

    gait = sinusoidal_gait(np.radians([10, 15, 20, 25]), np.radians([30, 15, 15]), 1.0)
    alone = summarize(simulate(gait, 20.0), FishParameters(), 1.0)  # the same fish, no FMI
    assert window["strouhal_number"] == pytest.approx(alone.strouhal, rel=0.02)
    assert window["cost_of_transport"] == pytest.approx(alone.cost_of_transport, rel=0.02)


def test_the_paper_initial_gait_scenario_runs_unchanged(tmp_path, capsys):
    require_fish()
    out = tmp_path / "paper"
    assert cli.main(["run", str(SCENARIOS / "paper-initial-gait.yaml"), "--results", str(out)]) == 0
    assert "  fish 15-20 s: 0.3" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert [(w["from"], w["to"]) for w in summary["metrics"]["fish"]] == [(5.0, 10.0), (15.0, 20.0)]
    assert summary["real_time_factor"] > 20
    assert sorted(p.name for p in out.glob("*.png")) == ["joint_angles.png", "path.png",
                                                          "speeds.png"]


@pytest.mark.parametrize("build", ["python", "fmi3"])
@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda path: path.stem)
def test_every_build_gives_the_same_results(path, build, fmu_dir):
    """Every scenario of scenarios/ on the native FMI 2.0 FMUs and on another build of them (the
    pythonfmu ones, python/NAME, or the FMI 3.0 ones, fmi3/NAME): the same trajectories bit for
    bit, and the same failure where one fails (Fig. 2(d))."""
    native = load_scenario(path).with_overrides(stop_time=10.0)
    other = dataclasses.replace(native, components=tuple(
        dataclasses.replace(component, fmu=f"{build}/{component.fmu}") for component in native.components))
    outcomes = []
    for scenario in (native, other):
        with Execution.from_scenario(scenario, BuiltinLocator(fmu_dir)) as execution:
            try:
                execution.run()
                failure = None
            except FmuCallError as error:
                failure = (error.component, error.function.replace("fmi3", "fmi2"), error.time)
            outcomes.append((execution.recorder.arrays(), failure))
    (ours, our_failure), (theirs, their_failure) = outcomes
    assert our_failure == their_failure
    assert ours.keys() == theirs.keys() and len(ours["time"]) > 100
    assert all(np.array_equal(ours[name], theirs[name]) for name in ours)
