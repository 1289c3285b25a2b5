"""The learned-population task's arguments: ``intents``, the similarity shaping and the window."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test

from imitation_env import imitation_game_v0
from imitation_env.flat import FlatSeatsParallel
from imitation_env.imitation_game_v0 import INTENT_STREAM, GameConfig, Phase
from imitation_env.seeding import named_stream

T = 10
FLAT = 14 + 3 * T


def _zeros(env):
    return {a: np.zeros(7, dtype=np.float32) for a in env.agents}


def _random_actions(env, rng):
    return {a: rng.uniform(-1, 1, 7).astype(np.float32) for a in env.agents}


# -- spaces ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("build", [imitation_game_v0.raw_env, imitation_game_v0.parallel_env])
def test_without_intents_the_spaces_are_the_former_ones(build):
    dict_space = build(num_samples=T).observation_space("agent_0")
    assert set(dict_space.spaces) == {"phase", "trajectory", "verdict"}
    flat = build(num_samples=T, obs_type="flat").observation_space("agent_0")
    assert flat.shape == (FLAT,)
    assert (flat.low == -3.0).all()
    assert (flat.high == 3.0).all()


@pytest.mark.parametrize("build", [imitation_game_v0.raw_env, imitation_game_v0.parallel_env])
def test_intents_add_a_dict_key_and_flat_components_in_the_unit_interval(build):
    dict_space = build(num_samples=T, intents=5).observation_space("agent_1")
    assert dict_space["intent"].shape == (5,)
    assert dict_space["intent"].dtype == np.float32
    assert (dict_space["intent"].low == 0.0).all()
    assert (dict_space["intent"].high == 1.0).all()
    flat = build(num_samples=T, intents=5, obs_type="flat").observation_space("agent_1")
    plain = build(num_samples=T, obs_type="flat").observation_space("agent_1")
    assert flat.shape == (FLAT + 5,)
    np.testing.assert_array_equal(flat.low[:FLAT], plain.low)
    np.testing.assert_array_equal(flat.high[:FLAT], plain.high)
    assert (flat.low[FLAT:] == 0.0).all()
    assert (flat.high[FLAT:] == 1.0).all()


# -- the intent ------------------------------------------------------------------------------------


@pytest.mark.parametrize("obs_type", ["dict", "flat"])
def test_the_one_hot_is_the_initiators_in_demonstrate_only(obs_type):
    env = imitation_game_v0.parallel_env(
        num_agents=3, num_games=12, num_samples=T, intents=4, obs_type=obs_type,
        action_type="normalized",
    )  # fmt: skip
    observations, _ = env.reset(seed=2)
    rng = np.random.default_rng(0)
    drawn = []
    while env.agents:
        record = env.current_game()
        for agent, obs in observations.items():
            assert obs in env.observation_space(agent)
            phase = int(obs["phase"]) if obs_type == "dict" else int(np.argmax(obs[:5]))
            intent = obs["intent"] if obs_type == "dict" else obs[FLAT:]
            if phase == Phase.DEMONSTRATE:
                assert agent == record.initiator
                assert intent.sum() == 1.0
                assert int(np.argmax(intent)) == record.intent
                drawn.append(record.intent)
            else:
                assert intent.sum() == 0.0
        observations, *_ = env.step(_random_actions(env, rng))
    assert len(drawn) == 12  # once per game
    assert set(drawn) == {0, 1, 2, 3}


def test_observing_twice_draws_nothing_and_the_aec_env_has_the_parallel_ones():
    aec = imitation_game_v0.env(num_games=8, num_samples=T, intents=6)
    aec.reset(seed=9)
    parallel = imitation_game_v0.parallel_env(num_games=8, num_samples=T, intents=6)
    parallel_obs, _ = parallel.reset(seed=9)
    for _ in range(8 * 4):
        agent = aec.agent_selection
        first, again = aec.observe(agent), aec.observe(agent)
        np.testing.assert_array_equal(first["intent"], again["intent"])
        np.testing.assert_array_equal(first["intent"], parallel_obs[agent]["intent"])
        aec.step(np.zeros(7, dtype=np.float32))
        parallel_obs, *_ = parallel.step(_zeros(parallel))


def _intents(seed, resets=1, intents=5):
    env = imitation_game_v0.parallel_env(num_games=6, num_samples=T, intents=intents)
    seen = []
    for episode in range(resets):
        env.reset(seed=seed if episode == 0 else None)
        while env.agents:
            _, _, _, _, infos = env.step(_zeros(env))
            info = next((i for i in infos.values() if i), None)
            if info is not None:
                seen.append(info["intent"])
    return seen


def test_the_infos_intents_are_the_named_streams_draws_one_per_game_across_resets():
    seen = _intents(4, resets=3)
    stream = named_stream(4, INTENT_STREAM)
    assert seen == [int(stream.integers(5)) for _ in range(18)]  # without a seed: continued
    assert INTENT_STREAM == 0x17E  # the name the baselines' wrapper drew them under
    assert _intents(4) == seen[:6]
    assert _intents(5) != seen[:6]


def test_seeded_intents_repeat_in_another_process():
    code = (
        "import json; from tests.test_task_arguments import _intents; "
        "print(json.dumps(_intents(11, resets=2)))"
    )
    root = Path(__file__).resolve().parents[1]  # this tree's code, whatever the working directory
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), *sys.path])}
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=root, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == _intents(11, resets=2)


def test_without_intents_there_is_no_intent_anywhere():
    env = imitation_game_v0.parallel_env(num_games=2, num_samples=T, reward="discrimination")
    observations, _ = env.reset(seed=0)
    assert "intent" not in observations["agent_0"]
    infos = {}
    while env.agents:
        observations, _, _, _, infos = env.step(_zeros(env))
    assert set(infos["agent_0"]) == {
        "game", "initiator", "imitator", "success", "distance", "ground_truth", "bits",
    }  # fmt: skip
    assert env.current_game().intent is None


def test_flat_seats_over_a_dict_env_carry_its_intent_as_the_flat_env_does():
    wrapped = FlatSeatsParallel(imitation_game_v0.parallel_env(num_games=4, intents=3))
    flat = imitation_game_v0.parallel_env(
        num_games=4, intents=3, obs_type="flat", action_type="normalized"
    )
    assert wrapped.observation_space("agent_0") == flat.observation_space("agent_0")
    a, _ = wrapped.reset(seed=1)
    b, _ = flat.reset(seed=1)
    while flat.agents:
        for agent in a:
            np.testing.assert_array_equal(a[agent][-3:], b[agent][-3:])
        a, *_ = wrapped.step(_zeros(wrapped))
        b, *_ = flat.step(_zeros(flat))


# -- the similarity shaping ------------------------------------------------------------------------


def _shaped_by_hand(weight, end, horizon, seeds, intents=0):
    """The former training wrapper's rewards, computed from an unshaped game: ``-w_t * distance``
    to both players at the step that ends a game, ``w_t`` by the env's step ``t`` over resets."""
    env = imitation_game_v0.parallel_env(
        num_games=5, num_samples=T, reward="discrimination", intents=intents,
        action_type="normalized",
    )  # fmt: skip
    final = weight if end is None else end
    step, out = 0, []
    rng = np.random.default_rng(3)
    for seed in seeds:
        env.reset(seed=seed)
        while env.agents:
            w = weight + (final - weight) * min(1.0, step / horizon)
            step += 1
            _, rewards, _, _, infos = env.step(_random_actions(env, rng))
            info = next((i for i in infos.values() if i), None)
            rewards = dict(rewards)
            if info is not None and w:
                for agent in (info["initiator"], info["imitator"]):
                    rewards[agent] -= w * info["distance"]
            out.append((rewards, infos))
    return out


