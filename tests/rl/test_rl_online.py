"""Online tuning that learns as the fish swims (``cpg-rl optimize --gradient-steps``): the swim's
transitions join the training's replay buffer, the network moves, the run's checkpoint does not."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st
from rl_fixtures import TINY_ENV
from stable_baselines3 import DQN
from stable_baselines3.common.logger import configure

from nacpg_cosim.rl import cli
from nacpg_cosim.rl.checkpoint import CHECKPOINT
from nacpg_cosim.rl.config import RunError, TrainConfig
from nacpg_cosim.rl.factory import make_env
from nacpg_cosim.rl.online import learn_online, optimize_online, trained_agent
from nacpg_cosim.rl.train import train

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def trained_run(fmu_dir, tmp_path_factory):
    config = TrainConfig(episodes=3, learning_starts=3, target_update_interval=4, checkpoint_every=3,
                         env_kwargs={**TINY_ENV, "fmu_dir": str(fmu_dir)})
    return train(config, tmp_path_factory.mktemp("run")).run_dir


@pytest.fixture(name="trained_agent")
def trained_agent_fixture(trained_run):
    """The run's agent and replay buffer, loaded as optimize loads them."""
    config = TrainConfig.load(trained_run / "config.json")
    env = make_env(config.env_kwargs, env_id=config.env_id)
    try:
        model = trained_agent(config, trained_run / CHECKPOINT, env, replay_buffer=True)
        model.set_logger(configure(None, []))
        yield model
    finally:
        env.close()


def weights(network: torch.nn.Module) -> np.ndarray:
    return np.concatenate([p.detach().numpy().ravel() for p in network.parameters()])


def test_a_transition_joins_the_buffer_and_moves_the_network(trained_agent):
    model = trained_agent
    buffer = model.replay_buffer
    stored, updates = buffer.pos, model._n_updates
    before, target_before = weights(model.q_net), weights(model.q_net_target)
    observation = buffer.observations[0, 0]
    learn_online(model, observation, 3, 12.5, buffer.next_observations[0, 0], False, gradient_steps=2)
    assert buffer.pos == stored + 1  # 9 transitions of training, then the swim's
    assert buffer.rewards[stored, 0] == 12.5 and buffer.actions[stored, 0, 0] == 3
    np.testing.assert_array_equal(buffer.observations[stored, 0], observation)
    assert model._n_updates == updates + 2
    assert np.abs(weights(model.q_net) - before).max() > 1e-6
    # 9 training steps + 1: the target network is copied at the 12th, as training would
    np.testing.assert_array_equal(weights(model.q_net_target), target_before)
    for _ in range(2):
        learn_online(model, observation, 3, 12.5, observation, False, gradient_steps=1)
    np.testing.assert_array_equal(weights(model.q_net_target), weights(model.q_net))


def test_a_buffer_of_two_envs_takes_the_transition_in_both_columns(trained_agent):
    """As a run of ``n_envs = 2`` leaves it: a row holds a transition of each env."""
    model = trained_agent
    buffer = model.replay_buffer
    buffer.n_envs = 2
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        setattr(buffer, name, np.repeat(getattr(buffer, name), 2, axis=1))
    stored = buffer.pos
    learn_online(model, buffer.observations[0, 0], 5, -3.0, buffer.observations[1, 0], True, 1)
    assert list(buffer.actions[stored, :, 0]) == [5, 5] and list(buffer.dones[stored]) == [1, 1]


def test_optimize_learns_from_its_swim_and_leaves_the_checkpoint_as_it_was(trained_run):
    checkpoint = (trained_run / CHECKPOINT / "model.zip").read_bytes()
    fixed = optimize_online(trained_run, 4, gradient_steps=0)
    assert not (trained_run / "optimize_model.zip").exists()
    learning = optimize_online(trained_run, 4, gradient_steps=1)
    assert (trained_run / CHECKPOINT / "model.zip").read_bytes() == checkpoint
    assert [row["action"] for row in learning][0] == [row["action"] for row in fixed][0] == "start"
    trained, learned = (DQN.load(path, device="cpu") for path in
                        (trained_run / CHECKPOINT / "model.zip", trained_run / "optimize_model.zip"))
    assert learned._n_updates == trained._n_updates + 4
    assert np.abs(weights(learned.q_net) - weights(trained.q_net)).max() > 1e-6


def test_a_negative_number_of_gradient_steps_is_refused(trained_run):
    with pytest.raises(RunError, match="gradient_steps = -1 must be >= 0"):
        optimize_online(trained_run, 4, gradient_steps=-1)


@given(steps=st.integers(min_value=-10**6, max_value=10**6))
def test_the_gradient_steps_option_takes_any_non_negative_integer(steps):
    parser = cli.build_parser()
    argv = ["optimize", "--agent", "run", "--gradient-steps", str(steps)]
    if steps >= 0:
        assert parser.parse_args(argv).gradient_steps == steps
    else:
        with pytest.raises(SystemExit):
            parser.parse_args(argv)


def test_cpg_rl_optimize_learns_only_when_asked(trained_run, capsys):
    assert cli.main(["optimize", "--agent", str(trained_run), "--actions", "3", "--gradient-steps", "2"]) == 0
    learned = DQN.load(trained_run / "optimize_model.zip", device="cpu")
    trained = DQN.load(trained_run / CHECKPOINT / "model.zip", device="cpu")
    assert learned._n_updates == trained._n_updates + 3 * 2
    assert cli.main(["optimize", "--agent", str(trained_run), "--actions", "3"]) == 0  # default: as trained
    assert not (trained_run / "optimize_model.zip").exists()
    assert "3 actions" in capsys.readouterr().out
