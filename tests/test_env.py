"""The environment: PettingZoo's API and seed tests, the protocol, bad input, spaces vs docstring."""

from __future__ import annotations

import pickle
import re
import warnings

import matplotlib
import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.test import (
    api_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
)
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

import imitation_env
from imitation_env import dtw, imitation_game_v0
from imitation_env.body import CalibrationError
from imitation_env.imitation_game_v0 import Phase, Verdict, make_action
from imitation_env.rendering import ARM_COLOUR, render_game
from imitation_env.vision import OBSERVATION_BOUND
from imitation_env.wrappers import ClipAction, ClipActionParallel

VARIANTS = [
    pytest.param(
        dict(num_agents=n, calibrated=c, feedback=f),
        id=f"n{n}-{'cal' if c else 'uncal'}-{'fb' if f else 'nofb'}",
    )
    for n in (2, 5)
    for c in (True, False)
    for f in (True, False)
]
# Rendering draws a 3-D figure every step: the default run renders the first variant, the slow
# tier every other one.
RENDER_VARIANTS = [
    VARIANTS[0],
    *(pytest.param(*v.values, id=v.id, marks=pytest.mark.slow) for v in VARIANTS[1:]),
]


@pytest.mark.parametrize("kwargs", VARIANTS)
def test_pettingzoo_api(kwargs):
    api_test(imitation_game_v0.env(num_games=300, **kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", VARIANTS)
def test_pettingzoo_parallel_api(kwargs):
    parallel_api_test(imitation_game_v0.parallel_env(num_games=300, **kwargs), num_cycles=1000)


@pytest.mark.parametrize("kwargs", VARIANTS)
def test_pettingzoo_seed(kwargs):
    seed_test(lambda: imitation_game_v0.env(num_games=100, **kwargs), num_cycles=200)
    parallel_seed_test(
        lambda: imitation_game_v0.parallel_env(num_games=100, **kwargs), num_cycles=200
    )


@pytest.mark.parametrize("kwargs", RENDER_VARIANTS)
def test_pettingzoo_render(kwargs):
    render_test(
        lambda render_mode: imitation_game_v0.env(num_games=20, render_mode=render_mode, **kwargs)
    )


def test_render():
    env = imitation_game_v0.env(num_games=5, render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(2):
        env.step(env.action_space(env.agent_selection).sample())
    frame = env.render()
    assert frame.dtype == np.uint8
    assert frame.ndim == 3
    assert frame.shape[2] == 3
    # a drawing, not a blank canvas
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10


def test_registered_with_pettingzoo():
    import pettingzoo

    if not hasattr(pettingzoo, "make"):
        pytest.skip("this PettingZoo has no registry")
    aec = pettingzoo.make("aec", imitation_env.ENV_ID, num_agents=3)
    par = pettingzoo.make("parallel", imitation_env.ENV_ID, num_agents=3)
    assert aec.unwrapped.possible_agents == par.possible_agents == ["agent_0", "agent_1", "agent_2"]


def _play_one_game(env, motion_for=None, verdict=True):
    """Play one game in the AEC env; return the phases seen and the finished game's info."""
    phases, info = [], None
    start = env.unwrapped.games_played
    while env.unwrapped.games_played == start:
        agent = env.agent_selection
        obs, _, _, _, _ = env.last()
        phases.append((agent, Phase(obs["phase"])))
        motion = None if motion_for is None else motion_for(agent, obs)
        env.step(make_action(motion, success=verdict))
    info = env.infos[env.agents[0]]
    return phases, info


@pytest.mark.parametrize("feedback", [True, False])
def test_protocol_phases_and_infos(feedback):
    env = imitation_game_v0.env(num_agents=5, feedback=feedback, num_games=50)
    env.reset(seed=3)
    record = env.unwrapped.current_game()
    phases, info = _play_one_game(env)
    expected = [
        (record.initiator, Phase.DEMONSTRATE),
        (record.imitator, Phase.IMITATE),
        (record.initiator, Phase.JUDGE),
    ] + ([(record.imitator, Phase.FEEDBACK)] if feedback else [])
    assert phases == expected
    assert record.initiator != record.imitator
    assert info["game"] == 0
    assert info["initiator"] == record.initiator
    assert info["imitator"] == record.imitator
    assert info["success"] is True
    assert info["distance"] >= 0
    assert np.isfinite(info["distance"])
    # every agent hears about the finished game
    assert all(env.infos[a] == info for a in env.agents)


def test_observations_carry_o1_o2_and_verdict():
    env = imitation_game_v0.env(num_agents=2, feedback=True, num_games=10, observation_noise=0.0)
    env.reset(seed=5)
    record = env.unwrapped.current_game()
    body = env.unwrapped.body(record.imitator)
    start, end = env.unwrapped.arm.sample_reachable(np.random.default_rng(0), 2)
    env.step(make_action(np.concatenate([start, end])))
    obs = env.observe(record.imitator)
    demonstration = env.unwrapped.current_game().demonstration
    assert obs["phase"] == Phase.IMITATE
    # noise-free observation: the imitator's calibration maps O1 back onto the demonstration
    np.testing.assert_allclose(body.to_action_frame(obs["trajectory"]), demonstration, atol=1e-5)
    # the idle initiator sees nothing
    assert env.observe(record.initiator)["phase"] == Phase.IDLE
    env.step(make_action(np.concatenate([start, end])))
    assert env.observe(record.initiator)["phase"] == Phase.JUDGE
    env.step(make_action(success=False))
    obs = env.observe(record.imitator)
    assert obs["phase"] == Phase.FEEDBACK
    assert obs["verdict"] == Verdict.FAILURE


def test_the_distance_is_the_dtw_of_the_executed_motions():
    """Similarity reward and info: minus / the DTW (m) of the executed demonstration and imitation."""
    env = imitation_game_v0.env(num_agents=2, reward="similarity", feedback=False, num_games=5)
    env.reset(seed=4)
    motion = [0.3, 0.1, 0.2, 0.2, -0.2, 0.1]
    env.step(make_action(motion))
    env.step(make_action(motion))
    game = env.unwrapped.current_game()
    expected = dtw.distance(game.demonstration, game.imitation)
    assert expected > 0  # two noisy executions of one motion
    assert env.rewards[game.initiator] == env.rewards[game.imitator] == -expected
    env.step(make_action(success=True))
    assert env.infos[game.initiator]["distance"] == expected


def test_uncalibrated_agents_have_no_calibration():
    env = imitation_game_v0.env(calibrated=False)
    env.reset(seed=0)
    with pytest.raises(CalibrationError):
        env.unwrapped.body("agent_0").to_action_frame(np.zeros((3, 3)))


def test_rewards_verdict_and_similarity():
    env = imitation_game_v0.env(num_agents=3, reward="verdict", num_games=5)
    env.reset(seed=2)
    record = env.unwrapped.current_game()
    env.step(make_action())
    env.step(make_action())
    env.step(make_action(success=True))
    assert env.rewards[record.initiator] == env.rewards[record.imitator] == 1.0
    idle = next(a for a in env.agents if a not in (record.initiator, record.imitator))
    assert env.rewards[idle] == 0.0

    env = imitation_game_v0.env(num_agents=2, reward="similarity", num_games=5)
    env.reset(seed=2)
    record = env.unwrapped.current_game()
    motion = [0.3, 0.1, 0.2, 0.2, -0.2, 0.1]
    env.step(make_action(motion))
    env.step(make_action(motion))
    distance = env.unwrapped.current_game().distance
    assert env.rewards[record.initiator] == pytest.approx(-distance)
    assert distance > 0  # two noisy executions never coincide


def test_episode_ends_after_num_games_with_truncation():
    env = imitation_game_v0.parallel_env(num_agents=2, feedback=False, num_games=4)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        _, _, terms, truncs, infos = env.step(actions)
        steps += 1
    assert steps == 4 * 3  # three phases per game without feedback
    assert all(truncs.values())
    assert not any(terms.values())
    assert infos["agent_0"]["game"] == 3


def test_max_cycles_reads_back_as_cycle_limit():
    # (the truncation itself: tests/test_marl_env.py)
    for make in (imitation_game_v0.raw_env, imitation_game_v0.env, imitation_game_v0.parallel_env):
        assert make().cycle_limit is None
        assert make(max_cycles=5).cycle_limit == 5


def test_has_reset_follows_the_first_successful_reset():
    env = imitation_game_v0.env()
    assert env.has_reset is False
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    assert env.has_reset is False  # a refused reset is no reset
    env.reset(seed=0)
    assert env.has_reset is True


@pytest.mark.parametrize("name", ["agents", "agent_selection", "rewards", "terminations",
                                  "truncations", "infos", "num_agents"])  # fmt: skip
def test_env_refuses_the_agents_data_before_reset_as_pettingzoo_does(name):
    ours = imitation_game_v0.env()
    theirs = OrderEnforcingWrapper(imitation_game_v0.raw_env())
    for env in (ours, theirs):
        with pytest.raises(AttributeError, match=f"{name} cannot be accessed before reset"):
            getattr(env, name)
    with pytest.raises(AttributeError, match="before reset"):
        ours.last()
    ours.reset(seed=0)
    assert getattr(ours, name) == getattr(ours.unwrapped, name)


@pytest.mark.parametrize(("num_agents", "feedback"), [(2, True), (5, False)])
def test_env_plays_as_pettingzoos_order_enforcing_wrapper(num_agents, feedback):
    # The same games, step by step, through env() and PettingZoo's own wrapper of raw_env().
    kwargs = {"num_agents": num_agents, "feedback": feedback, "num_games": 6}
    ours = imitation_game_v0.env(**kwargs)
    theirs = OrderEnforcingWrapper(imitation_game_v0.raw_env(**kwargs))
    for env in (ours, theirs):
        env.reset(seed=3)
    space = ours.action_space("agent_0")
    space.seed(4)
    steps = 0
    for agent, other in zip(ours.agent_iter(), theirs.agent_iter(), strict=True):
        assert agent == other
        mine, reference = ours.last(), theirs.last()
        assert mine[1:] == reference[1:]
        for key in ("phase", "verdict"):
            assert mine[0][key] == reference[0][key]
        np.testing.assert_array_equal(mine[0]["trajectory"], reference[0]["trajectory"])
        for read in ("agents", "rewards", "terminations", "truncations", "infos"):
            assert getattr(ours, read) == getattr(theirs, read)
        action = None if mine[2] or mine[3] else space.sample()
        ours.step(action)
        theirs.step(action)
        steps += 1
    assert steps == 6 * (4 if feedback else 3) + num_agents  # then one dead step per agent
    assert ours.agents == theirs.agents == []


def test_cumulative_rewards_are_what_last_reports_and_a_copy():
    env = imitation_game_v0.env(num_games=3)
    with pytest.raises(AttributeError, match="before reset"):
        _ = env.unwrapped.cumulative_rewards
    env.reset(seed=1)
    env.action_space(env.agent_selection).seed(0)
    for _ in env.agent_iter(12):
        _, reward, termination, truncation, _ = env.last()
        cumulative = env.unwrapped.cumulative_rewards
        assert set(cumulative) == set(env.agents)
        assert cumulative[env.agent_selection] == reward
        cumulative[env.agent_selection] = 99.0  # a copy: the env's own sums are untouched
        assert env.unwrapped.cumulative_rewards[env.agent_selection] == reward
        env.step(
            None if termination or truncation else env.action_space(env.agent_selection).sample()
        )


def test_same_seed_same_games_and_different_seed_differs():
    def run(seed):
        env = imitation_game_v0.parallel_env(num_agents=5, num_games=20)
        env.reset(seed=seed)
        for space_seed, agent in enumerate(env.agents):
            env.action_space(agent).seed(space_seed)
        out = []
        while env.agents:
            actions = {a: env.action_space(a).sample() for a in env.agents}
            obs, _rewards, _, _, infos = env.step(actions)
            out.append(
                (obs["agent_0"]["trajectory"].copy(), tuple(sorted(infos["agent_0"].items())))
            )
        return out

    a, b, c = run(7), run(7), run(8)
    assert all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(a, b, strict=True))
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(a, c, strict=True))


def test_body_is_deterministic_and_separate_from_the_game():
    def observations(rehearse):
        env = imitation_game_v0.parallel_env(num_agents=2, num_games=3)
        env.reset(seed=11)
        if rehearse:
            env.body("agent_0").execute_and_observe(env.body("agent_0").random_action())
        seen = []
        while env.agents:
            obs, *_ = env.step({a: make_action() for a in env.agents})
            seen.append(obs["agent_1"]["trajectory"])
        return seen, env.body("agent_1").execute_and_observe(make_action()[:6])

    (g1, s1), (g2, s2) = observations(False), observations(True)
    # rehearsing on one's own body leaves the game unchanged
    assert all(np.array_equal(x, y) for x, y in zip(g1, g2, strict=True))
    # and a body's own stream is seeded
    np.testing.assert_array_equal(s1, s2)


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (np.zeros(6, dtype=np.float32), "shape"),
        (np.zeros((7, 1), dtype=np.float32), "shape"),
        (np.array([np.nan] + [0.0] * 6, dtype=np.float32), "NaN"),
        (np.array([np.inf] + [0.0] * 6), "NaN or infinity"),
        (np.array([10.0] + [0.0] * 6, dtype=np.float32), "outside the action space"),
        (np.array(["a"] * 7), "dtype"),
        (None, "dtype"),
    ],
)
def test_bad_actions_are_refused_and_change_nothing(bad, message):
    env = imitation_game_v0.env(num_agents=2)
    env.reset(seed=0)
    agent = env.agent_selection
    before = env.unwrapped.phase
    with pytest.raises(ValueError, match=message) as error:
        env.step(bad)
    assert agent in str(error.value)
    assert "DEMONSTRATE" in str(error.value)
    assert env.agent_selection == agent
    assert env.unwrapped.phase == before


