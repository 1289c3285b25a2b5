"""Intents for learned initiators in the AEC loop: the adapter of a trained actor."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.agents.rollout import play
from baselines.reproduction.population import measure
from baselines.rl.intent import IntentPolicy
from imitation_env import imitation_game_v0
from imitation_env.imitation_game_v0 import Phase

T = 50
TRAJECTORY_AT = 14  # phase (5), verdict (3), own demonstration (6)


def test_the_seat_sees_the_environments_flat_encoding_with_its_intent():
    seen: list[np.ndarray] = []

    def actor(observation):
        seen.append(observation)
        return np.zeros(7, dtype=np.float32)

    env = imitation_game_v0.env(num_games=6, intents=3)
    flat_space = imitation_game_v0.env(num_games=6, intents=3, obs_type="flat").observation_space
    infos: list[dict] = []
    play(env, {a: IntentPolicy(actor, 3) for a in env.possible_agents}, 2, infos.append)
    assert len(seen) == 6 * 4
    for observation in seen:  # the env's intent, where the env's flat encoding has it
        assert observation in flat_space("agent_0")
        demonstrating = observation[Phase.DEMONSTRATE] == 1.0
        assert observation[-3:].sum() == (1.0 if demonstrating else 0.0)
    demonstrated = [int(np.argmax(o[-3:])) for o in seen if o[Phase.DEMONSTRATE] == 1.0]
    assert demonstrated == [info["intent"] for info in infos]


def test_without_the_environments_intent_the_seat_draws_its_own_in_demonstrate_only():
    seen: list[np.ndarray] = []

    def actor(observation):
        seen.append(observation)
        return np.zeros(7, dtype=np.float32)

    def run():
        seen.clear()
        seats = {f"agent_{i}": IntentPolicy(actor, 4) for i in range(2)}
        play(imitation_game_v0.env(num_games=8), seats, 5, lambda info: None)
        return np.stack(seen)

    first = run()
    assert first.shape == (8 * 4, TRAJECTORY_AT + 3 * T + 4)
    demonstrating = first[:, Phase.DEMONSTRATE] == 1.0
    np.testing.assert_array_equal(first[:, -4:].sum(axis=1), demonstrating.astype(np.float32))
    np.testing.assert_array_equal(run(), first)  # seeded from the bodies' streams
    with pytest.raises(ValueError, match="intents"):
        IntentPolicy(lambda x: x, intents=-1)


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
