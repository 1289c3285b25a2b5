"""Agent identity for shared parameters: the encoding, the parallel wrapper and the trained seats."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.rl.identity import IdentityParallel, with_identity
from baselines.rl.marl import MarlConfig, intent_observations, parallel_game, sb3_population
from imitation_env import imitation_game_v0
from imitation_env.flat import FlatSeatsParallel
from imitation_env.imitation_game_v0 import Phase

T = 10


def test_identity_is_the_one_hot_of_the_agent_index():
    flat = np.arange(4, dtype=np.float64)
    out = with_identity(flat, 2, 5)
    assert out.dtype == np.float32
    assert out.shape == (9,)
    np.testing.assert_array_equal(out[:4], flat)
    np.testing.assert_array_equal(out[4:], [0, 0, 1, 0, 0])
    for bad in (-1, 5):
        with pytest.raises(ValueError, match=r"agent index must be in \[0, 4\]"):
            with_identity(flat, bad, 5)
    for bad in (1.0, True):
        with pytest.raises(TypeError, match="agent index must be an integer"):
            with_identity(flat, bad, 5)


def test_the_wrapper_appends_each_agents_identity_and_nothing_else_changes():
    def game():
        return FlatSeatsParallel(
            imitation_game_v0.parallel_env(num_agents=3, num_games=4, intents=2)
        )

    plain, marked = game(), IdentityParallel(game())
    assert marked.observation_space("agent_1").shape == (
        plain.observation_space("agent_1").shape[0] + 3,
    )
    before, _ = plain.reset(seed=5)
    after, _ = marked.reset(seed=5)
    while plain.agents:
        for i, agent in enumerate(marked.possible_agents):
            assert after[agent] in marked.observation_space(agent)
            np.testing.assert_array_equal(after[agent][:-3], before[agent])
            np.testing.assert_array_equal(after[agent][-3:], np.eye(3)[i])
        actions = {a: np.zeros(7, dtype=np.float32) for a in plain.agents}
        before, *_ = plain.step(actions)
        after, *_ = marked.step(actions)
    assert not marked.agents
    with pytest.raises(ValueError, match="flat Box"):
        IdentityParallel(imitation_game_v0.parallel_env())


def test_training_games_and_the_intent_fit_read_the_intent_before_the_identity():
    config = MarlConfig(num_agents=3, intents=4, num_samples=T, num_games=6, identity=True)
    env = parallel_game(config)
    observations, _ = env.reset(seed=0)
    assert observations["agent_2"].shape == (14 + 3 * T + 4 + 3,)
    with_ids, intents = intent_observations(config)
    without, same_intents = intent_observations(MarlConfig(**{**vars(config), "identity": False}))
    np.testing.assert_array_equal(intents, same_intents)
    assert set(intents.tolist()) == {-1, 0, 1, 2, 3}
    np.testing.assert_array_equal(with_ids[:, :-3], without)
    demonstrating = with_ids[:, Phase.DEMONSTRATE] == 1.0
    np.testing.assert_array_equal(
        np.argmax(with_ids[demonstrating, -7:-3], axis=1), intents[demonstrating]
    )
    with pytest.raises(TypeError, match="identity"):
        MarlConfig(identity=1)


def test_each_trained_seat_tells_the_shared_model_whose_turn_it_is():
    seen = []

    class Model:  # the one method of an SB3 model that sb3_population calls
        def predict(self, observation, deterministic):
            seen.append(observation)
            return np.zeros(7, dtype=np.float32), None

    config = MarlConfig(library="sb3", num_agents=3, intents=2, num_samples=T, identity=True)
    seats = sb3_population(Model(), config)
    for i, seat in enumerate(seats.values()):
        seat.actor(np.ones(5, dtype=np.float32))
        np.testing.assert_array_equal(seen[-1], [1, 1, 1, 1, 1, *np.eye(3)[i]])
    plain = sb3_population(Model(), MarlConfig(**{**vars(config), "identity": False}))
    plain["agent_1"].actor(np.ones(5, dtype=np.float32))
    np.testing.assert_array_equal(seen[-1], np.ones(5))


def test_a_torchrl_seat_appends_its_identity_before_the_actor_reads_it():
    pytest.importorskip("torchrl")
    from baselines.rl.marl import build_modules, population

    config = MarlConfig(num_agents=3, intents=2, num_samples=T, num_games=2, identity=True)
    observations, _ = intent_observations(config)
    actor, _ = build_modules(config, observations.shape[1])
    seats = population(actor, config)
    # the observation an AEC seat gives: the flat encoding with the intent, no identity; the same
    # observation gives each seat's own action
    actions = [seat.actor(observations[0, :-3]) for seat in seats.values()]
    assert all(a.shape == (7,) for a in actions)
    assert not np.array_equal(actions[0], actions[1])
    with pytest.raises(RuntimeError):
        population(actor, MarlConfig(**{**vars(config), "identity": False}))["agent_0"].actor(
            observations[0, :-3]
        )


@pytest.mark.slow
def test_a_short_sb3_training_with_identity_saves_loads_and_plays_the_same_games(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("supersuit")
    from stable_baselines3 import PPO

    from baselines.reproduction.population import measure
    from baselines.rl.marl import train_sb3

    config = MarlConfig(
        library="sb3", num_agents=3, frames=4_096, intents=4, intent_init=True, identity=True,
        similarity=1.0, num_samples=T, initial_scale=0.05,
    )  # fmt: skip
    model, stats = train_sb3(config, chunk=4_096)
    assert model.observation_space.shape == (14 + 3 * T + 4 + 3,)
    assert stats["intent_fit_residual"] < 0.02
    learned = measure(sb3_population(model, config), 1000, 60, last=30, num_samples=T)
    model.save(tmp_path / "model")
    loaded = sb3_population(PPO.load(tmp_path / "model", device="cpu"), config)
    again = measure(loaded, 1000, 60, last=30, num_samples=T)
    assert again["bits"] == learned["bits"]
    assert again["motions"] == learned["motions"]
