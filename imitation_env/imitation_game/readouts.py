"""Read-only views of the game, shared by the AEC and the parallel environment.

:class:`GameReadouts` is the mixin of both PettingZoo classes
(:mod:`~imitation_env.imitation_game.aec`, :mod:`~imitation_env.imitation_game.parallel`): their
spaces and the settings and state of the :class:`~imitation_env.imitation_game.core.Game` they
hold, read without changing it.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TypeVar

import numpy as np
from gymnasium import spaces

from imitation_env.imitation_game.config import GameConfig
from imitation_env.imitation_game.core import Game, GameRecord
from imitation_env.noise import Noise
from imitation_env.protocol import Phase
from imitation_env.robot import Arm

__all__ = ["GameReadouts"]

_Environment = TypeVar("_Environment", bound="GameReadouts")


class GameReadouts:
    """Read-only views of the game, shared by the AEC and the parallel environment."""

    game: Game

    @classmethod
    def from_config(
        cls: type[_Environment], config: GameConfig, render_mode: str | None = None
    ) -> _Environment:
        """Return the environment of ``config`` (an instance of the class it is called on)."""
        if not isinstance(config, GameConfig):
            raise TypeError(f"config must be a GameConfig, got {type(config).__name__}")
        return cls(render_mode=render_mode, **config.as_kwargs())  # type: ignore[call-arg]

    def observation_space(self, agent: str) -> spaces.Dict | spaces.Box:
        """Every agent's observation space (one for all: agents differ only in their bodies)."""
        return self.game.observation_space

    def action_space(self, agent: str) -> spaces.Box:
        """Every agent's action space (metres, or normalized, as ``action_type`` says)."""
        return self.game.action_space

    @property
    def arm(self) -> Arm:
        """The arm every agent has (the bodies differ in their cameras and streams, not their arms)."""
        return self.game.arm

    @property
    def feedback(self) -> bool:
        """Whether the imitator observes the verdict (the game of section 3) or not (section 5.2)."""
        return self.game.feedback

    @property
    def calibrated(self) -> bool:
        """Whether every agent knows its camera's transform (``Body.to_action_frame``)."""
        return self.game.calibrated

    @property
    def num_samples(self) -> int:
        """T, the number of samples of every trajectory and observation."""
        return self.game.num_samples

    @property
    def num_games(self) -> int:
        """The number of games of an episode."""
        return self.game.num_games

    # Not named ``max_cycles``: PettingZoo's ``parallel_api_test`` assigns ``env.max_cycles =
    # num_cycles`` before it runs, which a read-only property refuses (AttributeError), and a
    # writable one would let that assignment change the limit of a running episode.
    @property
    def cycle_limit(self) -> int | None:
        """The constructor's ``max_cycles``: the steps after which every agent is truncated, or None."""
        return self.game.max_cycles

    @property
    def config(self) -> GameConfig:
        """The environment's settings (frozen: read them, or ``replace`` them into a new env's)."""
        return self.game.config

    @property
    def intents(self) -> int:
        """M, the number of intents of the initiator's ``DEMONSTRATE`` observation (0: none)."""
        return self.game.intents

    @property
    def similarity_weight(self) -> float:
        """The similarity shaping's weight (1 / m) of the next step (0 without shaping)."""
        return self.game.config.similarity_weight(self.game.lifetime_steps)

    @property
    def games_played(self) -> int:
        """The number of games finished in this episode."""
        return self.game.games_played

    @property
    def phase(self) -> Phase:
        """The phase of the game being played (``IDLE`` once the episode is over)."""
        return self.game.phase

    @property
    def np_random(self) -> np.random.Generator:
        """The game's own random stream (pairs, noise draws), as Gymnasium envs expose theirs."""
        return self.game.np_random

    @property
    def execution_noise(self) -> Noise:
        """The execution noise of every agent's arm."""
        return self.game.execution_noise

    @property
    def observation_noise(self) -> Noise:
        """The observation noise of every agent's camera."""
        return self.game.observation_noise

    def current_game(self) -> GameRecord:
        """Return a copy of the record of the game being played; RuntimeError before a reset."""
        return replace(self.game.playing())

    @property
    def state_space(self) -> spaces.Box:
        """The ``Box`` of :meth:`state` (see imitation_env.imitation_game_v0)."""
        return self.game.state_space

    def state(self) -> np.ndarray:
        """Return the global state for centralised critics (float32, see imitation_env.imitation_game_v0)."""
        return self.game.state()
