"""Reinforcement learning over the co-simulation: the ``nacpg/FishSwim-v0`` env and the paper's DQN.

gymnasium 1.4 loads no entry-point plugins, so importing this package registers the env. An
episode is the paper's 30 actions, counted by the ``TimeLimit`` wrapper that ``gym.make`` adds
(``gym.make("nacpg/FishSwim-v0", max_episode_steps=N)`` for another length).
"""

from gymnasium.envs.registration import register

register(id="nacpg/FishSwim-v0", entry_point="nacpg_cosim.rl.env:NacpgFishEnv", max_episode_steps=30)
