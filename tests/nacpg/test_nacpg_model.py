"""The pure NA-CPG model: the paper's CPG claims (Figs. 2, 7, 8) reproduced as measurements."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from cpg_measures import DT, amplitude_error, downward_crossings, record, upward_crossings
from hypothesis import example, given
from hypothesis import strategies as st

from nacpg_cosim.nacpg import (
    NACPG,
    OMEGA_MAX,
    RANGES,
    HopfCPG,
    NacpgSettings,
    PaperNACPG,
    PreciseNACPG,
    angle_from_phase,
    chain,
    constraint,
    from_matrix,
    fully_connected,
    phase_from_angle,
)

deg = math.radians


def paper_sets(count: int = 20, seed: int = 7, asymmetric: bool = False):
    """Parameter sets of the fish experiments: A in [5, 60] deg, lags in [0, 60] deg, 0.5-2 Hz."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield dict(
            amplitude=list(np.radians(rng.uniform(5, 60, 4))),
            lags=list(np.radians(rng.uniform(0, 60, 3))),
            omega=2 * math.pi * rng.uniform(0.5, 2.0),
            asymmetry=list(rng.uniform(-0.5, 0.5, 4)) if asymmetric else 0.0,
        )


def generator(scheme="precise", h=2.0, lags=(0.0, 0.0, 0.0), **inputs) -> NACPG:
    model = NACPG(chain(4, h), NacpgSettings(scheme=scheme), **inputs)
    model.set_lags(list(lags))
    model.reset()
    return model


def steady_max_step(amplitude, omega: float = 2 * math.pi, asymmetry=0.0, **_) -> np.ndarray:
    """Largest per-step |delta theta| of each joint on the steady cycle at these inputs.

    The supremum over where the 10 ms samples fall on the cycle (with a fast half-cycle it
    depends on that), from the cycle itself: theta = A (b + sin(angle(psi))), psi advancing at
    omega.
    """
    phase = np.linspace(0.0, 2 * math.pi, 20001)
    steps = []
    for a, h in zip(np.broadcast_to(amplitude, 4), np.broadcast_to(asymmetry, 4)):
        def angle(p, h=h):
            p = np.remainder(p, 2 * math.pi)
            upper = math.pi * (1 + h)
            return np.where(p < upper, p / (1 + h), math.pi + (p - upper) / (1 - h))
        steps.append(a * np.max(np.abs(np.sin(angle(phase + omega * DT)) - np.sin(angle(phase)))))
    return np.array(steps)


# -- Fig. 7(a): asymmetry ---------------------------------------------------------------------
@pytest.mark.parametrize("scheme, h, tolerance", [("precise", 2.0, 0.005), ("paper", 0.0, 0.04)])
@pytest.mark.parametrize("h_a", [0.0, 0.4, -0.3])
def test_half_periods_stand_in_ratio_and_period_is_unchanged(scheme, h, tolerance, h_a):
    """Coupled, the paper scheme's Cartesian coupling pulls against the asymmetry (ratio 0.48
    instead of 0.43 at h = 2), and alone it switches zeta a step late (3 % off): only the precise
    scheme, which couples uniform phases and places the switch exactly, holds it to 0.5 %."""
    model = generator(scheme, h=h, amplitude=deg(20), asymmetry=h_a, lags=(deg(30),) * 3)
    theta = record(model, 1000)[:, 0]
    ups, downs = upward_crossings(theta), downward_crossings(theta)
    ups = ups[ups > 2.0]
    downs = downs[downs > ups[0]]
    upper = downs[: len(ups) - 1] - ups[:-1]  # theta above its centre: x' < 0
    lower = ups[1:] - downs[: len(ups) - 1]  # theta below its centre: x' > 0, the faster half
    ratio = np.mean(lower) / np.mean(upper)
    assert ratio == pytest.approx((1 - h_a) / (1 + h_a), rel=tolerance)
    assert np.mean(np.diff(ups)) == pytest.approx(1.0, rel=0.01)


