"""The one interface every player of the imitation game implements.

A :class:`Policy` plays one seat (one agent) of the environment. The rollout binds it to its agent
once per episode, then calls :meth:`Policy.act` at each of that agent's turns with the observation the
environment gave (see :mod:`imitation_env.imitation_game_v0` for the phases). The paper's
category learners, the random policy and learned policies (Stable-Baselines3, RLlib) all fit it, so a
rollout can seat any mix of them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from imitation_env.body import Body

__all__ = ["Policy"]


class Policy(ABC):
    """A player of one seat of the imitation game."""

    agent: str | None = None
    body: Body | None = None
    action_space: spaces.Box | None = None

    def bind(self, agent: str, body: Body, action_space: spaces.Box) -> None:
        """Seat the policy as ``agent`` for a new episode, with its body and the action space.

        Stateful policies forget the previous episode here (the paper's agents start empty).
        """
        self.agent = agent
        self.body = body
        self.action_space = action_space

    @abstractmethod
    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Return the action (7,) float32 for ``observation`` (a dict of the observation space)."""

    def categories(self) -> np.ndarray | None:
        """Return the policy's action categories as actions ``(K, 6)`` (action frame, metres).

        ``None`` for policies without categories (random, most learned policies).
        """
        return None
