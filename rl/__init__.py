"""Reinforcement learning over the co-simulation: the ``nacpg/FishSwim-v0`` env and the paper's DQN.

gymnasium 1.4 loads no entry-point plugins, so importing this package registers the env.
"""

from gymnasium.envs.registration import register

register(id="nacpg/FishSwim-v0", entry_point="nacpg_cosim.rl.env:NacpgFishEnv")
