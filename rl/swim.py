"""The co-simulated fish as gaits in, measurements out: the part of the env that knows the FMUs.

A *gait* is the 7 NA-CPG parameters the optimizers tune, in rad, in :data:`GAIT_VARIABLES`
order: the amplitudes A_1..A_4 of the tail joints and the phase lags dphi_1..dphi_3 between
them. :class:`FishSwim` runs one co-simulation (NACPG.fmu driving RoboticFish.fmu through the
orchestrator), restarts it cheaply with ``Execution.reset`` and measures a gait over whole
periods with the fish package's metrics.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nacpg_cosim import scenarios
from nacpg_cosim.components.build import BuiltinLocator, fmu_folder
from nacpg_cosim.fish import metrics
from nacpg_cosim.orchestration.errors import CosimError
from nacpg_cosim.orchestration.execution import Execution
from nacpg_cosim.orchestration.fmi import instance_logger
from nacpg_cosim.orchestration.handles import VariableHandle
from nacpg_cosim.orchestration.scenario_file import load_scenario, parse_variable_ref

GAIT_VARIABLES = ("A_1", "A_2", "A_3", "A_4", "dphi_1", "dphi_2", "dphi_3")
"""The CPG inputs a gait sets, in order."""
STEERING_VARIABLES = (*(f"b_{k}" for k in range(1, 5)), *(f"h_a_{k}" for k in range(1, 5)))
"""The NA-CPG inputs that steer: the offset ratios b_1..b_4, then the asymmetries h_a_1..h_a_4."""
PAPER_INITIAL_GAIT = tuple(math.radians(d) for d in (10, 15, 20, 25, 30, 15, 15))
"""The paper's initial gait (section 4.2) [rad]."""
DEFAULT_SCENARIO = scenarios.example("fish-initial-gait")
"""NACPG.fmu driving RoboticFish.fmu at 1 Hz; any scenario with a ``cpg`` and a ``fish`` works."""
CPG, FISH = "cpg", "fish"
MEASURED = ("x", "y", "psi", "vx", "vy", "r", "u", "theta_1", "theta_2", "theta_3", "theta_4")
"""Fish outputs recorded during a swim."""
RECORDED_ROWS = 4096
"""Rows of the swim's recorder before it first doubles (a swim is recorded at every step)."""
SWIM_LENGTH = 1e6
"""Stop time given to the FMUs [s]: a swim may go on for as long as its caller steps it."""


CLAMPING = "exceeds the servo limits"
"""What the fish's warning says when the servo limits clamp a command (once per reset)."""