def _shaped_by_the_env(weight, end, horizon, seeds, intents=0):
    env = imitation_game_v0.parallel_env(
        num_games=5, num_samples=T, reward="discrimination", intents=intents,
        action_type="normalized", similarity=weight, similarity_end=end, similarity_horizon=horizon,
    )  # fmt: skip
    out, weights = [], []
    rng = np.random.default_rng(3)
    for seed in seeds:
        env.reset(seed=seed)
        while env.agents:
            weights.append(env.similarity_weight)
            _, rewards, _, _, infos = env.step(_random_actions(env, rng))
            out.append((rewards, infos))
    return out, weights


@pytest.mark.parametrize(
    ("weight", "end", "horizon"), [(2.0, None, 1), (1.0, 0.0, 30), (0.0, 0.7, 7), (0.5, 0.5, 3)]
)
def test_the_shaping_equals_the_former_wrappers_rewards_over_whole_episodes(weight, end, horizon):
    seeds = [0, None, 8]
    expected = _shaped_by_hand(weight, end, horizon, seeds, intents=2)
    got, _ = _shaped_by_the_env(weight, end, horizon, seeds, intents=2)
    assert len(got) == len(expected) == 3 * 5 * 4
    for (r_env, i_env), (r_hand, i_hand) in zip(got, expected, strict=True):
        assert r_env == r_hand  # exactly: the same operations
        assert i_env == i_hand  # the infos keep the unshaped bits
    shaped = [r for r, i in got if any(i.values())]
    assert any(r["agent_0"] < 0 for r in shaped) or weight == end == 0.0


