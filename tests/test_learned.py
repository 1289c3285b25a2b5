"""Learned policies: a short PPO imitator beats random play; save, load and play in the AEC loop."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.imitator_learner import ImitatorLearner
from baselines.learned import RLlibPolicy, SB3Policy
from baselines.random_policy import RandomPolicy
from baselines.role_env import FlatSeats, RoleEnv, paper_agent
from baselines.rollout import rollout
from imitation_env import imitation_game_v0

HELD_OUT_SEEDS = (1000, 1001, 1002)  # never used in training (training seeds come from seed 0)


def _evaluate(make_imitator, games=100):
    """Mean distance (m) and success ratio of an imitator against the paper's initiator."""
    distances, successes = [], []
    for seed in HELD_OUT_SEEDS:
        policies = {"agent_0": paper_agent(feedback=True), "agent_1": make_imitator()}
        result = rollout(policies, seed, games, pairing="fixed")
        distances.append(result["mean_distance"])
        successes.append(result["success_ratio"])
    return float(np.mean(distances)), float(np.mean(successes))


def _ppo(env, seed, **kwargs):
    from stable_baselines3 import PPO

    settings = dict(gamma=0.0, n_steps=256, batch_size=64, learning_rate=1e-3, device="cpu")
    return PPO("MlpPolicy", env, seed=seed, verbose=0, **{**settings, **kwargs})


@pytest.fixture
def one_torch_thread():
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.mark.slow
def test_short_ppo_imitator_beats_random_on_held_out_seeds(one_torch_thread):
    """6144 steps of PPO (about 10 s of one CPU core) as the imitator against the paper's
    initiator, similarity reward, fixed pairing. Measured by hand with training seeds 0 to 5:
    learned 0.86-0.96 m mean DTW distance, random 2.85 m, success ratio 0.99-1.0 vs 0.89."""
    pytest.importorskip("stable_baselines3")
    model = _ppo(RoleEnv(num_games=20, reward="similarity"), seed=0)
    model.learn(6144)
    learned_distance, learned_success = _evaluate(lambda: SB3Policy(model))
    random_distance, random_success = _evaluate(RandomPolicy)
    assert learned_distance < 0.5 * random_distance
    assert learned_success >= random_success + 0.05


def test_saved_model_loads_and_plays_in_the_aec_loop(tmp_path, one_torch_thread):
    pytest.importorskip("stable_baselines3")
    model = _ppo(RoleEnv(num_games=4), seed=1, n_steps=64, batch_size=32, n_epochs=1)
    model.learn(64)
    model.save(tmp_path / "imitator")
    loaded = SB3Policy.load(tmp_path / "imitator.zip")
    fresh = SB3Policy(model)
    policies = {"agent_0": ImitatorLearner(), "agent_1": loaded}
    played = rollout(policies, seed=5, num_games=12, pairing="fixed")
    policies["agent_1"] = fresh
    again = rollout(policies, seed=5, num_games=12, pairing="fixed")
    assert played["games"] == 12 and "agent_1" not in played["categories"]
    # the loaded model is the saved one: the same games, the same imitations
    np.testing.assert_array_equal(played["distance"], again["distance"])


def test_learned_policy_in_a_random_pairing_population(one_torch_thread):
    """A learned imitator in a population of three: its other role is the paper's agent."""
    pytest.importorskip("stable_baselines3")
    env = RoleEnv(num_games=6, num_agents=3, pairing="random")
    model = _ppo(env, seed=2, n_steps=32, batch_size=32, n_epochs=1)
    policies = {
        "agent_0": SB3Policy(model, other_roles=ImitatorLearner()),
        "agent_1": ImitatorLearner(),
        "agent_2": ImitatorLearner(),
    }
    result = rollout(policies, seed=3, num_games=30)
    assert result["games"] == 30 and "agent_0" in result["imitator"]
    assert set(result["categories"]) == {"agent_1", "agent_2"}


def test_adapter_refuses_a_model_of_another_role(one_torch_thread):
    pytest.importorskip("stable_baselines3")
    model = _ppo(RoleEnv(role="initiator", num_games=2), seed=0, n_steps=32, batch_size=32)
    policy = SB3Policy(model, role="imitator")
    env = imitation_game_v0.env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="trained with another role"):
        policy.bind("agent_1", env.unwrapped.body("agent_1"), env.action_space("agent_1"))
    with pytest.raises(ValueError, match="predict"):
        SB3Policy(object())
    with pytest.raises(ValueError, match="role"):
        SB3Policy(model, role="referee")


@pytest.mark.slow
def test_rllib_trains_saves_and_plays(tmp_path, one_torch_thread):
    """One RLlib PPO iteration on the flat seats (new API stack), checkpoint, restore, play."""
    ray = pytest.importorskip("ray")
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.env.wrappers.pettingzoo_env import PettingZooEnv
    from ray.tune.registry import register_env

    def make_env(config):
        return PettingZooEnv(FlatSeats(imitation_game_v0.env(num_games=10, reward="similarity")))

    register_env("imitation_game_flat_test", make_env)
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        config = (
            PPOConfig()
            .environment("imitation_game_flat_test")
            .env_runners(num_env_runners=0)
            .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent, *a, **k: "shared")
            .training(train_batch_size=160, minibatch_size=80, num_epochs=1)
            .debugging(seed=0)
        )
        algorithm = config.build_algo()
        algorithm.train()
        checkpoint = algorithm.save(str(tmp_path / "rllib")).checkpoint.path
        algorithm.stop()
    finally:
        ray.shutdown()
    policy = RLlibPolicy.from_checkpoint(checkpoint, module_id="shared")
    result = rollout({"agent_0": policy, "agent_1": RLlibPolicy(policy.module)}, 0, 10)
    assert result["games"] == 10 and np.isfinite(result["mean_distance"])
    with pytest.raises(ValueError, match="no RLModule"):
        RLlibPolicy.from_checkpoint(checkpoint, module_id="nobody")