class _FirstOnly(logging.Filter):
    """Lets the first record that says ``text`` through, marked as the only one, and no later one."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text, self.seen = text, False

    def filter(self, record: logging.LogRecord) -> bool:
        if self.text not in record.getMessage():
            return True
        if self.seen:
            return False
        self.seen = True
        record.msg, record.args = f"{record.getMessage()}; later clampings of this process are not logged", ()
        return True


@functools.cache
def _log_clamping_once() -> None:
    """The fish warns after each reset that the servo limits clamped a command; a swim resets it
    every episode, and an optimizer's large amplitudes are clamped all the time: once per process
    says it all (a training printed 61 of them)."""
    instance_logger(FISH).addFilter(_FirstOnly(CLAMPING))


@dataclass(frozen=True)
class SwingDefinition:
    """Which V_range: the frame its lateral velocity is taken in and the head point.

    ``frame`` is ``"head"`` (across the head's axis: what an IMU fixed to the head reads) or
    ``"world"`` (perpendicular to the mean path); ``point`` a named head point
    (``"centre_of_mass"``, ``"joint_1"``, ``"nose"``, see ``fish.metrics.head_point_offset``) or
    an offset ahead of the centre of mass along the head's axis [m].
    """

    frame: str = "head"
    point: str | float = "centre_of_mass"

    @property
    def label(self) -> str:
        """``"head frame, centre_of_mass"``, ``"world frame, -0.08 m"``, ..."""
        point = self.point if isinstance(self.point, str) else f"{self.point:+g} m"
        return f"{self.frame} frame, {point}"

    def offset(self, head_length: float, head_joint_offset: float) -> float:
        """The point's distance ahead of the head's centre of mass [m]."""
        if isinstance(self.point, str):
            return metrics.head_point_offset(self.point, head_length, head_joint_offset)
        return float(self.point)

    def measure(self, time: np.ndarray, fish: Mapping[str, np.ndarray], period: float,
                offset: float) -> float:
        """V_range of a recorded window (from its first sample) at the head point ``offset`` [m/s]."""
        return metrics.velocity_swing(time, fish["x"], fish["y"], fish["psi"], fish["vx"], fish["vy"],
                                      fish["r"], period, float(time[0]), self.frame, offset)


@dataclass(frozen=True)
class GaitMeasurement:
    """What one gait gave over whole periods."""

    speed: float
    """Mean speed along the mean path, negative when the head moves backwards [m/s]."""
    lateral_swing: float
    """V_range: peak-to-peak lateral head velocity, in the frame asked for [m/s]."""


def measure_gait(time: np.ndarray, fish: dict[str, np.ndarray], period: float,
                 swing_point_offset: float = 0.0, swing_frame: str = "world") -> GaitMeasurement:
    """Measure the recorded window (from its first sample, over whole periods).

    The sign of the speed is that of the mean path against the mean heading; the swing is
    taken in ``swing_frame`` (``"world"`` or ``"head"``, see :class:`SwingDefinition`) at the
    head point ``swing_point_offset`` metres ahead of the head's centre of mass.
    A head that did not move measures 0 for both.
    """
    start = float(time[0])
    x, y, psi = fish["x"], fish["y"], fish["psi"]
    try:
        direction = metrics.mean_path_direction(time, x, y, period, start)
    except ValueError as error:
        if "did not move" not in str(error):
            raise
        return GaitMeasurement(0.0, 0.0)
    window = metrics.whole_periods(time, period, start)
    heading = np.array([np.mean(np.cos(psi[window])), np.mean(np.sin(psi[window]))])
    sign = 1.0 if direction @ heading >= 0.0 else -1.0
    speed = metrics.mean_speed(time, x, y, period, start)
    swing = SwingDefinition(swing_frame).measure(time, fish, period, swing_point_offset)
    return GaitMeasurement(sign * speed, swing)


class FishSwim:
    """One co-simulation of the CPG and the fish, restarted per gait without re-extraction."""

    def __init__(self, scenario: str | Path = DEFAULT_SCENARIO, fmu_dir: str | Path | None = None,
                 fish_values: Mapping[str, float] | None = None) -> None:
        """
        :param scenario: a scenario file whose ``cpg`` component (NACPG or HopfCPG) drives
            ``fish`` (RoboticFish); its outputs are replaced by what the metrics read.
        :param fmu_dir: where the built-in FMUs are (built there if missing); None, the
            per-user cache (:func:`~nacpg_cosim.components.build.cache_dir`).
        :param fish_values: start values of the fish set at every restart, SI units, e.g.
            ``{"head.width": 0.081}`` for a slimmer head (over the scenario's own).
        """
        self._fish_values = {f"{FISH}.{name}": float(value)
                             for name, value in (fish_values or {}).items()}
        loaded = load_scenario(scenario)
        self._scenario = dataclasses.replace(
            loaded, stop_time=SWIM_LENGTH,
            outputs=tuple(parse_variable_ref(f"{FISH}.{name}") for name in MEASURED))
        self._fmu_dir = fmu_folder(fmu_dir)
        self.simulated_time = 0.0
        """Seconds simulated over every swim of this object [s]."""
        self.wall_time = 0.0
        """Wall-clock seconds spent in the co-simulation over every swim [s]."""
        self._execution = self._start()

    def _start(self) -> Execution:
        execution = Execution.from_scenario(self._scenario, BuiltinLocator(self._fmu_dir), record=False)
        _log_clamping_once()
        self._recorder = execution.add_recorder([f"{FISH}.{name}" for name in MEASURED],
                                                record_every=1, capacity=RECORDED_ROWS)
        self._omega = execution.variable(f"{CPG}.omega")
        self._gait = execution.handles([f"{CPG}.{name}" for name in GAIT_VARIABLES])
        self._fish_handles: dict[str, VariableHandle] = {}
        self._steering = None
        """The NA-CPG's b and h_a, once steered (a HopfCPG has none)."""
        return execution

    @property
    def period(self) -> float:
        """The gait period 2 pi / omega [s]."""
        return 2 * math.pi / self._omega.get()

    @property
    def time(self) -> float:
        """Simulated time since the last restart [s]."""
        return self._execution.time

    def head_geometry(self) -> tuple[float, float]:
        """The head's length and the distance from its centre of mass to joint 1 [m]: what
        :meth:`SwingDefinition.offset` needs."""
        return self.value("head.length"), self.value("head.joint_offset")

    def _gait_values(self, gait: np.ndarray) -> dict[str, float]:
        return {f"{CPG}.{name}": float(value) for name, value in zip(GAIT_VARIABLES, gait)}

    def restart(self, gait: np.ndarray) -> None:
        """Start again from rest on ``gait`` [rad]; after a fatal FMU failure, reload the FMUs."""
        start = {**self._fish_values, **self._gait_values(gait)}
        try:
            self._execution.reset(start)
        except CosimError:
            self._execution.close()
            self._execution = self._start()
            self._execution.reset(start)

    def set_gait(self, gait: np.ndarray) -> None:
        """Change the gait now, mid-swim (the NA-CPG transitions smoothly) [rad]."""
        self._gait.set([float(value) for value in gait])

    def set_steering(self, offset: float, asymmetry: float) -> None:
        """Set the offset ratio b and the asymmetry h_a of every joint now, mid-swim (the
        NA-CPG transitions smoothly); a restart sets them back to the scenario's."""
        if self._steering is None:
            self._steering = self._execution.handles([f"{CPG}.{name}" for name in STEERING_VARIABLES])
        self._steering.set([float(offset)] * 4 + [float(asymmetry)] * 4)

    def swim(self, duration: float) -> None:
        """Swim on for ``duration`` seconds; an FMU failure raises FmuCallError."""
        steps_before, wall_before = self._execution.step_count, self._execution.wall_time
        try:
            self._execution.run_for(duration)
        finally:
            self.simulated_time += ((self._execution.step_count - steps_before)
                                    * self._execution.system.step_size)
            self.wall_time += self._execution.wall_time - wall_before

    def settle_and_record(self, settle: float, periods: int) -> dict[str, np.ndarray]:
        """Swim ``settle`` seconds, then ``periods`` whole gait periods; what :meth:`recorded`
        holds of those periods (from their first sample to their last)."""
        self.swim(settle)
        first = len(self._recorder) - 1
        self.swim(periods * self.period)
        return self.recorded(first)

    def settle_and_measure(self, settle: float, periods: int, swing_point_offset: float = 0.0,
                           swing_frame: str = "world") -> GaitMeasurement:
        """Swim ``settle`` seconds, then measure over ``periods`` whole gait periods."""
        recorded = self.settle_and_record(settle, periods)
        return measure_gait(recorded.pop("time"), recorded, self.period, swing_point_offset,
                            swing_frame)

    def recorded(self, first_row: int = 0) -> dict[str, np.ndarray]:
        """``{"time": ..., "x": ..., ...}`` since the last restart, from ``first_row`` on (copies)."""
        arrays = self._recorder.arrays(since=first_row)
        return {name.removeprefix(f"{FISH}."): values for name, values in arrays.items()}

    def value(self, name: str) -> float:
        """The current value of a fish variable: ``x``, ``theta_1``, ``link_1.length``, ..."""
        handle = self._fish_handles.get(name)
        if handle is None:
            handle = self._fish_handles[name] = self._execution.variable(f"{FISH}.{name}")
        return handle.get()

    def close(self) -> None:
        """Free the FMUs; the swim cannot be used afterwards (a second close does nothing)."""
        if self._execution is not None:
            self._execution.close()
            self._execution = None


class SwimClock:
    """What an env over a :class:`FishSwim` (its ``swim``) has simulated and spent: the
    training's episode log reads both."""

    swim: FishSwim

    @property
    def simulated_time(self) -> float:
        """Seconds simulated by this env, resets included [s]."""
        return self.swim.simulated_time

    @property
    def cosim_wall_time(self) -> float:
        """Wall-clock seconds this env spent in the co-simulation [s]."""
        return self.swim.wall_time
