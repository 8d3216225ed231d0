"""The optimizer's memory around ``nacpg/FishSwim-v1``: the paper's reset to the best gait."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from nacpg_cosim.rl.swim import GaitMeasurement


class ResetToBestGait(gym.Wrapper):
    """Start every episode from rest on the best gait measured so far (the paper's reset).

    Every measurement the episode goes on from counts: a reset's, and a step's unless it
    terminated (too slow) or failed (``info["cosim_error"]``). A reset without
    ``options["parameters"]`` is given the best as those options, so the env itself stays a
    function of the seed and the options. The memory lasts as long as the wrapper: a seeded
    reset keeps it (SB3 seeds the first reset of a resumed run too), and
    :meth:`remember_best` sets it, to resume a run or to share the best of several envs.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.best_parameters: np.ndarray | None = None
        """The gait of the highest reward measured so far [rad]."""
        self.best_reward = -math.inf
        self.best_measurement: GaitMeasurement | None = None
        """Its speed and V_range."""

    def remember_best(self, parameters: np.ndarray, reward: float,
                      measurement: GaitMeasurement) -> None:
        """Take ``parameters`` [rad] as the best so far, with its reward and measurement."""
        self.best_parameters = np.asarray(parameters, dtype=float).copy()
        self.best_reward, self.best_measurement = reward, measurement

    def _consider(self, reward: float, info: dict) -> None:
        if "cosim_error" not in info and not info["too_slow"] and reward > self.best_reward:
            self.remember_best(info["parameters"], reward,
                               GaitMeasurement(info["speed"], info["lateral_swing"]))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if self.best_parameters is not None and not (options and "parameters" in options):
            options = {**(options or {}), "parameters": self.best_parameters}
        observation, info = self.env.reset(seed=seed, options=options)
        self._consider(info["reward"], info)
        return observation, info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._consider(reward, info)
        return observation, reward, terminated, truncated, info
