"""Learned policies: a short PPO imitator beats random play; save, load and play in the AEC loop."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.agents.imitator_learner import ImitatorLearner
from baselines.agents.learners import make_learner
from baselines.agents.random_policy import RandomPolicy
from baselines.agents.rollout import evaluate, rollout
from baselines.rl import evaluation
from baselines.rl.learned import RLlibPolicy, SB3Policy
from baselines.rl.role_env import RoleEnv
from imitation_env import imitation_game_v0
from imitation_env.flat import FlatSeats

HELD_OUT_SEEDS = (1000, 1001, 1002)  # never used in training (training seeds come from seed 0)


def _evaluate(make_imitator, games=100):
    """Mean distance (m) and success ratio of an imitator against the paper's initiator."""
    distances, successes = [], []
    for seed in HELD_OUT_SEEDS:
        policies = {"agent_0": make_learner("imitator"), "agent_1": make_imitator()}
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
    initiator, similarity reward, fixed pairing. Measured by hand with training seeds 0 to 5
    under the relative noise (the default then; not re-measured under the physical one): learned
    0.88-1.05 m mean DTW distance, random 2.83 m, success ratio 0.99-1.0 vs 0.87."""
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
    assert played["games"] == 12
    assert "agent_1" not in played["categories"]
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
    assert result["games"] == 30
    assert "agent_0" in result["imitator"]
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
    assert result["games"] == 10
    assert np.isfinite(result["mean_distance"])
    with pytest.raises(ValueError, match="no RLModule"):
        RLlibPolicy.from_checkpoint(checkpoint, module_id="nobody")


def test_held_out_tables_are_the_comparisons_on_the_same_seeds():
    """HeldOut's rows are evaluate() on its seeds: the learned row first, then the baselines."""
    seeds, games = (7, 8), 6
    agents = ["agent_0", "agent_1"]
    held_out = evaluation.HeldOut(seeds, agents, reward="similarity")
    table = held_out.imitator_table(
        "learned", RandomPolicy, games, more={"another": lambda: ImitatorLearner()}
    )
    assert list(table) == ["learned", "paper's imitator", "random", "another"]
    direct = evaluate(
        lambda: {"agent_0": make_learner("imitator"), "agent_1": ImitatorLearner()},
        seeds,
        games,
        pairing="fixed",
    )
    assert table["paper's imitator"] == direct == table["another"]
    assert table["learned"] == table["random"]  # the random policy is seeded by its body
    population = held_out.self_play_table("learned", lambda agent: ImitatorLearner(), games)
    assert list(population) == ["learned", "paper's agents", "random"]
    assert population["learned"] == population["paper's agents"]
    assert population["random"] == evaluate(
        lambda: {agent: RandomPolicy() for agent in agents}, seeds, games, reward="similarity"
    )
    assert held_out.baselines(games) == {
        "self_play": held_out.self_play_baselines(games),
        "as_imitator": held_out.imitator_baselines(games),
    }
    point = held_out.point(lambda agent: RandomPolicy(), RandomPolicy, games)
    assert point == {"self_play": population["random"], "as_imitator": table["random"]}
    assert evaluation.describe_point(point).startswith("self-play distance ")
    with pytest.raises(ValueError, match="agents"):
        evaluation.HeldOut(seeds).self_play(lambda agent: RandomPolicy(), games)


def test_evaluation_arguments_results_and_curve(tmp_path, capsys):
    import argparse
    import json

    parser = argparse.ArgumentParser()
    evaluation.add_arguments(parser, eval_every=7, eval_every_help="steps", out="results/x")
    args = parser.parse_args([])
    assert args.eval_seeds == [1000, 1001, 1002, 1003, 1004]
    assert args.eval_every == 7
    assert (args.eval_games, args.curve_games, str(args.out)) == (500, 100, "results/x")

    row = {"mean_distance": 0.5, "success_ratio": 0.75}
    evaluation.print_tables({"title": {"learned": row}}, [1, 2], 10)
    assert capsys.readouterr().out.splitlines() == [
        "title (2 seeds x 10 games)",
        "  learned                distance 0.500 m  success 0.750",
    ]
    written = evaluation.write_results(tmp_path / "results.json", {"final": row})
    assert json.loads(written.read_text()) == {"final": row}

    curve = [{"self_play": row, "as_imitator": row}] * 2
    baselines = {"paper's agents": row, "random": row}
    results = {
        "curve": curve,
        "curve_baselines": {"self_play": baselines, "as_imitator": baselines},
    }
    panels = evaluation.seat_panels(results, "learned")
    assert panels[0].values == [0.5, 0.5]
    assert panels[1].baselines == {
        "paper's agents": 0.5,
        "random": 0.5,
    }
    success = evaluation.Panel.of([row, row], baselines, "success_ratio", log=False, legend=None)
    assert success.values == [0.75, 0.75]
    path = evaluation.plot_curve(
        tmp_path / "curve.png", [1, 2], [*panels, success], label="l", xlabel="x", title="t"
    )
    assert path.read_bytes().startswith(b"\x89PNG")
    too_many = evaluation.Panel([1.0, 1.0], {str(i): 1.0 for i in range(4)})
    with pytest.raises(ValueError, match="baselines"):
        evaluation.plot_curve(
            tmp_path / "no.png", [1, 2], [too_many], label="", xlabel="", title=""
        )


def test_eval_callback_measures_every_n_steps(one_torch_thread):
    pytest.importorskip("stable_baselines3")
    model = _ppo(RoleEnv(num_games=4), seed=0, n_steps=64, batch_size=32, n_epochs=1)
    measured = []
    callback = evaluation.eval_callback(64, lambda model, steps: measured.append(steps))
    model.learn(128, callback=callback)
    assert measured == [1, 64, 128]
    assert callback.eval_seconds >= 0.0