def test_parallel_bad_input():
    env = imitation_game_v0.parallel_env(num_agents=3)
    env.reset(seed=0)
    good = {a: make_action() for a in env.agents}
    with pytest.raises(ValueError, match="missing"):
        env.step({"agent_0": make_action()})
    bad = dict(good, agent_2=np.full(7, 5.0, dtype=np.float32))
    with pytest.raises(ValueError, match="agent_2"):
        env.step(bad)
    env.step(good)  # still usable, nothing half-applied


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(num_agents=1), "num_agents"),
        (dict(num_agents=2.5), "num_agents"),
        (dict(execution_noise=-0.1), "execution_noise"),
        (dict(observation_noise=float("nan")), "observation_noise"),
        (dict(num_samples=1), "num_samples"),
        (dict(num_games=0), "num_games"),
        (dict(reward="money"), "reward"),
        (dict(noise_mode="loud"), "mode"),
        (dict(render_mode="ascii"), "render_mode"),
    ],
)
def test_bad_arguments_are_refused_at_construction(kwargs, message):
    with pytest.raises((TypeError, ValueError), match=message):
        imitation_game_v0.env(**kwargs)


def test_clip_wrappers():
    env = ClipAction(imitation_game_v0.env(num_agents=2))
    env.reset(seed=0)
    env.step(np.full(7, 100.0, dtype=np.float32))
    assert env.unwrapped.phase == Phase.IMITATE
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full(7, np.nan, dtype=np.float32))

    penv = ClipActionParallel(imitation_game_v0.parallel_env(num_agents=2))
    penv.reset(seed=0)
    penv.step({a: np.full(7, -100.0, dtype=np.float32) for a in penv.agents})
    assert penv.unwrapped.phase == Phase.IMITATE


