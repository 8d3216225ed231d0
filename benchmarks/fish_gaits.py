"""Swimming figures of the fish model for the gaits of the model specification, as Markdown tables.

Sinusoidal commands through the servos, 10 ms steps with 4 RK4 sub-steps, metrics over the
whole periods from 5 to 10 s. With the venv active (``. .venv/bin/activate``):
``python benchmarks/fish_gaits.py``.
"""

from __future__ import annotations

from nacpg_cosim.fish.parameters import FishParameters
from nacpg_cosim.fish.simulation import radians_from_degrees, simulate, sinusoidal_gait, summarize

GAITS = (  # amplitudes [deg], phase lags [deg], the model page's speed and swing [m/s]
    ((10, 15, 20, 25), (30, 15, 15), 0.300, 0.127),
    ((15, 29, 34, 57), (55, 59, 60), 0.307, 0.082),
    ((16, 28, 38, 52), (59, 60, 60), 0.318, 0.088),
)


def main() -> None:
    params = FishParameters()

    def summary(amplitudes, lags, frequency, head_point="centre_of_mass"):
        gait = sinusoidal_gait(radians_from_degrees(amplitudes), radians_from_degrees(lags), frequency)
        return summarize(simulate(gait, 10.0, params), params, frequency, head_point=head_point)

    print("| A [deg] | dphi [deg] | speed [m/s] (page) | BL/s | swing [m/s] (page) | yaw p-p [deg] "
          "| St | CoT |")
    print("|---|---|---|---|---|---|---|---|")
    for amplitudes, lags, page_speed, page_swing in GAITS:
        s = summary(amplitudes, lags, 1.0)
        print(f"| {list(amplitudes)} | {list(lags)} | {s.speed:.3f} ({page_speed}) "
              f"| {s.body_lengths_per_second:.2f} | {s.lateral_swing:.3f} ({page_swing}) "
              f"| {s.yaw_peak_to_peak * 57.2958:.1f} | {s.strouhal:.2f} | {s.cost_of_transport:.3f} |")
    print()
    initial, lags = GAITS[0][:2]
    print("| frequency [Hz] | " + " | ".join(f"{f:g}" for f in (0.5, 1.0, 1.5, 2.0)) + " |")
    print("|---|---|---|---|---|")
    speeds = [summary(initial, lags, f).speed for f in (0.5, 1.0, 1.5, 2.0)]
    print("| speed [m/s] | " + " | ".join(f"{v:.3f}" for v in speeds) + " |")
    print()
    swings = [summary(initial, lags, 1.0, point).lateral_swing
              for point in ("centre_of_mass", "joint_1", "nose")]
    print("initial gait, swing at centre of mass / joint 1 / nose: "
          + " / ".join(f"{v:.3f}" for v in swings) + " m/s (page: 0.13 / 0.41 / 0.54)")


if __name__ == "__main__":
    main()