def test_the_weight_anneals_linearly_over_the_horizon_counted_across_resets():
    _, weights = _shaped_by_the_env(1.0, 0.0, 10, [0, None])
    assert len(weights) == 40  # two episodes of 5 games of 4 steps
    np.testing.assert_allclose(weights, [1.0 - 0.1 * t for t in range(11)] + [0.0] * 29)
    _, constant = _shaped_by_the_env(0.5, None, 4, [0])
    assert constant == [0.5] * 20
    config = GameConfig(reward="discrimination", similarity=2.0, similarity_end=1.0,
                        similarity_horizon=4)  # fmt: skip
    assert [config.similarity_weight(t) for t in (0, 2, 4, 100)] == [2.0, 1.5, 1.0, 1.0]


def test_the_aec_env_is_shaped_as_the_parallel_one():
    kwargs = dict(num_games=4, num_samples=T, reward="discrimination", similarity=1.5,
                  similarity_end=0.5, similarity_horizon=9)  # fmt: skip
    aec = imitation_game_v0.env(**kwargs)
    parallel = imitation_game_v0.parallel_env(**kwargs)
    aec.reset(seed=6)
    parallel.reset(seed=6)
    while parallel.agents:
        aec.step(np.zeros(7, dtype=np.float32))
        _, rewards, *_ = parallel.step(_zeros(parallel))
        assert aec.unwrapped.rewards == rewards


# -- refusals and defaults -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        ({"intents": -1}, ValueError, "intents must be in"),
        ({"intents": 1.0}, TypeError, "intents must be an integer"),
        ({"intents": True}, TypeError, "intents must be an integer"),
        ({"intents": 10**6}, ValueError, "intents must be in"),
        ({"similarity": -0.1, "reward": "discrimination"}, ValueError, "similarity must be >="),
        ({"similarity": float("inf"), "reward": "discrimination"}, ValueError, "finite"),
        ({"similarity": "1", "reward": "discrimination"}, TypeError, "similarity must be a"),
        ({"similarity_end": -1.0, "reward": "discrimination"}, ValueError, "similarity_end"),
        ({"similarity_horizon": 0}, ValueError, "similarity_horizon must be >= 1"),
        ({"similarity_horizon": 2.5}, TypeError, "similarity_horizon must be an integer"),
        ({"similarity": 1.0}, ValueError, 'applies to reward="discrimination" only'),
        ({"similarity_end": 1.0, "reward": "similarity"}, ValueError, "discrimination"),
        ({"discrimination_window": 0, "reward": "discrimination"}, ValueError, "window must be"),
        ({"discrimination_window": 10**4, "reward": "discrimination"}, ValueError, "window must"),
        ({"discrimination_window": 8.0, "reward": "discrimination"}, TypeError, "an integer"),
        ({"discrimination_window": 64}, ValueError, 'applies to reward="discrimination" only'),
    ],
)
def test_bad_task_arguments_are_refused_naming_them(changes, error, message):
    for build in (GameConfig, imitation_game_v0.raw_env, imitation_game_v0.parallel_env):
        with pytest.raises(error, match=message):
            build(**changes)


