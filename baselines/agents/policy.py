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
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from imitation_env.body import Body

__all__ = ["Policy", "Seat"]


@dataclass(frozen=True)
class Seat:
    """What a policy is bound to for one episode: its agent, that agent's body, the action space."""

    agent: str
    body: Body
    action_space: spaces.Box


class Policy(ABC):
    """A player of one seat of the imitation game.

    ``agent``, ``body`` and ``action_space`` are those of the :class:`Seat` given to :meth:`bind`;
    reading them before the policy is bound raises ``ValueError``.
    """

    _seat: Seat | None = None

    def bind(self, agent: str, body: Body, action_space: spaces.Box) -> None:
        """Seat the policy as ``agent`` for a new episode, with its body and the action space.

        Stateful policies forget the previous episode here (the paper's agents start empty).
        """
        self._seat = Seat(agent, body, action_space)

    @property
    def bound(self) -> bool:
        """Return whether :meth:`bind` has seated the policy."""
        return self._seat is not None

    @property
    def seat(self) -> Seat:
        """Return the seat the policy is bound to; ``ValueError`` if it is not bound."""
        if self._seat is None:
            raise ValueError(
                f"{type(self).__name__} is not bound: call bind(agent, body, action_space)"
            )
        return self._seat

    @property
    def agent(self) -> str:
        """Return the name of the agent whose seat this policy plays."""
        return self.seat.agent

    @property
    def body(self) -> Body:
        """Return the bound agent's body (its arm, camera, noise and random stream)."""
        return self.seat.body

    @property
    def action_space(self) -> spaces.Box:
        """Return the environment's action space (7,) of the bound agent."""
        return self.seat.action_space

    @abstractmethod
    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Return the action (7,) float32 for ``observation`` (a dict of the observation space)."""

    def categories(self) -> np.ndarray | None:
        """Return the policy's action categories as actions ``(K, 6)`` (action frame, metres).

        ``None`` for policies without categories (random, most learned policies).
        """
        return None
