"""Regression tests of the hardening audit: the environment refuses bad input and changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from imitation_env import imitation_game_v0
from imitation_env.imitation_game_v0 import MAX_NUM_AGENTS, MAX_NUM_SAMPLES, make_action


@pytest.mark.parametrize("name", ["feedback", "calibrated"])
@pytest.mark.parametrize("value", ["no", "false", [1], 2, 1, 0, None, 1.0])
def test_switches_must_be_real_booleans(name, value):
    with pytest.raises(TypeError, match=name):
        imitation_game_v0.env(**{name: value})


@pytest.mark.parametrize("value", [True, False, np.bool_(True), np.bool_(False)])
def test_switches_take_bools_and_numpy_bools(value):
    env = imitation_game_v0.raw_env(feedback=value, calibrated=value)
    assert env.feedback is bool(value)
    assert env.calibrated is bool(value)


@pytest.mark.parametrize("name", ["execution_noise", "observation_noise"])
@pytest.mark.parametrize("value", [True, np.bool_(False), "0.05", None])
def test_noise_levels_must_be_numbers_not_bools(name, value):
    with pytest.raises(TypeError, match=name):
        imitation_game_v0.env(**{name: value})


@pytest.mark.parametrize("name", ["num_agents", "num_games", "num_samples"])
@pytest.mark.parametrize("value", [True, 3.0, "3", np.float64(3)])
def test_sizes_must_be_integers(name, value):
    with pytest.raises(TypeError, match=name):
        imitation_game_v0.env(**{name: value})


@pytest.mark.parametrize("name", ["noise_mode", "reward", "pairing", "render_mode"])
def test_choices_of_unhashable_or_array_type_are_refused_clearly(name):
    with pytest.raises(ValueError, match=name):
        imitation_game_v0.env(**{name: np.array(["a", "b"])})


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"num_agents": MAX_NUM_AGENTS + 1}, "num_agents"),
        ({"num_agents": 100_000}, "num_agents"),
        ({"num_samples": MAX_NUM_SAMPLES + 1}, "num_samples"),
        ({"num_samples": 100_000}, "num_samples"),
    ],
)
def test_sizes_beyond_the_documented_limits_are_refused(kwargs, name):
    with pytest.raises(ValueError, match=name):
        imitation_game_v0.env(**kwargs)


def test_sizes_at_the_limits_are_accepted():
    env = imitation_game_v0.parallel_env(num_agents=MAX_NUM_AGENTS, num_samples=MAX_NUM_SAMPLES)
    assert len(env.possible_agents) == MAX_NUM_AGENTS


def _state(env) -> tuple:
    """What a reset would change: the turn, the phase, the games played and the game's record."""
    raw = env.unwrapped
    game = raw.current_game()
    return (
        getattr(raw, "agent_selection", None),
        raw.phase,
        raw.games_played,
        (game.index, game.initiator, game.imitator),
        None if game.demonstration is None else game.demonstration.tobytes(),
    )


@pytest.mark.parametrize("seed", [np.int64(5), np.uint8(5), np.int32(5), 5])
def test_reset_takes_any_integer_seed_and_numpy_ones_equal_python_ones(seed):
    env, reference = imitation_game_v0.env(), imitation_game_v0.env()
    env.reset(seed=seed)
    reference.reset(seed=5)
    for _ in range(6):
        assert np.array_equal(env.last()[0]["trajectory"], reference.last()[0]["trajectory"])
        env.step(make_action())
        reference.step(make_action())


@pytest.mark.parametrize(
    ("seed", "error"),
    [
        (True, TypeError),
        (np.bool_(True), TypeError),
        (-1, ValueError),
        (np.int64(-3), ValueError),
        (1.0, TypeError),
        ("5", TypeError),
    ],
)
def test_a_refused_reset_of_a_fresh_env_leaves_it_unreset(seed, error):
    env = imitation_game_v0.env()
    with pytest.raises(error, match="seed"):
        env.reset(seed=seed)
    # PettingZoo's wrapper would now step an env that was never reset (AttributeError: agents)
    with pytest.raises(Exception, match="reset") as raised:
        env.step(make_action())
    assert not isinstance(raised.value, AttributeError)
    env.reset(seed=0)
    env.step(make_action())


@pytest.mark.parametrize("make", [imitation_game_v0.env, imitation_game_v0.parallel_env])
def test_a_refused_reset_mid_episode_changes_nothing(make):
    env = make()
    env.reset(seed=3)
    if hasattr(env, "agent_selection"):
        env.step(make_action())
    else:
        env.step({agent: make_action() for agent in env.agents})
    before = _state(env)
    for seed, options in ((True, None), (-1, None), (0, "options")):
        with pytest.raises((TypeError, ValueError)):
            env.reset(seed=seed, options=options)
        assert _state(env) == before


def test_parallel_step_refuses_non_dict_actions_clearly():
    env = imitation_game_v0.parallel_env()
    env.reset(seed=0)
    before = _state(env)
    action = make_action()
    for bad in ([action, action], None, action, "agent_0"):
        with pytest.raises(TypeError, match="actions must be a dict"):
            env.step(bad)
        assert _state(env) == before
    env.step({agent: action for agent in env.agents})


def test_parallel_env_refuses_positional_arguments():
    with pytest.raises(TypeError, match="keyword arguments only"):
        imitation_game_v0.parallel_env(2)


def test_observing_an_unknown_agent_is_refused():
    env = imitation_game_v0.env()
    env.reset(seed=0)
    for agent in ("agent_9", 3, None):
        with pytest.raises(ValueError, match="unknown agent"):
            env.observe(agent)


def test_observing_none_after_the_last_game_is_refused():
    """After the last game nobody acts; observe(None) used to return an acting agent's view."""
    env = imitation_game_v0.env(num_games=1, feedback=False)
    env.reset(seed=0)
    for _ in range(3):  # DEMONSTRATE, IMITATE, JUDGE
        env.step(make_action())
    assert all(env.truncations.values())
    with pytest.raises(ValueError, match="unknown agent None"):
        env.observe(None)
