"""Gymnasium single-agent role environments: one seat of the imitation game learned, the rest played.

:class:`RoleEnv` turns the AEC imitation game into a ``gymnasium.Env`` for single-agent learners
(Stable-Baselines3's PPO, for instance). One agent, the *learned seat*, plays one *role*; every other
seat is played by a given :class:`~baselines.agents.policy.Policy` (default: the paper's agents). A
``step`` hands the learned seat's action to the game, then plays the other seats' turns until the
learned seat must act in its role again, or the episode ends.

Roles
-----
``role="imitator"`` (default)
    The learned seat acts in ``IMITATE``: it observes O1 and acts with a motion. Its ``FEEDBACK``
    turn (the verdict arrives as its observation; the game ignores its action) is played by the role
    env with a neutral action; the verdict reaches the learner as the ``"verdict"`` reward.
``role="initiator"``
    The learned seat acts in ``DEMONSTRATE`` (a motion) and in ``JUDGE`` (a verdict on O2).
``role="any"``
    The learned seat acts in every turn it has (``DEMONSTRATE``, ``IMITATE``, ``JUDGE``,
    ``FEEDBACK``), its phase in its observation. This is also the encoding of the environment's
    ``obs_type="flat"`` mode and of :class:`imitation_env.flat.FlatSeats`.

With ``pairing="fixed"`` (the default here: two agents, ``agent_0`` always initiates and ``agent_1``
always imitates) the learned seat is ``agent_1`` for the imitator and ``agent_0`` for the
initiator (and for ``"any"``). With ``pairing="random"`` the learned seat (default ``agent_0``) of
the imitator or the initiator also gets turns of the other role; those are played by
``policies[learned_agent]`` (default: the paper's agent), and games in which it is idle are played
through.

Observations and actions
------------------------
The seat sees the game through a :class:`imitation_env.flat.RoleCodec` of its role (the encodings
are documented there; the same codec serves the environment's ``obs_type="flat"`` mode and the
learned-policy adapters of :mod:`baselines.rl.learned`): flat float32 boxes scaled for PPO's
unit-variance Gaussian head. *Imitator*: O1 (3 T,) in, a normalised motion (6,) out. *Initiator*:
``[is DEMONSTRATE, is JUDGE, its demonstrated motion, O2]`` (8 + 3 T,) in, normalised motion and
verdict (7,) out. *Any*: the environment's flat observation (14 + 3 T,) in, (7,) out. Any finite
action is valid (clipped into ``[-1, 1]``). ``frame="action"`` (default) needs a calibrated game.

Rewards and episodes
--------------------
``reward="similarity"`` (default here) or ``"verdict"``, the environment's rewards (see
:mod:`imitation_env.imitation_game_v0`): a step's reward is the sum of the learned
seat's rewards from its action up to its next turn. For the imitator, the similarity reward is minus
the ground-truth DTW distance (metres) of its imitation; the verdict reward is 1 if the initiator
judged it a success. The similarity reward is the default because it is graded and does not depend
on the initiator's honesty, and because early in an episode the paper's initiator has a single
category and calls every imitation a success. For the initiator, the verdict reward is its own
verdict: a learner maximises it by always saying success (the environment documents that the
verdict is only as honest as the initiator); the similarity reward rewards imitable demonstrations.

An episode is ``num_games`` games of the environment (default 20), then ``truncated=True`` (a time
limit; never ``terminated``). The other seats' policies are bound again at every reset (the paper's
agents start with empty memories). ``reset(seed=s)`` seeds the role env's stream, from which every
episode draws the game's seed (cameras, noise, pairing); a reset without a seed draws the next one.

Infos: ``{"games": [...]}``, the environment's infos of the games that ended during this step (each
``{"game", "initiator", "imitator", "success", "distance"}``); with fixed pairing one game per
step for the imitator, one every second step for the initiator.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium
import numpy as np

from baselines.agents.learners import make_learner
from baselines.agents.parameters import GameParameters
from baselines.agents.policy import Policy
from imitation_env import imitation_game_v0
from imitation_env.flat import ROLES, RoleCodec
from imitation_env.imitation_game_v0 import Phase, make_action
from imitation_env.seeding import child_seed

__all__ = ["RoleEnv"]

_MAX_EMPTY_EPISODES = 100  # episodes in a row without a learned turn before reset gives up


class RoleEnv(gymnasium.Env):
    """One seat of the imitation game as a single-agent Gymnasium env (see the module docstring)."""

    # gymnasium.Env declares metadata an instance attribute, so it cannot be a ClassVar here.
    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        role: str = "imitator",
        policies: Mapping[str, Policy] | None = None,
        learned_agent: str | None = None,
        num_games: int = 20,
        reward: str = "similarity",
        frame: str = "action",
        parameters: GameParameters | None = None,
        policy_factory: Callable[[], Policy] | None = None,
        **env_kwargs: Any,
    ) -> None:
        """Build the role env.

        ``policies``: agent name -> Policy for the other seats (and, with random pairing, for the
        learned seat's turns outside its role); missing seats get ``policy_factory()`` (default:
        :func:`~baselines.agents.learners.make_learner` of the game's feedback setting).
        ``parameters``: the paper's :class:`GameParameters`, for the default agents and the
        environment's noise and T (explicit ``env_kwargs`` win). ``env_kwargs``: the environment's
        arguments (default ``num_agents=2``; ``pairing="fixed"`` for two agents, ``"random"`` for
        more).
        """
        super().__init__()
        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, got {role!r}")
        parameters = GameParameters() if parameters is None else parameters
        if not isinstance(parameters, GameParameters):
            raise ValueError(
                f"parameters must be a GameParameters, got {type(parameters).__name__}"
            )
        kwargs = {**parameters.env_kwargs(), "num_agents": 2, **env_kwargs}
        # fixed pairing exists for two agents only: larger populations default to the paper's
        kwargs.setdefault("pairing", "fixed" if kwargs["num_agents"] == 2 else "random")
        # the codec needs the game's Dict observations and metre actions
        for reserved in (
            "num_games", "reward", "render_mode", "obs_type", "action_type", "max_cycles",
        ):  # fmt: skip
            if reserved in env_kwargs:
                raise ValueError(f"{reserved!r} is a RoleEnv argument, not an environment one")
        if frame == "action" and not kwargs.get("calibrated", True):
            raise ValueError(
                'frame="action" needs calibrated=True (an uncalibrated seat cannot map O1 to its '
                'action frame); use frame="camera"'
            )
        self.game_env = imitation_game_v0.env(num_games=num_games, reward=reward, **kwargs)
        raw = self.game_env.unwrapped
        agents = list(raw.possible_agents)
        if learned_agent is None:
            fixed = kwargs["pairing"] == "fixed"
            learned_agent = "agent_1" if fixed and role == "imitator" else "agent_0"
        if learned_agent not in agents:
            raise ValueError(f"learned_agent must be one of {agents}, got {learned_agent!r}")
        if kwargs["pairing"] == "fixed" and role != "any":
            natural = "agent_1" if role == "imitator" else "agent_0"
            if learned_agent != natural:
                raise ValueError(
                    f'with pairing="fixed" the {role} is {natural}, but learned_agent={learned_agent!r}'
                )
        policies = dict(policies or {})
        unknown = set(policies) - set(agents)
        if unknown:
            raise ValueError(f"policies given for unknown agent(s) {sorted(unknown)}: {agents}")
        for agent, policy in policies.items():
            if not isinstance(policy, Policy):
                raise ValueError(
                    f"policies[{agent!r}] must be a Policy, got {type(policy).__name__}"
                )
        feedback = kwargs.get("feedback", True)
        factory = policy_factory or (
            lambda: make_learner("imitator" if feedback else "initiator", parameters)
        )
        # with random pairing the learned seat also has turns outside its role ("any" has none)
        other_roles = kwargs["pairing"] == "random" and role != "any"
        needs_policy = [a for a in agents if a != learned_agent or other_roles]
        for agent in needs_policy:
            if agent not in policies:
                policies[agent] = factory()
        self.role = role
        self.learned_agent = learned_agent
        self.policies = policies
        self.num_games = num_games
        self.codec = RoleCodec(role, raw.num_samples, raw.action_space(learned_agent), frame)
        self.observation_space = self.codec.observation_space
        self.action_space = self.codec.action_space
        self._neutral = make_action()
        # turns of the learned role in which the game reads nothing: played by the role env
        self._silent_phases = (Phase.FEEDBACK,) if role == "imitator" else ()
        self._phase: int | None = None
        self._zero_observation = np.zeros(self.observation_space.shape, dtype=np.float32)

    # -- gymnasium API -----------------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; return the learned seat's first role observation and ``{"games": []}``."""
        super().reset(seed=seed)
        for _ in range(_MAX_EMPTY_EPISODES):
            self._start_episode(child_seed(self.np_random))
            observation, _, games = self._play_others()
            if observation is not None:
                return observation, {"games": games}
        raise ValueError(
            f"the learned seat {self.learned_agent} never acted as {self.role} in "
            f"{_MAX_EMPTY_EPISODES} episodes of {self.num_games} games: use more games"
        )

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Play the learned seat's action, then the others' turns; return the Gymnasium 5-tuple."""
        if self._phase is None:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        game_action = self.codec.decode(action, self._phase)
        self.game_env.step(game_action)
        reward = float(self.game_env.rewards[self.learned_agent])
        games = self._finished_game()
        observation, more, later_games = self._play_others()
        reward += more
        games.extend(later_games)
        if observation is None:
            return self._zero_observation.copy(), reward, False, True, {"games": games}
        return observation, reward, False, False, {"games": games}

    def close(self) -> None:
        self.game_env.close()

    # -- helpers ---------------------------------------------------------------------------------

    def _start_episode(self, game_seed: int) -> None:
        env = self.game_env
        env.reset(seed=game_seed)
        raw = env.unwrapped
        for agent, policy in self.policies.items():
            policy.bind(agent, raw.body(agent), raw.action_space(agent))
        self.codec.reset()

    def _finished_game(self) -> list[dict[str, Any]]:
        info = self.game_env.infos.get(self.learned_agent, {})
        return [dict(info)] if info else []

    def _play_others(self) -> tuple[np.ndarray | None, float, list[dict[str, Any]]]:
        """Play every turn that is not the learned seat's role turn.

        Returns the learned seat's next role observation (None when the episode ended), the reward
        it collected meanwhile, and the infos of the games that ended.
        """
        env = self.game_env
        raw = env.unwrapped
        reward = 0.0
        games: list[dict[str, Any]] = []
        while True:
            agent = env.agent_selection
            if env.truncations[agent] or env.terminations[agent]:
                self._phase = None
                return None, reward, games
            observation = env.observe(agent)
            phase = int(observation["phase"])
            if agent == self.learned_agent and phase in self.codec.phases:
                self._phase = phase
                return self.codec.encode(observation, raw.body(agent)), reward, games
            if agent == self.learned_agent and (
                agent not in self.policies or phase in self._silent_phases
            ):
                # the learned imitator's FEEDBACK turn: the game ignores the action
                env.step(self._neutral)
            else:
                env.step(self.policies[agent].act(observation))
            reward += float(env.rewards[self.learned_agent])
            games.extend(self._finished_game())
