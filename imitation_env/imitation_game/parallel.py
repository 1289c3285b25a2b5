"""The imitation game as a PettingZoo parallel environment: every agent acts at every step.

One step is one phase of one game, as in the AEC environment
(:mod:`imitation_env.imitation_game.aec`), which this one drives; only the acting agent's action is
read. The specification is :mod:`imitation_env.imitation_game_v0`'s docstring.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from pettingzoo import ParallelEnv

from imitation_env.body import Body
from imitation_env.imitation_game.aec import METADATA, checked_render_mode, raw_env
from imitation_env.imitation_game.config import GameConfig
from imitation_env.imitation_game.readouts import GameReadouts

__all__ = ["parallel_env"]


class parallel_env(GameReadouts, ParallelEnv):
    """The imitation game, parallel API: every agent acts at every step; one phase per step.

    Only the acting agent's action is read (all actions must still lie in the action space); every
    agent is present at every step, with the same spaces, as SuperSuit's vector wrappers require.
    The keyword arguments are :class:`~imitation_env.imitation_game.config.GameConfig`'s fields
    and ``render_mode``; an unknown one raises ``TypeError`` listing them.
    """

    metadata: ClassVar[dict[str, Any]] = METADATA

    def __init__(self, *args: Any, render_mode: str | None = None, **kwargs: Any) -> None:
        if args:  # parallel_env(2) must not make 2 the render mode
            raise TypeError(
                f"parallel_env takes keyword arguments only (e.g. num_agents=2), got {args!r}"
            )
        render_mode = checked_render_mode(render_mode)  # before the settings' combinations
        self._aec = raw_env.from_config(GameConfig.from_kwargs(**kwargs), render_mode)
        self.game = self._aec.game
        self.render_mode = render_mode
        self.possible_agents = list(self.game.agents)
        self.agents: list[str] = []

    def body(self, agent: str) -> Body:
        """Return ``agent``'s body (arm, camera, noise, own stream); valid until the next reset."""
        return self._aec.body(agent)

    def reset(self, seed: int | None = None, options: dict | None = None):
        self.game.reset(seed, options)
        self.agents = list(self.possible_agents)
        observations = {agent: self.game.observe(agent) for agent in self.agents}
        return observations, {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, Any]):
        if not isinstance(actions, Mapping):
            raise TypeError(
                f"actions must be a dict of agent name -> action, got {type(actions).__name__}"
            )
        if not self.agents:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(f"actions missing for {missing} (every agent acts at every step)")
        unknown = [agent for agent in actions if agent not in self.agents]
        if unknown:
            raise ValueError(f"actions given for unknown agent(s) {unknown}")
        checked = {agent: self.game.game_action(agent, actions[agent]) for agent in self.agents}
        rewards, finished = self.game.advance(checked[self.game.actor])
        infos = {agent: ({} if finished is None else dict(finished)) for agent in self.agents}
        done = self.game.over
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        observations = {agent: self.game.observe(agent) for agent in self.agents}
        if done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        return self._aec.render()

    def close(self) -> None:
        self._aec.close()