def test_the_defaults_are_no_intent_and_no_shaping():
    config = GameConfig()
    assert (config.intents, config.similarity, config.similarity_end) == (0, 0.0, None)
    assert config.similarity_horizon == 1
    # a zero weight is no shaping, with any reward
    assert GameConfig(similarity=0.0, similarity_end=0.0).similarity_weight(5) == 0.0
    plain = imitation_game_v0.parallel_env(num_games=3, num_samples=T, reward="discrimination")
    zero = imitation_game_v0.parallel_env(
        num_games=3, num_samples=T, reward="discrimination", similarity=0.0, similarity_horizon=5
    )
    a, _ = plain.reset(seed=1)
    b, _ = zero.reset(seed=1)
    while plain.agents:
        for agent in a:
            np.testing.assert_array_equal(a[agent]["trajectory"], b[agent]["trajectory"])
        a, *rest_a = plain.step(_zeros(plain))
        b, *rest_b = zero.step(_zeros(zero))
        assert rest_a == rest_b


TASK = {"reward": "discrimination", "intents": 3, "similarity": 1.0, "similarity_end": 0.0,
        "similarity_horizon": 50}  # fmt: skip


@pytest.mark.parametrize("obs_type", ["dict", "flat"])
def test_pettingzoo_api_with_the_task_arguments(obs_type):
    api_test(imitation_game_v0.env(num_games=60, obs_type=obs_type, **TASK), num_cycles=300)
    parallel_api_test(
        imitation_game_v0.parallel_env(num_games=60, obs_type=obs_type, **TASK), num_cycles=300
    )


def _bits_of_cycled_motions(window: int, motions: int, games: int = 40) -> list[float]:
    """The bits of each game when ``agent_0`` demonstrates ``motions`` motions in turn and
    ``agent_1`` imitates each exactly (no noise, so every repetition is one motion)."""
    env = imitation_game_v0.parallel_env(
        num_games=games, num_samples=T, reward="discrimination", pairing="fixed",
        execution_noise=0.0, observation_noise=0.0, discrimination_window=window,
    )  # fmt: skip
    space = env.action_space("agent_0")
    space.seed(7)
    repertoire = [space.sample() for _ in range(motions)]
    env.reset(seed=0)
    bits, game = [], 0
    while env.agents:
        action = repertoire[game % motions]
        _, _, _, _, infos = env.step({a: action for a in env.agents})
        if "bits" in infos["agent_0"]:
            bits.append(infos["agent_0"]["bits"])
            game += 1
    return bits


def test_the_window_bounds_the_motions_the_reward_can_tell_apart():
    """With W recent demonstrations at most (W + 1) // 2 motions repeat inside the window."""
    assert max(_bits_of_cycled_motions(32, 4)) == pytest.approx(2.0)  # log2(4)
    assert max(_bits_of_cycled_motions(3, 4)) == 0.0  # 4 in a row, each once: no category
    assert max(_bits_of_cycled_motions(3, 2)) == pytest.approx(1.0)  # A B A + B: two categories
    assert max(_bits_of_cycled_motions(64, 32, games=80)) == pytest.approx(5.0)  # log2(32)
