"""PettingZoo's own tests over every obs_type x action_type x N x feedback x calibrated.

The full matrix (32 configurations; 24 for the api, parallel api, seed and render checks, which
tests/test_env.py runs on the 8 Dict-and-metres ones) is the slow tier; the default run takes a
slice that covers every value of every axis at least once, the flat and normalised modes in both
APIs.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    parallel_api_test,
    parallel_seed_test,
    performance_benchmark,
    render_test,
    seed_test,
    state_test,
)

from imitation_env import imitation_game_v0

AXES = list(
    itertools.product(
        ("dict", "flat"), ("metres", "normalized"), (2, 5), (True, False), (True, False)
    )
)
# obs, action, N, feedback, calibrated: every axis value at least once, flat + normalised both ways
SLICE = {
    ("flat", "normalized", 2, True, True),
    ("flat", "normalized", 5, False, False),
    ("dict", "normalized", 5, True, False),
    ("flat", "metres", 2, False, True),
}


def _matrix(default_slice: set) -> list:
    params = []
    for obs_type, action_type, n, feedback, calibrated in AXES:
        key = (obs_type, action_type, n, feedback, calibrated)
        name = (
            f"{obs_type}-{action_type}-n{n}-{'fb' if feedback else 'nofb'}-"
            f"{'cal' if calibrated else 'uncal'}"
        )
        kwargs = dict(
            obs_type=obs_type,
            action_type=action_type,
            num_agents=n,
            feedback=feedback,
            calibrated=calibrated,
        )
        marks = [] if key in default_slice else [pytest.mark.slow]
        params.append(pytest.param(kwargs, id=name, marks=marks))
    return params


MATRIX = _matrix(SLICE)
# tests/test_env.py runs PettingZoo's api, parallel api, seed and render tests on every
# Dict-and-metres variant already (longer episodes, in the default run): those tests take the
# other 24 here. (The picture rendered is of the game, whatever the encodings.)
OTHER_ENCODINGS = [
    p for p in MATRIX if (p.values[0]["obs_type"], p.values[0]["action_type"]) != ("dict", "metres")
]
# The benchmark runs 5 s whatever the configuration: one in the default run.
BENCHMARK_MATRIX = _matrix({("flat", "normalized", 2, True, True)})


@pytest.mark.parametrize("kwargs", OTHER_ENCODINGS)
def test_api(kwargs):
    api_test(imitation_game_v0.env(num_games=120, **kwargs), num_cycles=600)


@pytest.mark.parametrize("kwargs", OTHER_ENCODINGS)
def test_parallel_api(kwargs):
    parallel_api_test(imitation_game_v0.parallel_env(num_games=120, **kwargs), num_cycles=600)


@pytest.mark.parametrize("kwargs", OTHER_ENCODINGS)
def test_seed(kwargs):
    seed_test(lambda: imitation_game_v0.env(num_games=60, **kwargs), num_cycles=150)
    parallel_seed_test(
        lambda: imitation_game_v0.parallel_env(num_games=60, **kwargs), num_cycles=150
    )


@pytest.mark.parametrize("kwargs", MATRIX)
def test_state(kwargs):
    state_test(
        imitation_game_v0.env(num_games=60, **kwargs),
        imitation_game_v0.parallel_env(num_games=60, **kwargs),
        num_cycles=150,
    )


@pytest.mark.parametrize("kwargs", MATRIX)
def test_max_cycles(kwargs):
    """The documented equivalent of ``max_cycles_test``: its parallel half as PettingZoo writes it,
    and for the AEC env (one agent acts per cycle) max_cycles live steps then one dead step each."""
    max_cycles = 9
    parallel = imitation_game_v0.parallel_env(max_cycles=max_cycles, **kwargs)
    parallel.reset(seed=0)
    for step in range(max_cycles + 10):  # noqa: B007 (used after the loop, as PettingZoo's test)
        _, _, terminations, truncations, _ = parallel.step(
            {a: parallel.action_space(a).sample() for a in parallel.agents}
        )
        if all(t or u for t, u in zip(terminations.values(), truncations.values(), strict=True)):
            break
    assert step + 1 == max_cycles
    env = imitation_game_v0.env(max_cycles=max_cycles, **kwargs)
    env.reset(seed=0)
    live = np.zeros(len(env.possible_agents), dtype=int)
    dead = np.zeros(len(env.possible_agents), dtype=int)
    for agent in env.agent_iter():
        *_, termination, truncation, _ = env.last()
        index = env.possible_agents.index(agent)
        if termination or truncation:
            dead[index] += 1
            env.step(None)
        else:
            live[index] += 1
            env.step(env.action_space(agent).sample())
    assert live.sum() == max_cycles
    assert dead.tolist() == [1] * len(env.possible_agents)


@pytest.mark.parametrize("kwargs", OTHER_ENCODINGS)
def test_render(kwargs):
    render_test(
        lambda render_mode: imitation_game_v0.env(num_games=5, render_mode=render_mode, **kwargs)
    )


@pytest.mark.parametrize("kwargs", BENCHMARK_MATRIX)
def test_performance_benchmark(kwargs):
    performance_benchmark(imitation_game_v0.env(num_games=50, **kwargs))
