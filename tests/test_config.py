"""GameConfig: the one list of the environment's settings, and the constructors built on it."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from imitation_env import imitation_game_v0
from imitation_env.imitation_game_v0 import GameConfig


def _settings(signature: inspect.Signature) -> list[tuple[str, object]]:
    return [
        (name, parameter.default)
        for name, parameter in signature.parameters.items()
        if name not in ("self", "render_mode")
    ]


def test_raw_env_signature_is_the_configs_fields_with_their_defaults():
    signature = inspect.signature(imitation_game_v0.raw_env.__init__)
    fields = [(f.name, f.default) for f in dataclasses.fields(GameConfig)]
    assert _settings(signature) == fields
    assert signature.parameters["render_mode"].default is None


def test_the_config_normalises_and_is_frozen():
    config = GameConfig(num_agents=np.int64(3), feedback=np.bool_(False), execution_noise=1)
    assert config.num_agents == 3
    assert type(config.num_agents) is int
    assert config.feedback is False
    assert type(config.execution_noise) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.num_agents = 4  # type: ignore[misc]


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        ({"num_agents": 1}, ValueError, "num_agents must be in"),
        ({"num_agents": 2.0}, TypeError, "num_agents must be an integer"),
        ({"feedback": 1}, TypeError, "feedback must be a bool"),
        ({"execution_noise": float("nan")}, ValueError, "execution_noise must be a finite"),
        ({"observation_noise": -1.0}, ValueError, "observation_noise must be >= 0"),
        ({"reward": "money"}, ValueError, "reward must be one of"),
        ({"pairing": "fixed", "num_agents": 3}, ValueError, 'pairing="fixed" needs'),
        ({"frame": "action"}, ValueError, 'frame applies to obs_type="flat"'),
        ({"max_cycles": 0}, ValueError, "max_cycles must be >= 1"),
    ],
)
def test_the_config_refuses_bad_values_naming_them(changes, error, message):
    with pytest.raises(error, match=message):
        GameConfig(**changes)
    with pytest.raises(error, match=message):
        imitation_game_v0.raw_env(**changes)


def test_unknown_settings_list_the_valid_names_in_every_constructor():
    for build in (imitation_game_v0.env, imitation_game_v0.parallel_env, GameConfig.from_kwargs):
        with pytest.raises(TypeError, match=r"unknown argument\(s\) \['n_agents'\].*num_agents"):
            build(n_agents=3)
    with pytest.raises(TypeError, match="unknown argument"):
        GameConfig().replace(n_agents=3)


def test_make_builds_each_api_from_a_config_with_the_same_games():
    config = GameConfig(num_agents=3, num_games=5, obs_type="flat")
    aec = imitation_game_v0.make(config)
    raw = imitation_game_v0.make(config, api="raw")
    parallel = imitation_game_v0.make(config, api="parallel")
    assert isinstance(raw, imitation_game_v0.raw_env)
    assert isinstance(parallel, imitation_game_v0.parallel_env)
    assert aec.unwrapped.num_games == raw.num_games == parallel.num_games == 5
    aec.reset(seed=4)
    raw.reset(seed=4)
    np.testing.assert_array_equal(aec.state(), raw.state())
    with pytest.raises(ValueError, match="api must be one of"):
        imitation_game_v0.make(config, api="gym")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="config must be a GameConfig"):
        imitation_game_v0.make({"num_agents": 2})  # type: ignore[arg-type]


def test_as_kwargs_round_trips_through_the_constructors():
    config = GameConfig(num_agents=4, reward="similarity", max_cycles=9)
    assert GameConfig(**config.as_kwargs()) == config
    assert imitation_game_v0.raw_env(**config.as_kwargs()).cycle_limit == 9
    assert config.replace(num_agents=2).num_agents == 2


def test_checked_arguments_checks_only_what_is_given():
    assert imitation_game_v0.checked_arguments(num_agents=np.int32(3)) == {"num_agents": 3}
    with pytest.raises(ValueError, match="num_samples"):
        imitation_game_v0.checked_arguments(num_samples=1)


@pytest.mark.parametrize("action_type", ["metres", "normalized"])
@pytest.mark.parametrize("dtype", [np.float16, np.longdouble, np.int16, np.uint8])
def test_every_real_dtype_is_read_as_float64(dtype, action_type):
    env = imitation_game_v0.raw_env(num_games=2, action_type=action_type)
    reference = imitation_game_v0.raw_env(num_games=2, action_type=action_type)
    env.reset(seed=3)
    reference.reset(seed=3)
    action = np.zeros(7, dtype=dtype)
    env.step(action)
    reference.step(action.astype(np.float64))
    np.testing.assert_array_equal(env.current_game().motion, reference.current_game().motion)


@pytest.mark.parametrize("action_type", ["metres", "normalized"])
@pytest.mark.parametrize("dtype", [np.complex64, np.bool_, object])
def test_a_dtype_that_is_not_real_is_refused_naming_the_agent(dtype, action_type):
    env = imitation_game_v0.raw_env(num_games=2, action_type=action_type)
    env.reset(seed=3)
    before = env.state()
    with pytest.raises(ValueError, match=r"action of agent_\d in phase DEMONSTRATE: dtype"):
        env.step(np.zeros(7, dtype=dtype))
    np.testing.assert_array_equal(env.state(), before)


def test_a_longdouble_beyond_float64_is_refused_as_infinite():
    env = imitation_game_v0.raw_env(num_games=2)
    env.reset(seed=3)
    action = np.zeros(7, dtype=np.longdouble)
    if np.finfo(np.longdouble).max <= np.finfo(np.float64).max:
        pytest.skip("longdouble is float64 on this platform")
    action[0] = np.longdouble(np.finfo(np.float64).max) * 4
    with pytest.raises(ValueError, match="NaN or infinity"):
        env.step(action)
