"""Role environments, flat-seat wrappers and the rollout: checkers, encodings, rewards, plumbing."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

from baselines.agents.imitator_learner import ImitatorLearner
from baselines.agents.random_policy import RandomPolicy
from baselines.agents.rollout import rollout
from baselines.rl.role_env import RoleEnv
from imitation_env import imitation_game_v0
from imitation_env.flat import OBSERVATION_LIMIT, FlatSeats, FlatSeatsParallel, RoleCodec
from imitation_env.imitation_game_v0 import Phase, action_bounds

CONFIGS = [
    pytest.param(dict(), id="imitator"),
    pytest.param(dict(reward="verdict"), id="imitator-verdict"),
    pytest.param(dict(frame="camera"), id="imitator-camera"),
    pytest.param(dict(feedback=False, calibrated=False, frame="camera"), id="imitator-sec5"),
    pytest.param(dict(role="initiator"), id="initiator"),
    pytest.param(dict(role="initiator", reward="verdict", feedback=False), id="initiator-verdict"),
    pytest.param(dict(role="any", num_agents=3, pairing="random"), id="any-3-random"),
    pytest.param(dict(num_agents=3, pairing="random"), id="imitator-3-random"),
]


def _play(env, seed, policy=None):
    """Play one episode; return the observations, rewards and finished games."""
    env.action_space.seed(seed)
    observation, _ = env.reset(seed=seed)
    observations, rewards, games = [observation], [], []
    while True:
        action = env.action_space.sample() if policy is None else policy(observation)
        observation, reward, terminated, truncated, info = env.step(action)
        assert env.observation_space.contains(observation)
        assert isinstance(reward, float)
        assert not terminated
        observations.append(observation)
        rewards.append(reward)
        games.extend(info["games"])
        if truncated:
            return observations, rewards, games


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_role_env_passes_gymnasium_and_sb3_checkers(kwargs):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = RoleEnv(num_games=8, **kwargs)
    check_env(env, skip_render_check=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    # the SB3 checker warns about spaces it finds awkward for its algorithms: none here
    assert not [str(w.message) for w in caught]
    _, _, games = _play(env, seed=1)
    assert [g["game"] for g in games] == list(range(8))


def test_role_env_is_deterministic_given_the_seed():
    a = _play(RoleEnv(num_games=6), seed=7)
    b = _play(RoleEnv(num_games=6), seed=7)
    c = _play(RoleEnv(num_games=6), seed=8)
    np.testing.assert_array_equal(np.stack(a[0]), np.stack(b[0]))
    assert a[1] == b[1]
    assert a[1] != c[1]


def test_imitator_rewards_are_the_games_distance_and_verdict():
    _, rewards, games = _play(RoleEnv(num_games=10, reward="similarity"), seed=3)
    assert rewards == pytest.approx([-g["distance"] for g in games])
    assert all(g["imitator"] == "agent_1" for g in games)
    _, rewards, games = _play(RoleEnv(num_games=10, reward="verdict"), seed=3)
    assert rewards == [float(g["success"]) for g in games]


def test_action_frame_observation_lets_copying_the_endpoints_imitate():
    """O1 in normalised action-frame units: copying its first and last points is a near-perfect
    imitation, far better than random motions (the task a learned imitator must find)."""
    env = RoleEnv(num_games=30)

    def copy(observation):
        return np.concatenate([observation[:3], observation[-3:]])

    _, copied, _ = _play(env, seed=4, policy=copy)
    _, random, _ = _play(env, seed=4)
    assert -np.mean(copied) < 0.35 < 1.5 < -np.mean(random)


def test_initiator_sees_what_it_demonstrated_when_it_judges():
    env = RoleEnv(role="initiator", num_games=4)
    observation, _ = env.reset(seed=0)
    assert observation[:2].tolist() == [1.0, 0.0]
    assert not observation[2:].any()
    motion = np.array([0.5, -0.5, 0.25, -0.25, 0.1, 0.9, 1.0], dtype=np.float32)
    observation, *_ = env.step(motion)
    assert observation[:2].tolist() == [0.0, 1.0]
    np.testing.assert_allclose(observation[2:8], motion[:6])
    assert np.abs(observation[8:]).max() > 0  # O2
    # the verdict is read: saying success gives the verdict reward
    verdict_env = RoleEnv(role="initiator", num_games=4, reward="verdict")
    verdict_env.reset(seed=0)
    verdict_env.step(motion)
    assert verdict_env.step(motion)[1] == 1.0


def test_codec_maps_the_unit_box_onto_the_action_box():
    low, high = action_bounds()
    codec = RoleCodec("imitator", 50, spaces.Box(low, high, dtype=np.float32))
    np.testing.assert_allclose(codec.decode(-np.ones(6), Phase.IMITATE)[:6], low[:6])
    np.testing.assert_allclose(codec.decode(np.ones(6), Phase.IMITATE)[:6], high[:6], rtol=1e-6)
    # out-of-box actions (a Gaussian head's) are clipped, not refused
    np.testing.assert_allclose(
        codec.decode(np.full(6, 5.0), Phase.IMITATE)[:6], high[:6], rtol=1e-6
    )
    np.testing.assert_allclose(codec.normalise_points(low[:3]), -1.0)
    with pytest.raises(ValueError, match="NaN"):
        codec.decode(np.full(6, np.nan), Phase.IMITATE)
    with pytest.raises(ValueError, match="shape"):
        codec.decode(np.zeros(7), Phase.IMITATE)
    assert codec.observation_space.high.max() == OBSERVATION_LIMIT


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(role="judge"), "role"),
        (dict(frame="world"), "frame"),
        (dict(calibrated=False), "calibrated"),
        (dict(learned_agent="agent_0"), "pairing"),
        (dict(learned_agent="agent_9", num_agents=3, pairing="random"), "learned_agent"),
        (dict(policies={"agent_7": RandomPolicy()}), "unknown"),
        (dict(policies={"agent_0": "random"}), "Policy"),
        (dict(reward="applause"), "reward"),
    ],
)
def test_role_env_bad_arguments_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RoleEnv(**kwargs)


def test_step_after_the_end_raises():
    env = RoleEnv(num_games=1)
    env.reset(seed=0)
    assert env.step(env.action_space.sample())[3] is True
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())


def test_other_seats_are_the_given_policies():
    policy = RandomPolicy()
    env = RoleEnv(num_games=5, policies={"agent_0": policy})
    env.reset(seed=0)
    assert env.policies["agent_0"] is policy
    assert policy.agent == "agent_0"
    assert isinstance(RoleEnv().policies["agent_0"], ImitatorLearner)  # the paper's agent


def test_flat_seats_pass_pettingzoo_api_tests():
    api_test(FlatSeats(imitation_game_v0.env(num_agents=3, num_games=30)), num_cycles=200)
    parallel_api_test(
        FlatSeatsParallel(imitation_game_v0.parallel_env(num_agents=3, num_games=30)),
        num_cycles=200,
    )


def test_supersuit_vector_env_constructs_and_steps():
    ss = pytest.importorskip("supersuit")
    parallel = FlatSeatsParallel(imitation_game_v0.parallel_env(num_games=5, reward="similarity"))
    vec = ss.pettingzoo_env_to_vec_env_v1(parallel)
    vec = ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3")
    assert vec.num_envs == 4  # 2 copies x 2 agents, one shared policy
    observations = vec.reset()
    assert observations.shape == (4, 164)
    assert observations.dtype == np.float32
    total = 0.0
    for _ in range(25):  # past the end of an episode: the vector env resets by itself
        actions = np.stack([vec.action_space.sample() for _ in range(vec.num_envs)])
        observations, rewards, _dones, _ = vec.step(actions)
        total += rewards.sum()
    assert total < 0  # similarity rewards reached the learners
    vec.close()


def test_rllib_pettingzoo_wrapper_constructs_and_steps():
    pytest.importorskip("ray.rllib")
    from ray.rllib.env.wrappers.pettingzoo_env import PettingZooEnv

    env = PettingZooEnv(FlatSeats(imitation_game_v0.env(num_games=3, reward="similarity")))
    observations, _ = env.reset(seed=0)
    steps, returns = 0, 0.0
    while True:
        (agent,) = observations
        assert env.observation_space[agent].contains(observations[agent])
        observations, rewards, _, truncated, _ = env.step({agent: env.action_space[agent].sample()})
        returns += sum(rewards.values())
        steps += 1
        if truncated["__all__"]:
            break
    assert steps == 3 * 4
    assert returns < 0


def test_rollout_counts_games_and_reports_categories():
    policies = {"agent_0": ImitatorLearner(), "agent_1": RandomPolicy()}
    result = rollout(policies, seed=0, num_games=40, pairing="fixed")
    assert result["games"] == 40
    assert result["success"].shape == (40,)
    assert 0.0 <= result["success_ratio"] <= 1.0
    assert result["mean_distance"] > 0
    assert set(result["categories"]) == {"agent_0"}
    assert result["categories"]["agent_0"] >= 1
    assert (result["imitator"] == "agent_1").all()
    again = rollout(policies, seed=0, num_games=40, pairing="fixed")
    np.testing.assert_array_equal(result["distance"], again["distance"])
    with pytest.raises(ValueError, match="exactly the agents"):
        rollout(policies, seed=0, num_games=5, num_agents=3)
    with pytest.raises(ValueError, match="num_games"):
        rollout(policies, seed=0, num_games=0)