def test_env_pickles_mid_episode():
    env = imitation_game_v0.parallel_env(num_agents=2, num_games=10)
    env.reset(seed=4)
    env.step({a: make_action() for a in env.agents})
    clone = pickle.loads(pickle.dumps(env))
    actions = {a: make_action(success=True) for a in env.agents}
    out1, out2 = env.step(actions), clone.step(actions)
    np.testing.assert_array_equal(
        out1[0]["agent_0"]["trajectory"], out2[0]["agent_0"]["trajectory"]
    )
    assert out1[1] == out2[1]
    pickle.loads(pickle.dumps(imitation_game_v0.env()))  # unreset AEC env too


def test_observations_in_space_with_its_dtype():
    env = imitation_game_v0.parallel_env(num_agents=2, num_games=30, observation_noise=0.2)
    obs, _ = env.reset(seed=0)
    space = env.observation_space("agent_0")
    while env.agents:
        for o in obs.values():
            assert space.contains(o)
            assert o["trajectory"].dtype == np.float32
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})


def test_docstring_documents_the_real_spaces():
    # The specification is the docstring of the versioned module.
    doc = imitation_game_v0.__doc__
    env = imitation_game_v0.env(num_samples=37)
    obs_space = env.observation_space("agent_0")
    act_space = env.action_space("agent_0")
    assert isinstance(obs_space, spaces.Dict)
    documented = set(re.findall(r'``"(\w+)"``: ``(\w+)\(', doc))
    real = {(key, type(space).__name__) for key, space in obs_space.spaces.items()}
    assert documented == real
    assert f"Discrete({len(Phase)})" in doc
    assert f"Discrete({len(Verdict)})" in doc
    for phase in Phase:
        assert f"``{phase.value} {phase.name}``" in doc
    assert obs_space["trajectory"].shape == (37, 3)
    assert obs_space["trajectory"].dtype == np.float32
    assert np.all(obs_space["trajectory"].high == np.float32(OBSERVATION_BOUND))
    assert f"``Box(low, high, {act_space.shape}, {act_space.dtype})``" in doc
    low, high = imitation_game_v0.action_bounds()
    np.testing.assert_array_equal(act_space.low, low)
    np.testing.assert_array_equal(act_space.high, high)
    assert act_space.low[6] == -1
    assert act_space.high[6] == 1
    assert np.all(act_space.low <= 0)
    assert np.all(act_space.high >= 0)
    # the documented defaults are the real ones
    game = env.unwrapped
    assert "default 10000" in doc
    assert imitation_game_v0.raw_env().num_games == 10000
    assert "default 50" in doc
    assert imitation_game_v0.raw_env().num_samples == 50
    assert game.execution_noise.level == 0.05
    assert "default 0.05" in doc
    assert game.observation_noise.mode == "physical"
    assert '``"physical"``, default' in doc


