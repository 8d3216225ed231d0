"""Reinforcement learning over the co-simulation: the ``nacpg/FishSwim-v1`` env and the paper's DQN.

gymnasium 1.4 loads no entry-point plugins, so importing this package registers the env. An
episode is the paper's 30 actions, counted by the ``TimeLimit`` wrapper that ``gym.make`` adds
(``gym.make("nacpg/FishSwim-v1", max_episode_steps=N)`` for another length). ``v1`` reads the
paper as docs/fig9.md argues (head-frame sway, the paper's scale, the speed floor, the prior
rule); ``v0`` is the same env with the literal reading (:data:`LITERAL_READING`).

Without the ``rl`` extra (gymnasium, torch, SB3) nothing is registered, and ``cpg-rl`` still shows
its help and says what to install (:data:`RL_EXTRA`).
"""

from importlib.util import find_spec

RL_EXTRA = ("gymnasium", "torch", "stable_baselines3")
"""The modules of the ``rl`` extra (``pip install "nacpg-cosim[rl]"``) that the RL code imports."""

LITERAL_READING = {"swing_frame": "world", "swing_scale": 1.0, "speed_floor": 0.0, "prior": False}
"""The env's arguments for the paper read literally (``nacpg/FishSwim-v0``): world-frame V_range
at the centre of mass, a and b on it raw, termination only on a negative speed, every action
taken."""
ENTRY_POINT = "nacpg_cosim.rl.env:NacpgFishEnv"
GAIT_ENV_IDS = ("nacpg/FishSwim-v0", "nacpg/FishSwim-v1")
"""The envs that tune a gait, oldest first: their runs have a best gait, polished and evaluated."""
HEADING_ENV_ID = "nacpg/FishHeading-v0"
"""The env that steers the fish to a commanded heading (:mod:`nacpg_cosim.rl.heading`)."""
ENV_IDS = (*GAIT_ENV_IDS, HEADING_ENV_ID)
"""The registered envs."""


def missing_extra() -> list[str]:
    """The modules of :data:`RL_EXTRA` that are not installed."""
    return [name for name in RL_EXTRA if find_spec(name) is None]


if "gymnasium" not in missing_extra():
    from gymnasium.envs.registration import register

    register(id="nacpg/FishSwim-v1", entry_point=ENTRY_POINT, max_episode_steps=30)
    register(id="nacpg/FishSwim-v0", entry_point=ENTRY_POINT, max_episode_steps=30,
             kwargs=LITERAL_READING)
    register(id=HEADING_ENV_ID, entry_point="nacpg_cosim.rl.heading:FishHeadingEnv", max_episode_steps=30)
