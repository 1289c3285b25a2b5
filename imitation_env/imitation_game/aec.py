"""The imitation game as a PettingZoo AEC environment: one phase of one game per step.

:class:`raw_env` turns the steps of :class:`~imitation_env.imitation_game.core.Game` into the AEC
API; :func:`env` adds the order checks PettingZoo's environments come with
(:mod:`imitation_env.imitation_game.order`). The specification is
:mod:`imitation_env.imitation_game_v0`'s docstring.
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

import numpy as np
from pettingzoo import AECEnv

from imitation_env.body import Body
from imitation_env.imitation_game.config import GameConfig
from imitation_env.imitation_game.core import Game
from imitation_env.imitation_game.order import OrderEnforcing
from imitation_env.imitation_game.readouts import GameReadouts
from imitation_env.motions import DISCRIMINATION_WINDOW
from imitation_env.noise import NoiseMode
from imitation_env.vision import Layout

__all__ = ["METADATA", "env", "raw_env"]

METADATA: dict[str, Any] = {
    "name": "imitation_game_v0",
    "render_modes": ["human", "rgb_array"],
    "render_fps": 2,
}
"""The environments' PettingZoo metadata (name, render modes)."""


def checked_render_mode(render_mode: Any) -> str | None:
    """Return ``render_mode`` if it is None or one of :data:`METADATA`'s; ValueError otherwise."""
    if render_mode is not None and (
        not isinstance(render_mode, str) or render_mode not in METADATA["render_modes"]
    ):
        raise ValueError(
            f"render_mode must be None or one of {METADATA['render_modes']}, got {render_mode!r}"
        )
    return render_mode


def _show(frame: np.ndarray, state: dict[str, Any]) -> None:
    """Show ``frame`` in a matplotlib window (render_mode="human").

    On a backend that cannot open a window (no display: matplotlib falls back to Agg), warn once
    with a ``RuntimeWarning`` naming the backend and ``render_mode="rgb_array"``, then do nothing.
    """
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib.backend_bases import FigureManagerBase

    if "image" not in state:
        figure = plt.figure("imitation_game_v0")
        state["image"] = figure.add_subplot().imshow(frame)
        figure.axes[0].set_axis_off()
        # Interactive backends subclass the manager; the non-interactive ones use the base class.
        if type(figure.canvas.manager) is FigureManagerBase:
            warnings.warn(
                f"render_mode='human' shows nothing: matplotlib's backend {matplotlib.get_backend()!r}"
                " cannot open a window (no display?); use render_mode='rgb_array' for the frames",
                RuntimeWarning,
                stacklevel=4,
            )
    else:
        state["image"].set_data(frame)
    plt.pause(0.001)