# -- Fig. 7(b): amplitude precision -------------------------------------------------------------
def steady_amplitude_errors(scheme: str, sets) -> np.ndarray:
    errors = []
    for params in sets:
        lags = params.pop("lags")
        model = generator(scheme, lags=lags, **params)
        period = int(round(2 * math.pi / params["omega"] / DT))
        theta = record(model, 1500)[-2 * period:]
        errors.extend(amplitude_error(theta[:, k], a) for k, a in enumerate(params["amplitude"]))
    return np.abs(errors)


def test_paper_scheme_amplitude_error_matches_the_paper():
    errors = steady_amplitude_errors("paper", paper_sets()) * 100
    print(f"paper scheme amplitude error: {errors.mean():.2f} % +/- {errors.std():.2f} % "
          f"(paper: 5.3 %, 4.85 +/- 3.14 %)")
    assert 4.85 - 3.14 <= errors.mean() <= 4.85 + 3.14
    assert errors.max() < 12.0


def test_paper_scheme_error_is_the_coupling_and_euler_growth():
    """r^2 = 1 + sum_j h_ij / alpha + omega^2 dt / (2 alpha) (the paper scheme's radial balance) predicts it."""
    h, alpha, omega = 2.0, 30.0, 2 * math.pi
    model = generator("paper", h=h, amplitude=1.0, omega=omega)
    theta = record(model, 1500)[-200:]
    neighbours = np.array([1, 2, 2, 1])
    predicted = np.sqrt(1 + neighbours * h / alpha + omega**2 * DT / (2 * alpha)) - 1
    measured = [amplitude_error(theta[:, k], 1.0) for k in range(4)]
    assert measured == pytest.approx(predicted, abs=0.003)


def test_precise_scheme_amplitude_error_is_below_one_percent():
    errors = steady_amplitude_errors("precise", paper_sets(asymmetric=True)) * 100
    print(f"precise scheme amplitude error: mean {errors.mean():.3f} %, max {errors.max():.3f} %")
    assert errors.max() <= 1.0


# -- Fig. 8: one input after another, every transition smooth -----------------------------------
FIG8_START = dict(amplitude=[deg(8), deg(10), deg(15), deg(12)], lags=(math.pi / 2, math.pi / 4, math.pi / 4))
FIG8_EVENTS = [  # (step, inputs after it, what changes)
    (150, dict(omega=math.pi), lambda m: m.set_omega(math.pi)),
    (350, dict(asymmetry=0.3), lambda m: [m.set_asymmetry(i, 0.3) for i in range(4)]),
    (550, dict(amplitude=[deg(8), deg(20), deg(15), deg(12)]), lambda m: m.set_amplitude(1, deg(20))),
    (750, dict(offset=0.3), lambda m: [m.set_offset(i, 0.3) for i in range(4)]),
    (900, dict(lags=(math.pi / 4,) * 3), lambda m: m.set_lags([math.pi / 4] * 3)),
]
FIG8_END = 1600
STEP_BOUND = 1.25
"""Per-step |delta theta| may exceed the steady-state maximum at the larger parameters by 25 %."""


def fig8_run():
    model = generator(**FIG8_START)
    theta, x, y = [model.theta], [list(model.x)], [list(model.y)]
    events = {step: apply for step, _, apply in FIG8_EVENTS}
    for k in range(1, FIG8_END + 1):
        if k in events:
            events[k](model)
        model.step()
        theta.append(model.theta)
        x.append(list(model.x))
        y.append(list(model.y))
    return np.array(theta), np.array(x), np.array(y)


def test_fig8_every_transition_has_a_bounded_step():
    theta, _, _ = fig8_run()
    steps = np.abs(np.diff(theta, axis=0))  # steps[k - 1] is the step from theta[k - 1] to theta[k]
    inputs = dict(FIG8_START)
    bounds = [0] + [step for step, _, _ in FIG8_EVENTS] + [FIG8_END]
    worst = 0.0
    for (start, end), change in zip(zip(bounds[:-1], bounds[1:]), [{}] + [c for _, c, _ in FIG8_EVENTS]):
        before = steady_max_step(**inputs)
        inputs = {**inputs, **change}
        after = steady_max_step(**inputs)
        ratio = steps[start:end].max(axis=0) / np.maximum(before, after)
        worst = max(worst, ratio.max())
        assert np.all(ratio <= STEP_BOUND), (start, ratio)
    print(f"Fig. 8: worst per-step |delta theta| / steady maximum = {worst:.3f} (bound {STEP_BOUND})")


