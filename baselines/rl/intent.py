"""An intent for learned initiators: the random draw the paper's agents make, given to a policy.

The paper's initiator "selects a random action category a from its memory" (section 3): its variety
comes from its own random stream. A deterministic learned policy has none: in ``DEMONSTRATE`` its
flat observation is always the same (the phase alone), so it demonstrates one motion, and under
``reward="discrimination"`` one motion earns nothing. An *intent* supplies the missing draw: when an
agent demonstrates, ``M`` extra observation components hold a one-hot of an intent drawn uniformly
from the seat's own stream (zeros at every other turn). A policy can then map intents to motions,
a repertoire of up to ``M`` motions; whether it does, and whether the population shares them, is
what the measures of :mod:`baselines.reproduction.population` say. The environment is unchanged.

* :class:`IntentParallel`: a PettingZoo parallel wrapper of a flat-observation game
  (:class:`~imitation_env.flat.FlatSeatsParallel`) appending the intent, for training.
* :class:`IntentPolicy`: the same encoding in the AEC loop (:func:`baselines.agents.rollout.play`),
  for any ``actor`` mapping one flat observation with its intent to a flat action (7,) in
  ``[-1, 1]``, so a learned population plays next to the paper's agents.

Both draw intents from a stream of their own, seeded once, so seeded runs repeat exactly: the
wrapper's from the seed of ``reset(seed=...)`` under a name of its own
(:func:`imitation_env.seeding.named_stream`, apart from the game's stream, which that seed also
seeds), the policy's from ``body.rng`` at ``bind`` (a child stream).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from baselines.agents.policy import Policy
from imitation_env.body import Body
from imitation_env.flat import RoleCodec
from imitation_env.imitation_game_v0 import Phase
from imitation_env.seeding import child_seed, named_stream

__all__ = ["IntentParallel", "IntentPolicy", "extended_space", "with_intent"]

# The intent stream's name: reset(seed) also seeds the game's own stream, and the same seed must not
# give the intents the numbers of the game's cameras and noise.
_INTENT_STREAM = 0x17E


def _check_intents(intents: int) -> int:
    if isinstance(intents, bool) or not isinstance(intents, int | np.integer) or intents < 0:
        raise ValueError(f"intents must be an integer >= 0, got {intents!r}")
    return int(intents)


def with_intent(flat: np.ndarray, phase: int, intents: int, rng: np.random.Generator) -> np.ndarray:
    """Return ``flat`` (D,) float32 with ``intents`` components appended: a one-hot in DEMONSTRATE.

    The intent is drawn uniformly from ``rng`` in ``DEMONSTRATE`` only (zeros otherwise).
    """
    out = np.zeros(flat.shape[0] + intents, dtype=np.float32)
    out[: flat.shape[0]] = flat
    if intents and phase == Phase.DEMONSTRATE:
        out[flat.shape[0] + int(rng.integers(intents))] = 1.0
    return out


def extended_space(space: spaces.Box, components: int) -> spaces.Box:
    """Return the flat ``space`` (D,) extended by ``components`` one-hot components, each in [0, 1]."""
    low = np.concatenate([space.low, np.zeros(components, dtype=np.float32)])
    high = np.concatenate([space.high, np.ones(components, dtype=np.float32)])
    return spaces.Box(low, high, dtype=np.float32)


class IntentParallel(BaseParallelWrapper):
    """Appends an intent (module docstring) to a flat parallel game's observations.

    ``env``'s observations must be flat Boxes whose first 5 components are the phase one-hot
    (the :class:`~imitation_env.flat.RoleCodec` ``role="any"`` layout).
    """

    def __init__(self, env: ParallelEnv, intents: int) -> None:
        super().__init__(env)
        self.intents = _check_intents(intents)
        self._spaces = {
            a: extended_space(env.observation_space(a), self.intents) for a in env.possible_agents
        }
        self.rng = np.random.default_rng()

    def observation_space(self, agent: str) -> spaces.Box:
        return self._spaces[agent]

    def _extend(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {
            agent: with_intent(obs, int(np.argmax(obs[: len(Phase)])), self.intents, self.rng)
            for agent, obs in observations.items()
        }

    def reset(self, seed: int | None = None, options: dict | None = None):
        observations, infos = self.env.reset(seed=seed, options=options)  # it checks the seed
        if seed is not None:
            self.rng = named_stream(seed, _INTENT_STREAM)
        return self._extend(observations), infos

    def step(self, actions: dict[str, Any]):
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        return self._extend(observations), rewards, terminations, truncations, infos


class IntentPolicy(Policy):
    """A flat-observation actor with an intent, playing one seat of the AEC game.

    ``actor(observation)`` takes the flat observation with its intent (``(14 + 3 T + M,)``
    float32) and returns the flat action (7,) in ``[-1, 1]`` (normalised motion, verdict); the
    :class:`RoleCodec` (``role="any"``, ``frame``) encodes and decodes, as in training.
    """

    def __init__(
        self, actor: Callable[[np.ndarray], np.ndarray], intents: int, frame: str = "action"
    ) -> None:
        if not callable(actor):
            raise TypeError(f"actor must be callable, got {type(actor).__name__}")
        self.actor = actor
        self.intents = _check_intents(intents)
        self.frame = frame
        self.codec: RoleCodec | None = None

    def bind(self, agent: str, body: Body, action_space: spaces.Box) -> None:
        """Seat the actor: a fresh codec, and an intent stream seeded from ``body.rng``."""
        super().bind(agent, body, action_space)
        self.codec = RoleCodec("any", body.num_samples, action_space, self.frame)
        self.rng = np.random.default_rng(child_seed(body.rng))

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Return the game's action (7,) float32 for this turn."""
        if self.codec is None:
            raise ValueError("IntentPolicy is not bound: call bind(agent, body, space)")
        phase = int(observation["phase"])
        flat = with_intent(self.codec.encode(observation, self.body), phase, self.intents, self.rng)
        return self.codec.decode(np.asarray(self.actor(flat), dtype=np.float64), phase)
