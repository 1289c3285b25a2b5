"""Intents for learned initiators: the encoding, the parallel wrapper and the AEC adapter."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.reproduction.population import measure
from baselines.rl.intent import IntentParallel, IntentPolicy, with_intent
from imitation_env import imitation_game_v0
from imitation_env.flat import FlatSeatsParallel
from imitation_env.imitation_game_v0 import Phase

T = 50
TRAJECTORY_AT = 14  # phase (5), verdict (3), own demonstration (6)


def test_intent_is_a_one_hot_in_demonstrate_only():
    rng = np.random.default_rng(0)
    flat = np.arange(4, dtype=np.float32)
    out = with_intent(flat, Phase.DEMONSTRATE, 3, rng)
    assert out.shape == (7,)
    np.testing.assert_array_equal(out[:4], flat)
    assert out[4:].sum() == 1.0
    for phase in (Phase.IDLE, Phase.IMITATE, Phase.JUDGE, Phase.FEEDBACK):
        assert with_intent(flat, phase, 3, rng)[4:].sum() == 0.0
    assert with_intent(flat, Phase.DEMONSTRATE, 0, rng).shape == (4,)
    with pytest.raises(ValueError, match="intents"):
        IntentPolicy(lambda x: x, intents=-1)


def test_parallel_wrapper_extends_the_space_and_repeats_under_a_seed():
    def run(seed):
        env = IntentParallel(FlatSeatsParallel(imitation_game_v0.parallel_env(num_games=6)), 4)
        assert env.observation_space("agent_0").shape == (14 + 3 * T + 4,)
        observations, _ = env.reset(seed=seed)
        seen = []
        while env.agents:
            for obs in observations.values():
                assert obs in env.observation_space("agent_0")
                assert obs[-4:].sum() == (1.0 if obs[Phase.DEMONSTRATE] == 1.0 else 0.0)
            seen.append(np.concatenate([observations[a][-4:] for a in sorted(observations)]))
            actions = {a: np.zeros(7, dtype=np.float32) for a in env.agents}
            observations, *_ = env.step(actions)
        return np.stack(seen)

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))


def test_the_wrappers_intents_are_not_drawn_from_the_games_stream():
    # reset(seed) seeds the game's stream too; intents drawn from a copy of it would repeat the
    # numbers of the game's cameras and noise
    env = IntentParallel(FlatSeatsParallel(imitation_game_v0.parallel_env(num_games=6)), 4)
    env.reset(seed=7)
    drawn = env.rng.integers(4, size=64)
    game_stream = np.random.default_rng(7).integers(4, size=64)  # the game's: gymnasium seeding
    assert not np.array_equal(drawn, game_stream)
    env.reset(seed=7)
    np.testing.assert_array_equal(env.rng.integers(4, size=64), drawn)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)


MOTIONS = np.array(  # four distinct normalised motions (start, end)
    [
        [0.5, 0.0, -0.3, 0.7, 0.4, -0.2],
        [0.5, 0.0, -0.3, 0.6, -0.5, 0.1],
        [0.2, 0.6, -0.1, 0.6, 0.0, -0.4],
        [0.3, -0.6, 0.2, 0.8, 0.2, -0.5],
    ]
)


def _scripted(observation: np.ndarray, intents: int) -> np.ndarray:
    """Intent k -> motion k; imitation: O1's end points (normalised action frame)."""
    action = np.zeros(7, dtype=np.float32)
    if observation[Phase.DEMONSTRATE] == 1.0:
        intent = int(np.argmax(observation[-intents:])) if intents else 0
        action[:6] = MOTIONS[intent]
    elif observation[Phase.IMITATE] == 1.0:
        trajectory = observation[TRAJECTORY_AT : TRAJECTORY_AT + 3 * T].reshape(T, 3)
        action[:6] = np.concatenate([trajectory[0], trajectory[-1]])
    action[6] = 1.0
    return action


def test_a_scripted_repertoire_through_intents_earns_its_bits_and_none_without():
    def population(intents):
        return {
            f"agent_{i}": IntentPolicy(lambda o, k=intents: _scripted(o, k), intents)
            for i in range(2)
        }

    with_intents = measure(population(4), seed=1000, num_games=160, last=80)
    assert with_intents["motions"] == 4
    assert with_intents["bits"] > 1.5
    without = measure(population(0), seed=1000, num_games=160, last=80)
    assert without["motions"] == 1
    assert without["bits"] < 0.3