def test_fig8_amplitude_overshoots_by_at_most_five_percent():
    theta, _, _ = fig8_run()
    a_new = deg(20)
    after_amplitude = theta[550:750, 1]
    assert after_amplitude.max() <= 1.05 * a_new and after_amplitude.min() >= -1.05 * a_new
    amplitude = np.array(FIG8_EVENTS[2][1]["amplitude"])
    after_offset = theta[750:]  # the centre moves from 0 to 0.3 A
    assert np.all(after_offset.max(axis=0) <= amplitude * (0.3 + 1.05))
    assert np.all(after_offset.min(axis=0) >= amplitude * (0.0 - 1.05))
    peaks = after_offset[-200:].max(axis=0) - amplitude * 0.3
    assert peaks == pytest.approx(amplitude, rel=0.01)  # and it settles on its target


def test_fig8_phase_lags_lock_within_one_degree_in_three_seconds():
    _, x, y = fig8_run()
    h_a, b = 0.3, 0.3
    uniform = np.vectorize(lambda angle: phase_from_angle(angle, h_a))(np.arctan2(y - b, x))
    lags = np.degrees(np.remainder(uniform[:, :-1] - uniform[:, 1:] + math.pi, 2 * math.pi) - math.pi)
    settled = lags[900 + 300:]  # from 3 s after the last change on
    assert np.abs(settled - 45.0).max() <= 1.0
    before = lags[850:900]  # before it (the offset transition done), the chain held its first lags
    assert np.abs(before - np.degrees([math.pi / 2, math.pi / 4, math.pi / 4])).max() <= 1.0


# -- Fig. 2: the original Hopf CPG fails where the NA-CPG does not ------------------------------
def roughness(theta: np.ndarray, amplitude: float, omega: float = 2 * math.pi) -> float:
    """Largest second difference relative to a clean sinusoid's A (omega dt)^2."""
    return float(np.abs(np.diff(theta, 2, axis=0)).max() / (amplitude * (omega * DT) ** 2))


def test_fig2a_large_alpha_and_amplitude_oscillate_in_hopf_only():
    alpha, amplitude, graph = 100.0, 1.0, chain(4, 0.5)
    hopf = record(HopfCPG(graph, alpha=alpha, amplitude=amplitude), 1000)[-300:]
    nacpg = record(NACPG(graph, NacpgSettings(alpha=alpha), amplitude=amplitude), 1000)[-300:]
    assert roughness(hopf, amplitude) > 10.0
    assert roughness(nacpg, amplitude) < 1.05
    assert abs(amplitude_error(nacpg[:, 0], amplitude)) < 0.01


def test_fig2b_small_alpha_and_amplitude_converge_slowly_in_hopf_only():
    alpha, amplitude, alone = 5.0, 0.1, chain(1, 0.0)

    def time_to_95_percent(model) -> float:
        model.reset(start_radius=0.1)
        envelope = np.maximum.accumulate(np.abs(record(model, 4000)[:, 0]))
        return float(np.argmax(envelope >= 0.95 * amplitude) * DT) if envelope[-1] >= 0.95 * amplitude else math.inf

    hopf = time_to_95_percent(HopfCPG(alone, alpha=alpha, amplitude=amplitude))
    nacpg = time_to_95_percent(NACPG(alone, NacpgSettings(alpha=alpha), amplitude=amplitude))
    assert hopf > 5.0
    assert nacpg < 1.0  # set by alpha alone, whatever the amplitude
    assert hopf > 10 * nacpg


CHANGE_STEP = 200
"""The step before which :func:`drastic` applies its change."""


def drastic(target, steps: int, change) -> np.ndarray:
    return record(target, steps, {CHANGE_STEP: change})


