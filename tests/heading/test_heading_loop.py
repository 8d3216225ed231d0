"""The closed loop fish.psi -> HeadingController -> NACPG b_k -> RoboticFish, native FMUs: stable
over held-out heading steps and gait frequencies without chatter, and mirror-symmetric."""

import math
from pathlib import Path

import numpy as np
import pytest
from fmi_host import Instance

from nacpg_cosim.components.build import BuiltinLocator
from nacpg_cosim.fish.parameters import FishParameters, get_scalar
from nacpg_cosim.heading.streaming import RunningWindow
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.scenario_file import parse_scenario

pytestmark = pytest.mark.integration

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "heading-step.yaml"
STEP_AT = 10.0
SETTLING = {30: 2.5, 90: 6.5, 180: 12.5}
"""The settling time (to within 5 deg of the command for good) each step size must beat [s]: those
measured at 0.7 Hz, the slowest gait here (docs/heading.md), rounded up."""


def step_run(fmu_dir: Path, step_deg: float, frequency: float) -> dict[str, np.ndarray]:
    """heading-step.yaml with a step of ``step_deg`` at t = 10 s, the gait at ``frequency`` [Hz] and
    the controller's window one gait period."""
    text = SCENARIO.read_text().replace("controller.psi_cmd: 90 deg", f"controller.psi_cmd: {step_deg} deg")
    execution = Execution.from_scenario(parse_scenario(text), BuiltinLocator(fmu_dir))
    with execution:
        execution.reset({"cpg.omega": f"{frequency} Hz", "controller.window": round(1.0 / frequency, 2)})
        execution.run()
        return execution.recorder.arrays()


def window_figures(rows: dict[str, np.ndarray], part: np.ndarray) -> dict[str, float]:
    """The heading summary's figures of the rows of ``part``, in heading mode with b_max 0.3."""
    window = RunningWindow(float(rows["time"][part][0]), [], 0.3)
    window.add(rows["time"][part], {name: values[part] for name, values in rows.items()})
    return window.entry()


@pytest.mark.parametrize("frequency", [0.7, 1.0, 1.5])
def test_held_out_heading_steps_settle_without_overshoot_chatter_or_servo_clamping(fmu_dir, frequency):
    fish = FishParameters()
    limit, summed_limit = (get_scalar(fish, f"servo.{name}") for name in ("angle_limit", "summed_angle_limit"))
    for step in (30, -30, 90, -90, 180):
        arrays = step_run(fmu_dir, step, frequency)
        rows = {name.partition(".")[2]: values for name, values in arrays.items() if name.startswith("controller.")}
        rows.update(time=arrays["time"], x=arrays["fish.x"], y=arrays["fish.y"], reached=0 * arrays["time"])
        after = arrays["time"] >= STEP_AT
        held, stepped = (window_figures(rows, part) for part in (~after, after))
        print(f"{frequency} Hz, {step:+d} deg: settled after {stepped['settling_time']:.2f} s, overshoot "
              f"{math.degrees(stepped['overshoot']):.1f} deg, {stepped['limit_hits']:.0f} limit hit(s); held "
              f"{math.degrees(held['rms_heading_error']):.1f} deg RMS")
        assert stepped["settling_time"] <= SETTLING[abs(step)], (step, frequency, stepped)
        assert math.degrees(stepped["overshoot"]) < 2.0 and stepped["limit_hits"] <= 1, (step, frequency, stepped)
        assert held["limit_hits"] == 0 and math.degrees(held["rms_heading_error"]) < 3.0, (frequency, held)
        theta = np.column_stack([arrays[f"cpg.theta_{k}"] for k in range(1, 5)])
        assert np.abs(theta).max() < limit and np.abs(theta.sum(axis=1)).max() < summed_limit
        steady = arrays["time"] >= arrays["time"][-1] - 5.0
        assert np.abs(rows["u"][steady]).max() < 0.05, (step, frequency)  # no limit cycle once settled


GAIT = {"omega": 2 * math.pi, "A_1": math.radians(10), "A_2": math.radians(15), "A_3": math.radians(20),
        "A_4": math.radians(25), "dphi_1": math.radians(30), "dphi_2": math.radians(15), "dphi_3": math.radians(15)}


def mirrored_loop(fmu_dir: Path, command: float, sign: float, steps: int = 1200) -> np.ndarray:
    """The loop at 10 ms over fmpy, the command stepped at 2 s; ``sign`` -1 mirrors the CPG
    (theta -> -theta, b -> -b: its rhythm starts at the same phase on both sides). The fish's x,
    y, psi after every step."""
    cpg, fish, controller = (Instance(fmu_dir / f"{name}.fmu", start) for name, start in
                             (("NACPG", GAIT), ("RoboticFish", {}), ("HeadingController", {})))
    path = []
    for k in range(steps):
        controller.set("psi_cmd", command if k >= 200 else 0.0)
        controller.set("psi", fish.get("psi")[0])
        for joint, offset in enumerate(controller.get("b_1", "b_2", "b_3", "b_4"), start=1):
            cpg.set(f"b_{joint}", sign * offset)
        for joint, angle in enumerate(cpg.get("theta_1", "theta_2", "theta_3", "theta_4"), start=1):
            fish.set(f"theta_cmd_{joint}", sign * angle)
        for instance in (cpg, fish, controller):
            instance.step()
        path.append(fish.get("x", "y", "psi"))
    for instance in (cpg, fish, controller):
        instance.close()
    return np.array(path)


def test_plus_and_minus_90_deg_give_mirrored_paths(fmu_dir):
    """``pytest -s`` prints the largest difference (0: bit for bit)."""
    left, right = mirrored_loop(fmu_dir, math.pi / 2, 1.0), mirrored_loop(fmu_dir, -math.pi / 2, -1.0)
    assert left[-1, 2] > 1.2  # it turned
    difference = np.abs(right - left * [1.0, -1.0, -1.0]).max()
    print(f"+90 deg against -90 deg mirrored, 12 s: largest difference in x, y, psi {difference:g}")
    assert difference == 0.0  # bit for bit, within the 1e-12 asked
