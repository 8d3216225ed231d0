"""``nacpg/FishSwim-v1``: tune the NA-CPG gait of the co-simulated robotic fish (paper section 3.2)."""

from __future__ import annotations

import logging
import math
import numbers
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from nacpg_cosim.orchestration.errors import CosimError
from nacpg_cosim.rl.prior import breaks_prior_more, step_gait
from nacpg_cosim.rl.render import render_pose
from nacpg_cosim.rl.reward import NOT_SWIMMING_PENALTY, PAPER_INITIAL_SWING, SPEED_FLOOR_FRACTION, GaitReward
from nacpg_cosim.rl.swim import (
    DEFAULT_SCENARIO,
    GAIT_VARIABLES,
    PAPER_INITIAL_GAIT,
    FishSwim,
    GaitMeasurement,
    SwimClock,
)

logger = logging.getLogger(__name__)

AMPLITUDES, LAGS = 4, 3
NOOP = 2 * (AMPLITUDES + LAGS)
"""The last action changes nothing."""
SWING_POINT_OFFSET = 0.0
"""V_range is taken at the head's centre of mass [m]."""
SWING_FRAMES = ("head", "world")
SPEED_BOUND = 1.0
"""The observed speed is clipped to +/- this [m/s] (the fish swims at 0.3-0.4 m/s at 1 Hz)."""


