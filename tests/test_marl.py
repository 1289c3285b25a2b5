"""MARL baselines on the discrimination task: configuration, shaping, training, loading, playing."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.agents.learners import make_learner
from baselines.agents.random_policy import RandomPolicy
from baselines.agents.rollout import rollout
from baselines.reproduction.population import measure
from baselines.rl.marl import MarlConfig, parallel_game


@pytest.mark.parametrize(
    "kwargs",
    [
        {"critic": "qmix"},
        {"library": "rllib"},
        {"library": "sb3", "critic": "mappo"},
        {"library": "sb3", "shared": False},
        {"agents": 1},
        {"frames": 0},
        {"similarity": -1.0},
        {"frames_per_batch": 1000, "minibatch": 300},
    ],
)
def test_config_rejects_what_it_cannot_train(kwargs):
    with pytest.raises(ValueError, match=r"\w"):
        MarlConfig(**kwargs)


def test_similarity_bonus_subtracts_the_weighted_distance_from_both_players():
    def rewards(weight):
        env = parallel_game(MarlConfig(similarity=weight, games_per_episode=3, num_samples=10))
        env.reset(seed=0)
        out = []
        while env.agents:
            _, reward, _, _, infos = env.step({a: np.zeros(7, np.float32) for a in env.agents})
            info = next((i for i in infos.values() if i), None)
            out.append((dict(reward), info))
        return out, env.totals

    plain, _ = rewards(0.0)
    shaped, totals = rewards(2.0)
    assert totals["games"] == 3
    for (r0, info), (r1, _) in zip(plain, shaped, strict=True):
        for agent in r0:
            players = info is not None and agent in (info["initiator"], info["imitator"])
            expected = r0[agent] - (2.0 * info["distance"] if players else 0.0)
            assert r1[agent] == pytest.approx(expected)


@pytest.mark.slow
def test_short_sb3_ippo_beats_random_on_held_out_seeds():
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("supersuit")
    from baselines.rl.marl import sb3_population, train_sb3

    config = MarlConfig(library="sb3", frames=8_000, num_samples=10, initial_scale=0.05)
    model, stats = train_sb3(config, chunk=4_096)
    assert stats["frames"] >= 8_000
    learned = measure(sb3_population(model, config), 1000, 100, num_samples=10)
    random = measure({f"agent_{i}": RandomPolicy() for i in range(2)}, 1000, 100, num_samples=10)
    assert learned["ground_truth_success"] > random["ground_truth_success"] + 0.3
    assert learned["distance"] < random["distance"] / 2


@pytest.mark.slow
def test_torchrl_population_saves_loads_and_plays_with_the_papers_agents(tmp_path):
    pytest.importorskip("torchrl")
    from baselines.rl.marl import load_population, population, save, train

    config = MarlConfig(
        critic="mappo",
        shared=False,
        frames=1_000,
        frames_per_batch=1_000,
        minibatch=500,
        epochs=1,
        num_samples=10,
        games_per_episode=10,
    )
    actor, critic, stats = train(config)
    assert stats["frames"] == 1_000
    path = save(tmp_path / "model.pt", actor, critic, config)
    loaded, loaded_config = load_population(path)
    assert loaded_config == config
    first = rollout(population(actor, config), 1000, 20, num_samples=10)
    again = rollout(loaded, 1000, 20, num_samples=10)
    np.testing.assert_array_equal(first["distance"], again["distance"])
    mixed = rollout(
        {"agent_0": loaded["agent_0"], "agent_1": make_learner("imitator")},
        1001,
        20,
        num_samples=10,
    )
    assert mixed["games"] == 20