def test_fig2c_drastic_amplitude_change_spikes_in_hopf_only():
    a0, a1, graph = 0.2, 2.0, chain(4, 2.0)
    change = lambda m: [m.set_amplitude(i, a1) for i in range(4)]  # noqa: E731
    steady = a1 * 2 * math.sin(math.pi * DT)  # largest step of a clean 1 Hz sinusoid
    hopf = drastic(HopfCPG(graph, amplitude=a0), 600, change)
    nacpg = drastic(NACPG(graph, amplitude=a0), 600, change)
    runs = {"Hopf": hopf, "NA-CPG": nacpg}
    overshoot = {name: 100 * max(np.abs(theta).max() / a1 - 1, 0.0) for name, theta in runs.items()}
    largest_step = {name: np.abs(np.diff(theta, axis=0)).max() / steady for name, theta in runs.items()}
    print(f"Fig. 2(c), A {a0:g} -> {a1:g} rad: overshoot Hopf {overshoot['Hopf']:.1f} %, NA-CPG "
          f"{overshoot['NA-CPG']:.1f} %; largest step over a clean sinusoid's: Hopf {largest_step['Hopf']:.1f} x, "
          f"NA-CPG {largest_step['NA-CPG']:.2f} x")
    assert overshoot["Hopf"] > 10 and largest_step["Hopf"] > 3
    assert overshoot["NA-CPG"] <= 1 and largest_step["NA-CPG"] <= 1.25


def test_fig2d_drastic_amplitude_change_diverges_in_hopf_only():
    graph = chain(4, 2.0)
    change = lambda m: [m.set_amplitude(i, 3.0) for i in range(4)]  # noqa: E731
    hopf_model = HopfCPG(graph, amplitude=0.2)
    hopf = drastic(hopf_model, 400, change)
    assert hopf_model.diverged
    nacpg = drastic(NACPG(graph, amplitude=0.2), 400, change)
    steps_to_diverge = np.argmin(np.all(np.isfinite(hopf), axis=1)) - CHANGE_STEP + 1
    print(f"Fig. 2(d), A 0.2 -> 3 rad: Hopf diverges (not finite {steps_to_diverge} steps after the change), "
          f"NA-CPG bounded (largest |theta| {np.abs(nacpg).max():.3f} rad)")
    assert np.all(np.isfinite(nacpg)) and np.abs(nacpg).max() <= 1.01 * 3.0


def test_fig2_drastic_frequency_change_inflates_hopf_only():
    graph = chain(4, 2.0)
    change = lambda m: m.set_omega(OMEGA_MAX)  # noqa: E731
    hopf = drastic(HopfCPG(graph, amplitude=1.0), 600, change)[-100:]
    nacpg = drastic(NACPG(graph, amplitude=1.0), 600, change)[-100:]
    assert np.abs(hopf).max() > 1.15
    assert np.abs(nacpg).max() <= 1.0 + 1e-9


# -- the constraint function -------------------------------------------------------------------
@pytest.mark.parametrize("hz", [0.5, 1.0, 2.0, 4.0])
@pytest.mark.parametrize("h_a", [0.0, 0.3, 0.6])
def test_constraint_fits_the_peak_derivative_and_spares_the_steady_cycle(hz, h_a):
    omega = 2 * math.pi * hz
    model = NACPG(chain(1, 0.0), omega=omega, asymmetry=h_a)
    states = []
    for _ in range(int(3 / hz / DT)):
        model.step()
        states.append(complex(model.x[0], model.y[0]))
    derivative = np.diff(states) / DT
    peak = max(np.abs(derivative.real).max(), np.abs(derivative.imag).max())
    assert peak == pytest.approx(omega / (1 - h_a), rel=0.02)  # what CF is fitted to
    assert constraint(omega, h_a, DT) >= peak
    assert model.constraint_hits == 0


def test_constraint_bounds_the_derivative_change_of_an_off_cycle_transient():
    def offset_jump(cf_gain: float):
        model = NACPG(chain(1, 0.0), NacpgSettings(scheme="paper", cf_gain=cf_gain), amplitude=1.0)
        states = [complex(model.x[0], model.y[0])]
        for k in range(200):
            if k == 50:
                model.set_offset(0, 1.0)
            model.step()
            states.append(complex(model.x[0], model.y[0]))
        change = np.diff(np.diff(states) / DT)
        return model, max(np.abs(change.real).max(), np.abs(change.imag).max())

    clamped, largest = offset_jump(1.0)
    _, free = offset_jump(1e9)
    assert clamped.constraint_hits > 0
    assert largest <= constraint(2 * math.pi, 0.0, DT) + 1e-9
    assert free > 3 * largest