def action_meaning(action: int) -> str:
    """``"+A_1"``, ``"-dphi_3"``, ... or ``"no-op"``."""
    if action == NOOP:
        return "no-op"
    return ("+" if action % 2 == 0 else "-") + GAIT_VARIABLES[action // 2]


class NacpgFishEnv(SwimClock, gym.Env):
    """
    ## Description
    The NA-CPG (NACPG.fmu) drives the four tail joints of a planar robotic fish
    (RoboticFish.fmu) at a fixed 1 Hz, co-simulated by the project's orchestrator. Each action
    nudges one of the seven CPG parameters; the fish then swims on, and the agent is rewarded for
    a fast swim with a small lateral head swing, as in section 3.2 of the NA-CPG paper.

    ## Action Space
    `Discrete(15)`; the step sizes are the `amplitude_step` and `lag_step` arguments.

    | Num | Action | Change |
    |-----|--------|--------|
    | 0, 1 | +A_1, -A_1 | amplitude of joint 1 by +/- `amplitude_step` |
    | 2-7 | +/- A_2, A_3, A_4 | the same for joints 2-4 |
    | 8, 9 | +dphi_1, -dphi_1 | lag of joint 2 behind joint 1 by +/- `lag_step` |
    | 10-13 | +/- dphi_2, dphi_3 | the same for the other two lags |
    | 14 | no-op | nothing |

    Every parameter is clipped to [`parameter_low`, `parameter_high`] ([0, 60] deg). With
    `prior` (the default), an action that would break the paper's prior knowledge, "the
    amplitude of each joint increases from front to back and the phase differences between
    the joints are positive" (A_1 <= A_2 <= A_3 <= A_4, every dphi >= 0), leaves the gait
    unchanged: it is not clipped to a gait that keeps the rule, as that would move another
    parameter, or none, while the action looks taken (`nacpg_cosim.rl.prior.step_gait`).

    ## Observation Space
    `Box(8)`, float32:

    | Num | Observation | Min | Max | Type (Unit) |
    |-----|-------------|-----|-----|-------------|
    | 0-3 | amplitudes A_1..A_4 | 0 | 60 | angle (deg) |
    | 4-6 | lags dphi_1..dphi_3 | 0 | 60 | angle (deg) |
    | 7 | mean speed Vx along the mean path, over whole periods | -1 | 1 | velocity (m/s) |

    Each step applies the new parameters, swims `settle_time` seconds, then measures over
    `measure_periods` whole gait periods. A backwards swim has a negative speed.

    ## Rewards
    `reward = speed_weight * Vx^2 - swing_weight * swing_scale * V_range` (paper eq. 18,
    a = 200, b = 100; `nacpg_cosim.rl.reward.GaitReward`), with V_range the peak-to-peak lateral
    velocity of a head point over the same periods, in `swing_frame`, at `swing_point_offset`
    ahead of the head's centre of mass (`fish.metrics.velocity_swing`). `info["reward_speed"]`
    and `info["reward_swing"]` hold the two terms. A speed below `min_speed` instead gives
    `-negative_speed_penalty` and ends the episode (the paper's rule); a speed below
    `speed_floor` gives the same penalty without ending it.

    **The defaults are an interpretation of the paper**, which does not say where on the head,
    nor in which frame, V_range is measured, and whose a and b were found "after several
    attempts" for its own fish. On this fish the reading decides what the reward prefers
    (docs/fig9.md maps it):

    * `swing_frame="head"`, `swing_point_offset=0`: the sway across the head's own axis at its
      centre of mass, what an IMU fixed to the head measures; the paper's online agent works
      "through the sensor data". The world frame (perpendicular to the mean path, as a camera
      above the tank sees it) is `swing_frame="world"`.
    * `swing_scale=None`: the paper's scale, 0.24 m/s / V_range of `reference_parameters` (the
      paper's initial gait) as this env measures it on its fish at construction (one reset's
      swim), so that the initial gait's swing costs the paper's 24, as it did for the paper's
      fish (0.30 m/s, V_range 0.24 m/s). It uses only the paper's two initial figures, nothing
      of its result. Raw: `swing_scale=1`. The reference stays the paper's initial gait when
      `initial_parameters` starts elsewhere (online tuning from a trained gait), and is
      measured on `fish_values`' fish: each fish against its own initial gait.
    * `speed_floor=None`: half the reference gait's speed. At the paper's scale the initial
      gait scores about `200 V0^2 - 24 < 0`, below a fish that stops (it drifts at nearly
      0 m/s, of either sign, which the paper's "negative speed" rule does not always catch);
      the floor makes not swimming never beat swimming. It does not end the episode: with the reset to the best gait, an
      agent whose best gait sits near the floor would spend its episodes one action each.
      The literal reading has no floor (`speed_floor=0`).
    * `prior=True`: the paper's prior knowledge, above.

    With these, the searches of docs/fig9.md end faster and with far less head sway, the
    paper's direction; the literal reading (`nacpg/FishSwim-v0`) ends at large amplitudes that
    swim faster and swing more.

    ## Starting State
    The fish starts from rest on `options["parameters"]` (rad) when `reset` is given them, else
    on `initial_parameters`: a reset is a function of its options alone (the env keeps no
    memory across episodes, and draws nothing at random). The paper's reset, on the best gait
    measured so far, is the optimizer's memory: :class:`nacpg_cosim.rl.wrappers.ResetToBestGait` passes it
    as these options. It swims `warmup_time` seconds, then the first speed is measured like a
    step's. The co-simulation restarts by fmi2Reset: the FMUs are neither extracted nor
    instantiated again.

    ## Episode End
    ### Termination
    The measured speed is below `min_speed` (0: the fish swims backwards).
    ### Truncation
    `max_episode_steps` actions were taken (30, as registered; the `TimeLimit` wrapper of
    `gym.make` counts them), or the co-simulation failed: then
    `info["cosim_error"]` holds the error, and :attr:`cosim_failures` counts it. The next reset
    restarts the co-simulation (reloading the FMUs if one failed fatally). A failure during a
    reset's warm-up puts `cosim_error` in the reset's info, and the first step ends the episode
    with it.

    ## Info
    `speed` (m/s), `lateral_swing` (V_range, m/s), `parameters` (rad), `parameters_deg`,
    `reward_speed`, `reward_swing`, `too_slow` (the speed was below `min_speed`, the reward is
    the penalty: below `speed_floor` or `min_speed`), `refused` (the prior rule left the gait
    unchanged), `simulated_time` (s of this step), `action` (its meaning); after a reset,
    `reward` too (of the first measurement); `cosim_wall_time` (s of this step) if
    `report_wall_time`.

    ## Arguments
    | Parameter | Type | Default | Description |
    |-----------|------|---------|-------------|
    | `amplitude_step` | float | 5 deg | change of an amplitude per action (rad) |
    | `lag_step` | float | 5 deg | change of a phase lag per action (rad) |
    | `parameter_low`, `parameter_high` | float | 0, 60 deg | the clip range of every parameter (rad) |
    | `initial_parameters` | 7 floats | A [10,15,20,25], dphi [30,15,15] deg | the paper's initial gait (rad) |
    | `settle_time` | float | 2.0 | swim after each change before measuring (s) |
    | `measure_periods` | int | 2 | whole gait periods measured per step |
    | `warmup_time` | float | 5.0 | swim from rest after a reset before measuring (s) |
    | `speed_weight` | float | 200 | a (s^2/m^2) |
    | `swing_weight` | float | 100 | b (s/m) |
    | `swing_frame` | str | `"head"` | V_range across the head's axis (an IMU's) or the mean path (`"world"`) |
    | `swing_point_offset` | float | 0.0 | where on the head's axis V_range is taken, ahead of its centre of mass (m) |
    | `swing_scale` | float or None | None | multiplies V_range; None: 0.24 m/s / reference V_range; 1: raw |
    | `speed_floor` | float or None | None | slower scores the penalty (m/s); None: half the reference speed |
    | `min_speed` | float | 0.0 | a speed below this terminates, with the penalty (m/s) |
    | `negative_speed_penalty` | float | 100 | the reward is minus this on termination |
    | `reference_parameters` | 7 floats | the initial gait | the reference, swum as a reset at construction (rad) |
    | `prior` | bool | True | refuse an action that breaks A_1 <= ... <= A_4, dphi >= 0 |
    | `fish_values` | dict | {} | start values of the fish, SI, e.g. `{"head.mass": 1.69}` |
    | `scenario` | path | scenarios/fish-initial-gait.yaml | the co-simulated system (`cpg` drives `fish`) |
    | `fmu_dir` | path | None: the per-user cache | where the FMUs are (`nacpg_cosim.components.build.cache_dir()`) |
    | `report_wall_time` | bool | False | put `cosim_wall_time` in the info |
    | `render_mode` | str | None | `"rgb_array"` |

    `gym.make` also takes `max_episode_steps` (30). Wall time differs between two runs of the
    same steps, so it is in the info only on request: by default two resets with one seed and
    the same actions give equal observations, rewards and infos (both env checkers verify it).

    The defaults of the times: from rest the fish reaches 95 % of its speed in 3 s and 99.5 %
    in 5 s (hence `warmup_time`); after a change of a few degrees the speed relaxes with a time
    constant of about 1.2 s, so 2 s of settling leave a fifth of the (small) change, and two
    periods average out the in-period wiggle. A step costs 4 simulated seconds, about 12 ms.

    ## Version History
    * v1: the defaults read the paper as above (head-frame sway at the centre of mass, the
      paper's scale, the speed floor, the prior rule); `fish_values`, `refused` in the info.
    * v0: the paper read literally, still registered with :data:`nacpg_cosim.rl.LITERAL_READING`: world-frame
      V_range at the centre of mass, raw, termination on a negative speed, every action taken.
      The time limit is the registration's `max_episode_steps`, and the best-gait reset moved to
      :class:`nacpg_cosim.rl.wrappers.ResetToBestGait`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, amplitude_step: float = math.radians(5.0), lag_step: float = math.radians(5.0),
                 parameter_low: float = 0.0, parameter_high: float = math.radians(60.0),
                 initial_parameters: tuple[float, ...] = PAPER_INITIAL_GAIT,
                 settle_time: float = 2.0, measure_periods: int = 2, warmup_time: float = 5.0,
                 speed_weight: float = 200.0, swing_weight: float = 100.0,
                 swing_frame: str = "head", swing_point_offset: float = SWING_POINT_OFFSET,
                 swing_scale: float | None = None, speed_floor: float | None = None,
                 min_speed: float = 0.0, negative_speed_penalty: float = NOT_SWIMMING_PENALTY,
                 reference_parameters: tuple[float, ...] = PAPER_INITIAL_GAIT, prior: bool = True,
                 fish_values: dict[str, float] | None = None,
                 scenario: str | Path = DEFAULT_SCENARIO,
                 fmu_dir: str | Path | None = None, report_wall_time: bool = False,
                 render_mode: str | None = None) -> None:
        given = {"parameter_low": parameter_low, "parameter_high": parameter_high, "settle_time": settle_time,
                 "warmup_time": warmup_time, "measure_periods": measure_periods,
                 "amplitude_step": amplitude_step, "lag_step": lag_step}
        problems = []  # every one at once: JSON from the command line may hold anything
        finite = {name: value for name, value in given.items()
                  if not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)}
        problems += [f"{name} = {value!r} is not a finite number" for name, value in given.items()
                     if name not in finite]
        if {"parameter_low", "parameter_high"} <= finite.keys() and not 0 <= parameter_low < parameter_high:
            problems.append(f"need 0 <= parameter_low < parameter_high, got {parameter_low!r}, "
                            f"{parameter_high!r}")
        for name, gait in (("initial_parameters", initial_parameters),
                           ("reference_parameters", reference_parameters)):
            if len(gait) != len(GAIT_VARIABLES):
                problems.append(f"{name} needs {len(GAIT_VARIABLES)} values, got {len(gait)}")
        problems += [f"{name} = {finite[name]!r} must be > 0" for name in
                     ("settle_time", "warmup_time", "measure_periods", "amplitude_step", "lag_step")
                     if name in finite and not finite[name] > 0]
        if swing_frame not in SWING_FRAMES:
            problems.append(f"swing_frame = {swing_frame!r}: expected one of {SWING_FRAMES}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            problems.append(f"render_mode = {render_mode!r}: expected one of {self.metadata['render_modes']}")
        if problems:
            raise ValueError("; ".join(problems))
        self._steps = np.array([amplitude_step] * AMPLITUDES + [lag_step] * LAGS)
        self._low, self._high = parameter_low, parameter_high
        self._initial = self._clip(np.asarray(initial_parameters, dtype=float))
        self._settle_time, self._measure_periods = settle_time, measure_periods
        self._warmup_time = warmup_time
        self._swing_frame, self._swing_point_offset = swing_frame, swing_point_offset
        self._prior = prior
        self._report_wall_time = report_wall_time
        self.render_mode = render_mode

        self.action_space = spaces.Discrete(NOOP + 1)
        low_deg, high_deg = math.degrees(parameter_low), math.degrees(parameter_high)
        self.observation_space = spaces.Box(
            low=np.array([low_deg] * len(GAIT_VARIABLES) + [-SPEED_BOUND], dtype=np.float32),
            high=np.array([high_deg] * len(GAIT_VARIABLES) + [SPEED_BOUND], dtype=np.float32),
            dtype=np.float32)

        self.swim = FishSwim(scenario, fmu_dir, fish_values)
        self.cosim_failures = 0
        """Episodes ended by a co-simulation failure."""
        self.reference_measurement: GaitMeasurement | None = None
        """What ``reference_parameters`` measured, when the scale or the floor needed it."""
        if swing_scale is None or speed_floor is None:
            self.reference_measurement = self._measure_reference(
                np.asarray(reference_parameters, dtype=float))
        self.reward_function = self._reward_function(
            speed_weight, swing_weight, swing_scale, speed_floor, negative_speed_penalty)
        """The :class:`~nacpg_cosim.rl.reward.GaitReward` of the speed and V_range measured."""
        self._min_speed = min_speed
        self._parameters = self._initial.copy()
        self._measurement = GaitMeasurement(0.0, 0.0)
        self._reset_failure: CosimError | None = None

    def _measure_reference(self, gait: np.ndarray) -> GaitMeasurement:
        """Swim ``gait`` from rest as a reset does; refuse a fish that does not swim it."""
        self.swim.restart(self._clip(gait))
        measurement = self.swim.settle_and_measure(self._warmup_time, self._measure_periods,
                                                   self._swing_point_offset, self._swing_frame)
        if not (measurement.speed > 0 and measurement.lateral_swing > 0):
            raise ValueError(f"reference_parameters swim at {measurement.speed!r} m/s with V_range "
                             f"{measurement.lateral_swing!r} m/s: the paper's scale and the speed "
                             "floor need a gait that swims forward and sways; give swing_scale and "
                             "speed_floor instead")
        return measurement

    def _reward_function(self, speed_weight: float, swing_weight: float, swing_scale: float | None,
                         speed_floor: float | None, penalty: float) -> GaitReward:
        reference = self.reference_measurement
        if swing_scale is None:
            swing_scale = PAPER_INITIAL_SWING / reference.lateral_swing
        if speed_floor is None:
            speed_floor = SPEED_FLOOR_FRACTION * reference.speed
        return GaitReward(speed_weight, swing_weight, swing_scale, speed_floor, penalty)

    @property
    def initial_parameters(self) -> np.ndarray:
        """[rad]"""
        return self._initial.copy()

    @property
    def swing_frame(self) -> str:
        """Where the reward's V_range is read: ``"head"`` or ``"world"``."""
        return self._swing_frame

    @property
    def swing_point_offset(self) -> float:
        """Where on the head's axis, ahead of its centre of mass [m]."""
        return self._swing_point_offset

    @property
    def prior(self) -> bool:
        """Whether actions keep the paper's prior rule (``nacpg_cosim.rl.prior``)."""
        return self._prior

    @property
    def parameter_bounds(self) -> tuple[float, float]:
        """The clip range of every parameter [rad]."""
        return self._low, self._high

    @property
    def step_duration(self) -> float:
        """Simulated seconds per step: settling, then the measured periods [s]."""
        return self._settle_time + self._measure_periods * self.swim.period

    @property
    def reset_duration(self) -> float:
        """Simulated seconds per reset: the warm-up, then the measured periods [s]."""
        return self._warmup_time + self._measure_periods * self.swim.period

    # --- the MDP -----------------------------------------------------------------------------
    def _clip(self, parameters: np.ndarray) -> np.ndarray:
        return np.clip(parameters, self._low, self._high)

    def _observation(self) -> np.ndarray:
        speed = np.clip(self._measurement.speed, -SPEED_BOUND, SPEED_BOUND)
        return np.append(np.degrees(self._parameters), speed).astype(np.float32)

    def _get_rew(self, measurement: GaitMeasurement) -> tuple[float, dict[str, float]]:
        reward_speed, reward_swing = map(float, self.reward_function.terms(
            measurement.speed, measurement.lateral_swing))
        return reward_speed + reward_swing, {"reward_speed": reward_speed,
                                             "reward_swing": reward_swing}

    def _info(self, reward_info: dict[str, float], too_slow: bool, wall: float,
              simulated: float) -> dict:
        info = {"speed": self._measurement.speed, "lateral_swing": self._measurement.lateral_swing,
                "parameters": self._parameters.copy(),
                "parameters_deg": np.degrees(self._parameters), **reward_info,
                "too_slow": too_slow, "simulated_time": simulated}
        if self._report_wall_time:
            info["cosim_wall_time"] = wall
        return info

    def _measure(self, settle: float) -> tuple[float, bool, dict]:
        """Settle, measure and reward: (reward, terminated, info)."""
        wall, simulated = self.swim.wall_time, self.swim.simulated_time
        self._measurement = self.swim.settle_and_measure(settle, self._measure_periods,
                                                         self._swing_point_offset, self._swing_frame)
        reward, reward_info = self._get_rew(self._measurement)
        terminated = self._measurement.speed < self._min_speed
        too_slow = terminated or not self.reward_function.swims(self._measurement.speed)
        if too_slow:
            reward = -self.reward_function.penalty
        return reward, terminated, self._info(reward_info, too_slow, self.swim.wall_time - wall,
                                              self.swim.simulated_time - simulated)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "parameters" in options:
            start = np.asarray(options["parameters"], dtype=float)
        else:
            start = self._initial
        self._parameters = self._clip(start.copy())
        self._reset_failure = None
        wall, simulated = self.swim.wall_time, self.swim.simulated_time
        try:
            self.swim.restart(self._parameters)
            reward, _, info = self._measure(self._warmup_time)
        except CosimError as error:  # the first step will end the episode with it
            logger.warning("co-simulation failure during a reset: %s", error)
            self._reset_failure = error
            self._measurement = GaitMeasurement(0.0, 0.0)
            reward, info = 0.0, self._failure_info(error, wall, simulated)
        info["reward"] = reward
        return self._observation(), info

    def _failure_info(self, error: CosimError, wall: float, simulated: float) -> dict:
        info = self._info({"reward_speed": 0.0, "reward_swing": 0.0}, False,
                          self.swim.wall_time - wall, self.swim.simulated_time - simulated)
        info["cosim_error"] = str(error)
        return info

    def action_gait(self, action: int, gait: np.ndarray) -> tuple[np.ndarray, bool]:
        """The gait ``action`` makes of ``gait`` [rad] (clipped to the bounds), and whether the
        prior rule refused it (then ``gait`` unchanged); nothing is swum."""
        gait = np.asarray(gait, dtype=float)
        if action == NOOP:
            return gait.copy(), False
        index, sign = action // 2, 1.0 if action % 2 == 0 else -1.0
        change = sign * self._steps[index]
        free = step_gait(gait, index, change, self._low, self._high, prior=False)
        if self._prior and breaks_prior_more(free, gait):
            return gait.copy(), True
        return free, False

    def _stepped(self, action: int) -> tuple[np.ndarray, bool]:
        """The gait after ``action``, and whether the prior rule refused it."""
        return self.action_gait(action, self._parameters)

    def moves_gait(self, action: int) -> bool:
        """Whether ``action`` would change the gait now (it is not the no-op, not clipped away
        at a bound, not refused by the prior rule)."""
        return not np.array_equal(self._stepped(int(action))[0], self._parameters)

    def step(self, action):
        action = int(action)
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        self._parameters, refused = self._stepped(action)
        wall, simulated = self.swim.wall_time, self.swim.simulated_time
        try:
            if self._reset_failure is not None:
                raise self._reset_failure
            self.swim.set_gait(self._parameters)
            reward, terminated, info = self._measure(self._settle_time)
        except CosimError as error:
            self.cosim_failures += 1
            logger.warning("co-simulation failure %d ends the episode: %s",
                           self.cosim_failures, error)
            info = self._failure_info(error, wall, simulated)
            info.update(action=action_meaning(action), refused=refused)
            return self._observation(), 0.0, False, True, info
        info.update(action=action_meaning(action), refused=refused)
        # truncation=False as the time limit is handled by the TimeLimit wrapper
        return self._observation(), float(reward), terminated, False, info

    # --- rendering and lifetime --------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("You are calling render method without specifying any render mode. "
                            'You can specify the render_mode at initialization, e.g. '
                            'gym.make("nacpg/FishSwim-v1", render_mode="rgb_array")')
            return None
        return render_pose(self.swim, self._parameters, self._measurement, self.swing_frame)

    def close(self) -> None:
        self.swim.close()
