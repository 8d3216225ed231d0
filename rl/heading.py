"""``nacpg/FishHeading-v0``: hold a commanded heading at speed by steering the NA-CPG's b and h_a."""

from __future__ import annotations

import logging
import math
import numbers
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from nacpg_cosim.fish import metrics
from nacpg_cosim.heading.metrics import wrap
from nacpg_cosim.orchestration.errors import CosimError
from nacpg_cosim.rl.swim import DEFAULT_SCENARIO, PAPER_INITIAL_GAIT, FishSwim, SwimClock

logger = logging.getLogger(__name__)

ACTIONS = ("no-op", "+b", "-b", "+h_a", "-h_a")
"""What each action does, by number."""
MIRRORED_ACTIONS = (0, 2, 1, 4, 3)
"""The action that does the mirror image of each: a mirrored fish steers with -b and -h_a."""
YAW_RATE_BOUND = 2.0
"""The observed yaw rate is clipped to +/- this [rad/s] (the fish turns at 0.7 rad/s at most)."""
SPEED_BOUND = 1.0
"""The observed speed is clipped to +/- this [m/s] (the fish swims at 0.3 m/s at 1 Hz)."""


class FishHeadingEnv(SwimClock, gym.Env):
    """
    ## Description
    The NA-CPG (NACPG.fmu) drives the four tail joints of the robotic fish (RoboticFish.fmu) at a
    fixed gait, the paper's initial one by default; the agent steers it to a commanded heading
    by changing the offset ratio b and the asymmetry h_a of all four joints (docs/turning.md maps
    what each does). It is rewarded for holding the heading at speed.

    ## Action Space
    `Discrete(5)`:

    | Num | Action | Change |
    |-----|--------|--------|
    | 0 | no-op | nothing |
    | 1, 2 | +b, -b | the offset ratio of every joint by +/- `offset_step` |
    | 3, 4 | +h_a, -h_a | the asymmetry of every joint by +/- `asymmetry_step` |

    b is clipped to +/- `offset_bound`, h_a to +/- `asymmetry_bound`: by default within the
    servos' limits at the initial gait (b = 0.3 and h_a = 0.7 are the last values clamped by
    none, docs/turning.md). Positive b and h_a turn the fish right.

    ## Observation Space
    `Box(5)`, float32:

    | Num | Observation | Min | Max | Type (Unit) |
    |-----|-------------|-----|-----|-------------|
    | 0 | heading error, the command less the heading, in (-pi, pi] | -pi | pi | angle (rad) |
    | 1 | yaw rate, positive turning left | -2 | 2 | angular velocity (rad/s) |
    | 2 | speed along the path | -1 | 1 | velocity (m/s) |
    | 3 | the offset ratio b of every joint | -`offset_bound` | `offset_bound` | 1 |
    | 4 | the asymmetry h_a of every joint | -`asymmetry_bound` | `asymmetry_bound` | 1 |

    Each step swims `step_periods` whole gait periods, over which the heading is averaged (the
    gait's own yaw cancels), and the yaw rate and the speed taken (`fish.metrics`). A heading is
    the fish's psi less the one it held over the reset's last step: commands are relative to the
    course it swims when the episode starts.

    ## Rewards
    `reward = speed / reference_speed - abs(heading error) / error_scale`: 1 on course at the
    straight gait's speed, less for each `error_scale` (30 deg) off course and for the speed
    a turn costs. `reference_speed` is the straight gait's speed along its path, measured as a
    reset swims it at construction.

    ## Starting State
    The fish starts from rest on the gait with b = h_a = 0 and swims `warmup_time` seconds
    straight, then a step, whose heading the episode's headings count from. The commanded
    heading is `options["heading"]` [rad] when `reset` is given one, else drawn uniformly from
    (-pi, pi] with the env's `np_random` (seeded by `reset(seed=...)`).

    ## Episode End
    ### Termination
    None: the fish never ends in a state it cannot leave.
    ### Truncation
    `max_episode_steps` actions were taken (30, as registered, the `TimeLimit` wrapper of
    `gym.make` counting them), or the co-simulation failed: then `info["cosim_error"]` holds the
    error, and the next reset restarts the co-simulation.

    ## Info
    `heading_error` (rad), `heading` (rad, relative to the episode's start), `command` (rad),
    `yaw_rate` (rad/s), `speed` (m/s along the path), `lateral_swing` (the head-frame sway
    V_range, m/s), `offset`, `asymmetry`, `time` (s since the warm-up ended), `action` (its
    meaning, after a step).

    ## Arguments
    | Parameter | Type | Default | Description |
    |-----------|------|---------|-------------|
    | `offset_step` | float | 0.1 | change of b per action |
    | `asymmetry_step` | float | 0.1 | change of h_a per action |
    | `offset_bound` | float | 0.3 | b is kept within +/- this |
    | `asymmetry_bound` | float | 0.7 | h_a is kept within +/- this (below 1) |
    | `gait` | 7 floats | A [10,15,20,25], dphi [30,15,15] deg | the gait steered (rad) |
    | `step_periods` | int | 1 | whole gait periods swum per action |
    | `warmup_time` | float | 5.0 | swim from rest after a reset before the first observation (s) |
    | `error_scale` | float | 30 deg | a heading error of this costs a reward of 1 (rad) |
    | `scenario` | path | scenarios/fish-initial-gait.yaml | the co-simulated system (`cpg`, an NACPG, drives `fish`) |
    | `fmu_dir` | path | None: the per-user cache | where the FMUs are |

    ## Version History
    * v0: the first version.
    """

    metadata = {"render_modes": []}

    def __init__(self, offset_step: float = 0.1, asymmetry_step: float = 0.1, offset_bound: float = 0.3,
                 asymmetry_bound: float = 0.7, gait: tuple[float, ...] = PAPER_INITIAL_GAIT,
                 step_periods: int = 1, warmup_time: float = 5.0, error_scale: float = math.radians(30.0),
                 scenario: str | Path = DEFAULT_SCENARIO, fmu_dir: str | Path | None = None) -> None:
        given = {"offset_step": offset_step, "asymmetry_step": asymmetry_step, "offset_bound": offset_bound,
                 "asymmetry_bound": asymmetry_bound, "step_periods": step_periods, "warmup_time": warmup_time,
                 "error_scale": error_scale}
        valid = {name for name, value in given.items() if not isinstance(value, bool)
                 and isinstance(value, numbers.Real) and math.isfinite(value) and value > 0}
        problems = [f"{name} = {value!r} must be a finite number > 0" for name, value in given.items()
                    if name not in valid]
        if "step_periods" in valid and not isinstance(step_periods, numbers.Integral):
            problems.append(f"step_periods = {step_periods!r} must be a whole number of periods")
        if "offset_bound" in valid and offset_bound > 1:
            problems.append(f"offset_bound = {offset_bound!r}: the NA-CPG takes b in [-1, 1]")
        if "asymmetry_bound" in valid and asymmetry_bound >= 1:
            problems.append(f"asymmetry_bound = {asymmetry_bound!r}: the NA-CPG takes h_a in (-1, 1)")
        if len(gait) != len(PAPER_INITIAL_GAIT):
            problems.append(f"gait needs {len(PAPER_INITIAL_GAIT)} values, got {len(gait)}")
        if problems:
            raise ValueError("; ".join(problems))
        self._steps = np.array([offset_step, asymmetry_step])
        self._bounds = np.array([offset_bound, asymmetry_bound])
        self._gait = np.asarray(gait, dtype=float)
        self._step_periods, self._warmup_time, self._error_scale = int(step_periods), warmup_time, error_scale
        self.action_space = spaces.Discrete(len(ACTIONS))
        high = np.array([math.pi, YAW_RATE_BOUND, SPEED_BOUND, offset_bound, asymmetry_bound], dtype=np.float32)
        self.observation_space = spaces.Box(low=-high, high=high, dtype=np.float32)
        self.swim = FishSwim(scenario, fmu_dir)
        self._steering = np.zeros(2)
        self._command = 0.0
        self._start_heading = 0.0
        self._start_time = 0.0
        self._failure: CosimError | None = None
        self.reference_speed = 1.0
        """The straight gait's speed along its path, as a reset swims it [m/s]."""
        self.reference_speed = self._restart()["speed"]

    @property
    def step_duration(self) -> float:
        """Simulated seconds per step [s]."""
        return self._step_periods * self.swim.period

    @property
    def reset_duration(self) -> float:
        """Simulated seconds per reset: the warm-up, then a step [s]; the episode's time starts after it."""
        return self._warmup_time + self.step_duration

    def _restart(self) -> dict[str, float]:
        """From rest on the gait, straight, for the warm-up and a step: headings count from the
        step's; what it measured, relative to it."""
        self._steering = np.zeros(2)
        self.swim.restart(self._gait)
        self.swim.set_steering(0.0, 0.0)
        self.swim.swim(self._warmup_time)
        self._start_heading = 0.0
        measured = self._measure()
        self._start_heading, self._start_time = measured["heading"], self.swim.time
        return {**measured, "heading": 0.0, "heading_error": wrap(self._command)}

    def _measure(self) -> dict[str, float]:
        """Swim the step's periods; the heading (their mean), the yaw rate and the speed over them."""
        recorded = self.swim.settle_and_record(0.0, self._step_periods)
        time, period = recorded.pop("time"), self.swim.period
        x, y, psi = recorded["x"], recorded["y"], recorded["psi"]
        heading = float(np.mean(np.unwrap(psi))) - self._start_heading
        return {"heading": heading, "heading_error": wrap(self._command - heading),
                "yaw_rate": metrics.mean_yaw_rate(time, psi, period, time[0]),
                "speed": metrics.path_speed(time, x, y, psi, period, time[0]),
                "lateral_swing": metrics.velocity_swing(time, x, y, psi, recorded["vx"], recorded["vy"],
                                                        recorded["r"], period, time[0], "head")}

    def _nothing_measured(self) -> dict[str, float]:
        """What a failed co-simulation measures: no heading, no motion, the whole command as error."""
        return {"heading": 0.0, "heading_error": self._command, "yaw_rate": 0.0, "speed": 0.0,
                "lateral_swing": 0.0}

    def _observe(self, measured: dict[str, float]) -> tuple[np.ndarray, dict]:
        rate = np.clip(measured["yaw_rate"], -YAW_RATE_BOUND, YAW_RATE_BOUND)
        speed = np.clip(measured["speed"], -SPEED_BOUND, SPEED_BOUND)
        observation = np.array([measured["heading_error"], rate, speed, *self._steering], dtype=np.float32)
        info = {**measured, "command": self._command, "offset": float(self._steering[0]),
                "asymmetry": float(self._steering[1]), "time": self.swim.time - self._start_time}
        return observation, info

    def _reward(self, measured: dict[str, float]) -> float:
        return measured["speed"] / self.reference_speed - abs(measured["heading_error"]) / self._error_scale

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and "heading" in options:
            self._command = float(wrap(float(options["heading"])))
        else:
            self._command = float(wrap(self.np_random.uniform(-math.pi, math.pi)))
        self._failure = None
        try:
            measured = self._restart()
        except CosimError as error:  # the first step will end the episode with it
            logger.warning("co-simulation failure during a reset: %s", error)
            self._failure = error
            measured = self._nothing_measured()
        return self._observe(measured)

    def step(self, action):
        action = int(action)
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        if action:
            change = np.zeros(2)
            change[(action - 1) // 2] = self._steps[(action - 1) // 2] * (1 if action % 2 else -1)
            self._steering = np.clip(self._steering + change, -self._bounds, self._bounds)
        try:
            if self._failure is not None:
                raise self._failure
            self.swim.set_steering(*self._steering)
            measured = self._measure()
        except CosimError as error:
            logger.warning("co-simulation failure ends the episode: %s", error)
            observation, info = self._observe(self._nothing_measured())
            return observation, 0.0, False, True, {**info, "cosim_error": str(error), "action": ACTIONS[action]}
        observation, info = self._observe(measured)
        info["action"] = ACTIONS[action]
        return observation, float(self._reward(measured)), False, False, info

    def close(self) -> None:
        self.swim.close()