class raw_env(GameReadouts, AECEnv):
    """The imitation game, AEC API: one phase of one game per step (see ``imitation_game_v0``).

    The keyword arguments are the fields of :class:`~imitation_env.imitation_game.config.
    GameConfig`, with its defaults, and ``render_mode``.
    """

    metadata: ClassVar[dict[str, Any]] = METADATA

    def __init__(
        self,
        num_agents: int = 2,
        feedback: bool = True,
        calibrated: bool = True,
        num_games: int = 10000,
        num_samples: int = 50,
        execution_noise: float = 0.05,
        observation_noise: float = 0.05,
        noise_mode: NoiseMode = "physical",
        reward: str = "verdict",
        pairing: str = "random",
        render_mode: str | None = None,
        obs_type: str = "dict",
        action_type: str = "metres",
        frame: str | None = None,
        max_cycles: int | None = None,
        intents: int = 0,
        similarity: float = 0.0,
        similarity_end: float | None = None,
        similarity_horizon: int = 1,
        discrimination_window: int = DISCRIMINATION_WINDOW,
        layout: Layout = "shared",
    ) -> None:
        # render_mode first: its error must not hide behind a combination of the settings'
        render_mode = checked_render_mode(render_mode)
        config = GameConfig(
            num_agents=num_agents,
            feedback=feedback,
            calibrated=calibrated,
            num_games=num_games,
            num_samples=num_samples,
            execution_noise=execution_noise,
            observation_noise=observation_noise,
            noise_mode=noise_mode,
            reward=reward,
            pairing=pairing,
            obs_type=obs_type,
            action_type=action_type,
            frame=frame,
            max_cycles=max_cycles,
            intents=intents,
            similarity=similarity,
            similarity_end=similarity_end,
            similarity_horizon=similarity_horizon,
            discrimination_window=discrimination_window,
            layout=layout,
        )
        super().__init__()
        self.render_mode = render_mode
        self.game = Game(config)
        self.possible_agents = list(self.game.agents)
        self._human: dict[str, Any] = {}

    def body(self, agent: str) -> Body:
        """Return ``agent``'s body (arm, camera, noise, own stream); valid until the next reset."""
        if agent not in self.game.bodies:
            raise ValueError(
                f"unknown agent {agent!r} (or the env was not reset): {self.possible_agents}"
            )
        return self.game.bodies[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        self.game.reset(seed, options)
        self.agents = list(self.possible_agents)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos: dict[str, dict[str, Any]] = {agent: {} for agent in self.agents}
        self._infos_empty = True
        self.agent_selection = self.game.actor
        if self.render_mode == "human":
            self.render()

    def observe(self, agent: str) -> dict[str, Any] | np.ndarray:
        return self.game.observe(agent)

    def last(
        self, observe: bool = True
    ) -> tuple[dict[str, Any] | np.ndarray | None, float, bool, bool, dict[str, Any]]:
        """Return PettingZoo's ``last()`` of the acting agent; RuntimeError once every agent is done
        (PettingZoo's would raise a bare ``KeyError`` naming the agent last removed)."""
        if not self.agents:
            raise RuntimeError(
                "last() called on a finished episode (no agent is left): call reset()"
            )
        return super().last(observe)

    @property
    def cumulative_rewards(self) -> dict[str, float]:
        """A copy of each agent's reward summed since it last acted (what ``last()`` reports for the
        acting agent); AttributeError before the first reset, like ``agents``."""
        if "_cumulative_rewards" not in self.__dict__:
            raise AttributeError("cumulative_rewards cannot be read before reset")
        return dict(self._cumulative_rewards)

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        game = self.game
        checked = game.game_action(agent, action)
        self._cumulative_rewards[agent] = 0.0
        rewards, finished = game.advance(checked)
        self.rewards = rewards
        if finished is not None:
            self.infos = {a: dict(finished) for a in self.agents}
            self._infos_empty = False
        elif not self._infos_empty:  # the empty infos of the step before are kept, not remade
            self.infos = {a: {} for a in self.agents}
            self._infos_empty = True
        if game.games_played >= game.num_games or game.steps >= game.step_limit:  # game.over
            self.truncations = dict.fromkeys(self.agents, True)
            # dead steps visit every agent once, in order
            self.agent_selection = self.agents[0]
        else:
            self.agent_selection = game.actor
        self._accumulate_rewards()
        if self.render_mode == "human":
            self.render()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        frame = self.game.render_frame()
        if self.render_mode == "rgb_array":
            return frame
        _show(frame, self._human)
        return None

    def close(self) -> None:
        if self._human:
            import matplotlib.pyplot as plt

            plt.close("imitation_game_v0")
            self._human.clear()


def env(**kwargs: Any) -> AECEnv:
    """Return the AEC environment with the order checks (see ``imitation_game_v0``).

    The keyword arguments are :class:`raw_env`'s; an unknown one raises ``TypeError`` listing them.
    """
    return OrderEnforcing(raw_env.from_config(*_split_kwargs(kwargs)))


def _split_kwargs(kwargs: dict[str, Any]) -> tuple[GameConfig, str | None]:
    """Return the config and the render mode of an environment's keyword arguments."""
    settings = dict(kwargs)
    render_mode = checked_render_mode(settings.pop("render_mode", None))
    return GameConfig.from_kwargs(**settings), render_mode