# -- matrix form, phase maps, graphs -----------------------------------------------------------
def test_system_matrix_gives_the_paper_derivative_on_any_graph():
    rng = np.random.default_rng(3)
    weights = rng.uniform(0, 2, (5, 5)) * (rng.uniform(size=(5, 5)) > 0.3)
    model = NACPG(from_matrix(weights), NacpgSettings(scheme="paper", cf_gain=1e9),
                  amplitude=list(rng.uniform(0.1, 1, 5)), offset=list(rng.uniform(-0.5, 0.5, 5)),
                  asymmetry=list(rng.uniform(-0.5, 0.5, 5)), phase=list(rng.uniform(-3, 3, 5)))
    model.step(7)  # leave the cycle's start
    before = np.array([[x, y - b] for x, y, b in zip(model.x, model.y, model.offset)]).ravel()
    expected = model.system_matrix() @ before
    states = np.array([model.x, model.y]).T.ravel()
    model.step()
    after = np.array([model.x, model.y]).T.ravel()
    assert (after - states) / DT == pytest.approx(expected, abs=1e-10)


@given(st.floats(-10, 10), st.floats(-0.99, 0.99))
def test_phase_and_angle_maps_are_inverse(angle, h_a):
    back = angle_from_phase(phase_from_angle(angle, h_a), h_a)
    assert math.remainder(back - angle, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_graphs():
    assert chain(4, 2.0).edges == ((0, 1, 2.0), (1, 0, 2.0), (1, 2, 2.0), (2, 1, 2.0), (2, 3, 2.0), (3, 2, 2.0))
    assert len(fully_connected(5, 1.0).edges) == 20
    assert list(from_matrix([[0, 1], [0.5, 0]]).in_weight()) == [1.0, 0.5]
    with pytest.raises(ValueError, match="non-negative"):
        from_matrix([[0, -1], [1, 0]]).edges
    with pytest.raises(ValueError, match="square"):
        from_matrix([[0, 1]])


def test_fully_connected_graph_locks_its_set_phases():
    phases = [0.0, -0.7, -1.9, -2.2, -3.0]
    model = NACPG(fully_connected(5, 1.0), phase=phases)
    model.reset()
    model.set_phase(3, -1.0)  # a consistent new target for the whole graph
    model.step(800)
    angles = np.arctan2(np.array(model.y), np.array(model.x))
    wanted = np.array([0.0, -0.7, -1.9, -1.0, -3.0])
    assert np.remainder(angles - angles[0] - wanted + math.pi, 2 * math.pi) - math.pi == pytest.approx(0, abs=1e-3)


# -- bad input ----------------------------------------------------------------------------------
BAD = [("set_omega", (0.0,), "omega = 0.0"), ("set_omega", (OMEGA_MAX * 1.01,), "omega = 50.5"),
       ("set_amplitude", (1, -0.1), "amplitude[1] = -0.1"), ("set_asymmetry", (2, 1.0), "asymmetry[2] = 1.0"),
       ("set_offset", (0, math.nan), "offset[0] = nan"), ("set_phase", (3, math.inf), "phase[3] = inf")]


@pytest.mark.parametrize("method, args, message", BAD)
@pytest.mark.parametrize("scheme", ["precise", "paper"])
def test_bad_input_is_refused_by_name_and_changes_nothing(method, args, message, scheme):
    model, twin = generator(scheme), generator(scheme)
    model.step(37)
    twin.step(37)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        getattr(model, method)(*args)
    model.step(50)
    twin.step(50)
    assert model.theta == twin.theta and model.x == twin.x


@given(st.sampled_from(sorted(RANGES)), st.floats(allow_nan=True, allow_infinity=True))
def test_ranges_refuse_exactly_what_they_say(kind, value):
    valid = RANGES[kind]
    inside = math.isfinite(value) and (valid.low < value or (not valid.low_open and value == valid.low)) \
        and (value < valid.high or (not valid.high_open and value == valid.high))
    assert (valid.problem(value) is None) == inside


def test_settings_refuse_bad_values():
    with pytest.raises(ValueError, match="scheme = 'euler'"):
        NacpgSettings(scheme="euler")
    with pytest.raises(ValueError, match="alpha = -1"):
        NacpgSettings(alpha=-1)


def test_each_scheme_is_a_class_that_the_settings_choose():
    assert type(NACPG(chain(4, 2.0))) is PreciseNACPG
    chosen = NACPG(chain(4, 2.0), NacpgSettings(scheme="paper"), amplitude=0.3, asymmetry=0.4)
    direct = PaperNACPG(chain(4, 2.0), amplitude=0.3, asymmetry=0.4)
    assert type(chosen) is PaperNACPG and direct.settings == chosen.settings
    precise = NACPG(chain(4, 2.0), amplitude=0.3, asymmetry=0.4)
    for model in (chosen, direct, precise):
        model.step(50)
    assert direct.theta == chosen.theta != precise.theta  # the class is the scheme
    saved = copy.deepcopy(chosen)  # what the FMU's state snapshot does
    chosen.step(70)
    saved.step(70)
    assert type(saved) is PaperNACPG and saved.theta == chosen.theta
    with pytest.raises(ValueError, match="PreciseNACPG integrates the 'precise' scheme, not "
                                         "settings.scheme = 'paper'"):
        PreciseNACPG(chain(4, 2.0), NacpgSettings(scheme="paper"))


# -- fuzz: random drastic schedules ------------------------------------------------------------
KINDS = {
    "omega": st.floats(0.05, OMEGA_MAX),
    "amplitude": st.floats(0.0, math.pi),
    "offset": st.floats(-1.0, 1.0),
    "asymmetry": st.floats(-0.95, 0.95),
    "lag": st.floats(-2 * math.pi, 2 * math.pi),
}
event = st.tuples(st.integers(0, 599), st.sampled_from(sorted(KINDS)), st.integers(0, 3)).flatmap(
    lambda e: st.tuples(st.just(e), KINDS[e[1]]))


@given(st.lists(event, max_size=40), st.sampled_from(["precise", "paper"]))
# a lag move at omega = 46 rad/s, then omega drops to 1 while the set phase still moves at the
# old pace: with h_a = 0.84 the fast half turns at 51 rad/s, past a CF that left out the set
# phase's speed, and the clamps threw joint 3 off its cycle (1.0503 x A)
@example([((0, "asymmetry", 3), 0.84375), ((0, "lag", 2), 1.0), ((0, "omega", 0), 46.0),
          ((302, "lag", 2), 5.0), ((312, "omega", 0), 1.0)], "precise")
# the same, the lag reversed just after omega dropped: its transition restarts from rest, and the
# speed it had must stay allowed for that step (1.0854 x A when CF took only the new speed)
@example([((0, "asymmetry", 3), -0.93), ((0, "omega", 0), 37.0), ((300, "lag", 2), -0.7),
          ((305, "omega", 0), 0.9), ((306, "lag", 2), 0.0)], "precise")
def test_random_drastic_schedules_stay_finite_and_bounded(events, scheme):
    model = generator(scheme, amplitude=deg(20))
    amplitude_max, offset_max = [deg(20)] * 4, [0.0] * 4
    by_step: dict[int, list] = {}
    for (step, kind, joint), value in events:
        by_step.setdefault(step, []).append((kind, joint, value))
    lags = [0.0, 0.0, 0.0]
    theta = []
    for k in range(600):
        for kind, joint, value in by_step.get(k, []):
            if kind == "omega":
                model.set_omega(value)
            elif kind == "amplitude":
                model.set_amplitude(joint, value)
                amplitude_max[joint] = max(amplitude_max[joint], value)
            elif kind == "offset":
                model.set_offset(joint, value)
                offset_max[joint] = max(offset_max[joint], abs(value))
            elif kind == "asymmetry":
                model.set_asymmetry(joint, value)
            else:
                lags[min(joint, 2)] = value
                model.set_lags(lags)
        model.step()
        theta.append(model.theta)
    theta = np.array(theta)
    assert np.all(np.isfinite(theta))
    if scheme == "precise":  # the paper scheme's amplitude error exceeds 5 % by design
        # on its cycle a joint never passes A (1 + |b|); only a CF clamp can throw it off, and
        # the clamp must not bind on what the inputs' own transitions do (before the fix: 1.0503)
        bound = np.array(amplitude_max) * (1 + np.array(offset_max))
        worst = np.max(np.abs(theta) / bound)
        assert np.all(np.abs(theta) <= 1.001 * bound + 1e-12), f"worst |theta| / bound {worst:.4f}"


# -- transitions ---------------------------------------------------------------------------------
@given(st.lists(st.tuples(st.integers(1, 80), st.floats(-3, 3), st.floats(0.1, 20)), min_size=1, max_size=8))
def test_transitions_stay_between_start_and_target_and_arrive(retargets):
    from nacpg_cosim.nacpg.shaping import MIN_DURATION, Transition

    value = Transition(0.0)
    for steps, target, rate in retargets:
        low, high = sorted((value.value, target))
        from_rest = value.speed == 0.0
        value.retarget(target, rate)
        peak = 0.0
        for _ in range(steps):
            previous = value.value
            value.advance(DT)
            assert low - 1e-12 <= value.value <= high + 1e-12
            peak = max(peak, abs(value.value - previous) / DT)
        if from_rest:  # a segment from rest peaks at 1.5 |change| / duration
            assert peak <= max(rate, 1.5 * (high - low) / MIN_DURATION) * (1 + 1e-9)
    value.advance(1e9)
    assert value.value == retargets[-1][1] and value.speed == 0.0 and not value.active


# -- any single abrupt change: theta continuous, its step bounded --------------------------------
def single_change(kind: str, joint: int, u: float, start: dict):
    """The input set after the change, and the change itself, for a position u in [0, 1]."""
    if kind == "omega":
        value = 1.0 + 14.0 * u
        return dict(omega=value), lambda m: m.set_omega(value)
    if kind == "amplitude":
        value = math.pi / 2 * u
        amplitude = list(start["amplitude"])
        amplitude[joint] = value
        return dict(amplitude=amplitude), lambda m: m.set_amplitude(joint, value)
    per_joint = [0.0] * 4
    if kind == "offset":
        per_joint[joint] = value = 2 * u - 1
        return dict(offset=per_joint), lambda m: m.set_offset(joint, value)
    if kind == "asymmetry":
        per_joint[joint] = value = 1.6 * u - 0.8
        return dict(asymmetry=per_joint), lambda m: m.set_asymmetry(joint, value)
    lags = list(start["lags"])
    lags[min(joint, 2)] = 2 * u
    return dict(lags=lags), lambda m: m.set_lags(lags)


@given(st.lists(st.floats(0.05, 1.0), min_size=4, max_size=4), st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
       st.floats(1.0, 15.0), st.sampled_from(["omega", "amplitude", "offset", "asymmetry", "lag"]),
       st.integers(0, 3), st.floats(0.0, 1.0))
def test_any_abrupt_change_keeps_theta_continuous_with_a_bounded_step(amplitude, lags, omega, kind, joint, u):
    start = dict(amplitude=amplitude, lags=lags, omega=omega)
    after, change = single_change(kind, joint, u, start)
    steps = np.abs(np.diff(record(generator(**start), 700, {200: change}), axis=0))[199:]
    bound = np.maximum(steady_max_step(**start), steady_max_step(**{**start, **after}))
    assert np.all(steps <= STEP_BOUND * bound)


def test_starting_from_rest_rises_to_the_set_amplitudes_smoothly():
    start = dict(amplitude=[0.2, 0.3, 0.4, 0.5], lags=(0.5, 0.3, 0.3))
    model = generator(**start)
    model.reset(from_rest=True)
    theta = record(model, 400)
    assert np.all(theta[0] == 0.0)  # a straight tail: no host sees a jump at t = 0
    assert np.all(np.abs(np.diff(theta, axis=0)) <= STEP_BOUND * steady_max_step(**start))
    assert np.all(np.abs(theta).max(axis=0) <= np.array(start["amplitude"]) * (1 + 1e-12))
    assert [amplitude_error(theta[-100:, k], a) for k, a in enumerate(start["amplitude"])] == \
        pytest.approx([0.0] * 4, abs=0.002)
    with pytest.raises(ValueError, match="precise scheme"):
        generator("paper").reset(from_rest=True)