def test_supersuit_vector_env_steps():
    ss = pytest.importorskip("supersuit")
    penv = imitation_game_v0.parallel_env(num_agents=2, num_games=20)
    vec = ss.pettingzoo_env_to_vec_env_v1(penv)
    vec = ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="gymnasium")
    obs, _ = vec.reset(seed=0)
    assert obs["trajectory"].shape == (4, 50, 3)
    for _ in range(30):
        actions = np.stack([vec.action_space.sample() for _ in range(4)])
        obs, rewards, _terms, _truncs, _infos = vec.step(actions)
    assert rewards.shape == (4,)


def test_fixed_pairing():
    env = imitation_game_v0.parallel_env(num_agents=2, pairing="fixed", num_games=20)
    env.reset(seed=0)
    while env.agents:
        _, _, _, _, infos = env.step({a: make_action() for a in env.agents})
        if infos["agent_0"]:
            assert (infos["agent_0"]["initiator"], infos["agent_0"]["imitator"]) == (
                "agent_0",
                "agent_1",
            )
    with pytest.raises(ValueError, match="pairing"):
        imitation_game_v0.env(num_agents=3, pairing="fixed")
    with pytest.raises(ValueError, match="pairing"):
        imitation_game_v0.env(pairing="alphabetical")


def test_actions_as_lists_are_accepted():
    env = imitation_game_v0.env(num_agents=2)
    env.reset(seed=0)
    env.step([0.2, 0.0, 0.2, 0.3, 0.1, 0.1, 0.0])
    assert env.unwrapped.phase == Phase.IMITATE


def _arm_pixels(frame: np.ndarray) -> int:
    grey = np.round(255 * np.array(matplotlib.colors.to_rgb(ARM_COLOUR)))
    return int((np.abs(frame.astype(int) - grey).sum(axis=-1) < 12).sum())


def test_the_first_frame_after_reset_shows_the_arm():
    env = imitation_game_v0.env(num_games=5, render_mode="rgb_array")
    env.reset(seed=1)
    frame = env.render()
    empty = render_game(env.unwrapped.arm, None, None, None, title="no game played yet")
    assert _arm_pixels(frame) > 200
    assert _arm_pixels(frame) > 10 * max(_arm_pixels(empty), 1)


def test_human_rendering_without_a_window_says_so_once():
    matplotlib.use("Agg")  # what matplotlib falls back to without a display
    env = imitation_game_v0.env(num_games=5, render_mode="human")
    with pytest.warns(RuntimeWarning, match="rgb_array"):
        env.reset(seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.step(env.action_space(env.agent_selection).sample())
    env.close()
