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
    ``FEEDBACK``), its phase in its observation. This is also the encoding of the multi-agent
    wrappers :class:`FlatSeats` (AEC) and :class:`FlatSeatsParallel`, for RLlib and SuperSuit.

With ``pairing="fixed"`` (the default here: two agents, ``agent_0`` always initiates and ``agent_1``
always imitates) the learned seat is ``agent_1`` for the imitator and ``agent_0`` for the
initiator (and for ``"any"``). With ``pairing="random"`` the learned seat (default ``agent_0``) of
the imitator or the initiator also gets turns of the other role; those are played by
``policies[learned_agent]`` (default: the paper's agent), and games in which it is idle are played
through.

Observations and actions (:class:`RoleCodec`, shared with :mod:`baselines.rl.learned`)
----------------------------------------------------------------------------------
Both are flat float32 boxes scaled for PPO's unit-variance Gaussian head.

*Motion normalisation*: a point ``p`` (metres, action frame) is mapped per axis to
``u = 2 (p - low) / (high - low) - 1`` with ``low, high`` the motion part of the environment's action
box (the workspace box with the origin), so the box is ``[-1, 1]^3``.

*Imitator* observation: ``Box(-L, L, (3 T,), float32)``, O1's T points flattened (x0, y0, z0, x1, ...):

* ``frame="action"`` (default; needs ``calibrated=True``): O1 mapped to the action frame through
  the seat's own calibration (``Body.to_action_frame``, what the paper's calibrated agents have,
  section 2.1), then motion-normalised. The cameras are drawn anew at every reset, so only this
  frame lets a policy trained on some cameras imitate under others.
* ``frame="camera"``: O1 as the camera reports it, divided by ``OBSERVATION_BOUND`` (uncalibrated
  seats; a policy then learns one camera's transform at best).

``L = 3`` (normalised units): observations are clipped to it; execution and observation noise
take points at most a few percent of the box outside ``[-1, 1]``.

*Imitator* action: ``Box(-1, 1, (6,), float32)``: the motion (start, end), motion-normalised; it is
mapped onto the action box (and clipped into it first, so any finite action is valid).

*Initiator* observation: ``Box(-L, L, (8 + 3 T,), float32)`` = ``[is DEMONSTRATE, is JUDGE, the
motion it demonstrated in this game (6, normalised; zeros in DEMONSTRATE), O2 (3 T, as for the
imitator; zeros in DEMONSTRATE)]``. The remembered demonstration makes the verdict a function of
the observation (a judge must know what it demonstrated). *Initiator* action: ``Box(-1, 1, (7,),
float32)`` = motion (read in DEMONSTRATE) and verdict (read in JUDGE, ``> 0`` is success).

*Any* observation: ``Box(-L, L, (14 + 3 T,), float32)`` = ``[phase one-hot (5), verdict one-hot
(3), the motion demonstrated in this game (6, in JUDGE only), the trajectory (3 T: O1 in IMITATE,
O2 in JUDGE, zeros otherwise)]``; action as the initiator's, (7,).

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
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper, BaseWrapper

from baselines.agents.learners import make_learner
from baselines.agents.parameters import GameParameters
from baselines.agents.policy import Policy
from imitation_env import imitation_game_v0
from imitation_env.body import ACTION_SIZE, Body
from imitation_env.imitation_game_v0 import VERDICT_INDEX, Phase, Verdict, make_action
from imitation_env.seeding import child_seed
from imitation_env.vision import OBSERVATION_BOUND

__all__ = [
    "FRAMES",
    "OBSERVATION_LIMIT",
    "ROLES",
    "FlatSeats",
    "FlatSeatsParallel",
    "RoleCodec",
    "RoleEnv",
]

ROLES = ("imitator", "initiator", "any")
FRAMES = ("action", "camera")
OBSERVATION_LIMIT = 3.0  # normalised units: the clip of every role observation
_ROLE_PHASES = {
    "imitator": (Phase.IMITATE,),
    "initiator": (Phase.DEMONSTRATE, Phase.JUDGE),
    "any": (Phase.DEMONSTRATE, Phase.IMITATE, Phase.JUDGE, Phase.FEEDBACK),
}
_MAX_EMPTY_EPISODES = 100  # episodes in a row without a learned turn before reset gives up


class RoleCodec:
    """How a learned seat of one role sees the game and how its actions become the game's actions.

    Encodings are described in the module docstring. The codec remembers the motion the seat
    demonstrated in the current game (shown to it when it judges); :meth:`reset` forgets it.
    """

    def __init__(
        self,
        role: str,
        num_samples: int,
        action_space: spaces.Box,
        frame: str = "action",
    ) -> None:
        """``action_space``: the environment's (7,) action box; ``num_samples``: T."""
        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, got {role!r}")
        if frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
        if isinstance(num_samples, bool) or not isinstance(num_samples, int | np.integer):
            raise ValueError(f"num_samples must be an integer, got {num_samples!r}")
        if num_samples < 2:
            raise ValueError(f"num_samples (T) must be at least 2, got {num_samples}")
        if not isinstance(action_space, spaces.Box) or action_space.shape != (ACTION_SIZE + 1,):
            raise ValueError(
                f"action_space must be the game's Box of shape (7,), got {action_space}"
            )
        self.role = role
        self.frame = frame
        self.num_samples = int(num_samples)
        self.env_action_space = action_space
        low = np.asarray(action_space.low[:3], dtype=np.float64)
        high = np.asarray(action_space.high[:3], dtype=np.float64)
        self._low, self._span = low, high - low
        # where each part of the observation starts (None: the role does not see it)
        self._phase_at = self._verdict_at = self._demo_at = None
        if role == "imitator":
            self._trajectory_at = 0
        elif role == "initiator":
            self._phase_at, self._demo_at, self._trajectory_at = 0, 2, 2 + ACTION_SIZE
        else:
            self._phase_at, self._verdict_at = 0, len(Phase)
            self._demo_at = len(Phase) + len(Verdict)
            self._trajectory_at = self._demo_at + ACTION_SIZE
        size = self._trajectory_at + 3 * self.num_samples
        self.observation_space = spaces.Box(
            -OBSERVATION_LIMIT, OBSERVATION_LIMIT, (size,), dtype=np.float32
        )
        width = ACTION_SIZE if role == "imitator" else ACTION_SIZE + 1
        self.action_space = spaces.Box(-1.0, 1.0, (width,), dtype=np.float32)
        self.reset()

    @property
    def phases(self) -> tuple[Phase, ...]:
        """The phases in which the learned seat acts (its role's turns)."""
        return _ROLE_PHASES[self.role]

    def reset(self) -> None:
        """Forget the current game (the demonstrated motion)."""
        self._demonstrated = np.zeros(ACTION_SIZE, dtype=np.float64)

    def normalise_points(self, points: np.ndarray) -> np.ndarray:
        """Return action-frame points ``(..., 3)`` (metres) in normalised units (float64)."""
        return 2.0 * (np.asarray(points, dtype=np.float64) - self._low) / self._span - 1.0

    def motion(self, unit: np.ndarray) -> np.ndarray:
        """Return the motion (6,) float64, metres, action frame, of a normalised motion (6,).

        ``unit`` is clipped into ``[-1, 1]`` first; NaN or infinity raises ``ValueError``.
        """
        unit = np.asarray(unit, dtype=np.float64).reshape(-1)
        if unit.shape != (ACTION_SIZE,) or not np.all(np.isfinite(unit)):
            raise ValueError(f"a normalised motion must be 6 finite numbers, got {unit.tolist()}")
        points = self._low + (np.clip(unit, -1.0, 1.0).reshape(2, 3) + 1.0) / 2.0 * self._span
        return points.reshape(ACTION_SIZE)

    def _trajectory(self, trajectory: Any, body: Body) -> np.ndarray:
        trajectory = np.asarray(trajectory, dtype=np.float64)
        if self.frame == "action":
            return self.normalise_points(body.to_action_frame(trajectory))
        return trajectory / OBSERVATION_BOUND

    def encode(self, observation: Mapping[str, Any], body: Body) -> np.ndarray:
        """Return the role observation (float32, in ``observation_space``) of a game observation.

        ``observation`` is the environment's Dict observation of the seat, ``body`` its body (for
        ``frame="action"``, its calibration). The trajectory is encoded in IMITATE (O1) and JUDGE
        (O2) only, zeros otherwise; the demonstrated motion in JUDGE only.
        """
        phase = int(observation["phase"])
        flat = np.zeros(self.observation_space.shape, dtype=np.float64)
        if self.role == "initiator":
            if phase in (Phase.DEMONSTRATE, Phase.JUDGE):
                flat[0 if phase == Phase.DEMONSTRATE else 1] = 1.0
        elif self._phase_at is not None and self._verdict_at is not None:  # role "any"
            flat[self._phase_at + phase] = 1.0
            flat[self._verdict_at + int(observation["verdict"])] = 1.0
        if phase in (Phase.IMITATE, Phase.JUDGE):
            flat[self._trajectory_at :] = self._trajectory(observation["trajectory"], body).ravel()
        if phase == Phase.JUDGE and self._demo_at is not None:
            flat[self._demo_at : self._demo_at + ACTION_SIZE] = self._demonstrated
        return np.clip(flat, -OBSERVATION_LIMIT, OBSERVATION_LIMIT).astype(np.float32)

    def decode(self, action: Any, phase: int) -> np.ndarray:
        """Return the game's action (7,) float32 for a role action taken in ``phase``.

        Any finite role action is valid: it is clipped into the role's box, then mapped onto the
        environment's action box (NaN, infinity or a wrong shape: ``ValueError``). Remembers the
        motion of a DEMONSTRATE turn.
        """
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"{self.role} action must have shape {self.action_space.shape}, got {action.shape}"
            )
        if not np.all(np.isfinite(action)):
            raise ValueError(f"{self.role} action contains NaN or infinity: {action.tolist()}")
        action = np.clip(action, -1.0, 1.0)
        if int(phase) == Phase.DEMONSTRATE:
            self._demonstrated = action[:ACTION_SIZE].copy()
        out = make_action(self.motion(action[:ACTION_SIZE]))
        if self.role != "imitator":
            out[VERDICT_INDEX] = 1.0 if action[VERDICT_INDEX] > 0 else -1.0
        # float32 rounding of low + span may step past a bound by one ulp
        return np.clip(out, self.env_action_space.low, self.env_action_space.high)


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
        for reserved in ("num_games", "reward", "render_mode"):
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


def _seat_codecs(raw: Any, frame: str) -> dict[str, RoleCodec]:
    """Return one ``role="any"`` :class:`RoleCodec` per agent of the unwrapped env ``raw``."""
    return {
        agent: RoleCodec("any", raw.num_samples, raw.action_space(agent), frame)
        for agent in raw.possible_agents
    }


class FlatSeats(BaseWrapper):
    """AEC wrapper: every seat sees :class:`RoleCodec` ``role="any"`` observations and acts in it.

    For multi-agent learners that need flat Box spaces (RLlib, SuperSuit): observations are
    ``Box(-L, L, (14 + 3 T,), float32)`` = [phase one-hot (5), verdict one-hot (3), the motion the
    seat demonstrated in this game (6, in JUDGE), the trajectory (3 T, in IMITATE and JUDGE)], and
    actions ``Box(-1, 1, (7,), float32)`` (normalised motion, verdict). Rewards, infos and the turn
    order are the environment's. ``frame="action"`` needs a calibrated game.
    """

    def __init__(self, env: AECEnv, frame: str = "action") -> None:
        super().__init__(env)
        self.codecs = _seat_codecs(env.unwrapped, frame)

    def observation_space(self, agent: str) -> spaces.Box:
        return self.codecs[agent].observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self.codecs[agent].action_space

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        for codec in self.codecs.values():
            codec.reset()
        self.env.reset(seed=seed, options=options)

    def observe(self, agent: str) -> np.ndarray:
        return self.codecs[agent].encode(self.env.observe(agent), self.env.unwrapped.body(agent))

    def step(self, action: Any) -> None:
        agent = self.env.agent_selection
        if self.env.terminations[agent] or self.env.truncations[agent]:
            self.env.step(action)  # the dead step: the environment checks it is None
            return
        phase = int(self.env.observe(agent)["phase"])
        self.env.step(self.codecs[agent].decode(action, phase))


class FlatSeatsParallel(BaseParallelWrapper):
    """Parallel wrapper with the encodings of :class:`FlatSeats` (every agent acts every step).

    Every agent is present at every step with the same spaces, as SuperSuit's vector wrappers need.
    """

    def __init__(self, env: ParallelEnv, frame: str = "action") -> None:
        super().__init__(env)
        self.codecs = _seat_codecs(env.unwrapped, frame)
        self._phases: dict[str, int] = {}

    def observation_space(self, agent: str) -> spaces.Box:
        return self.codecs[agent].observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self.codecs[agent].action_space

    def _encode(self, observations: dict[str, Any]) -> dict[str, np.ndarray]:
        self._phases = {agent: int(obs["phase"]) for agent, obs in observations.items()}
        body = self.env.unwrapped.body
        return {
            agent: self.codecs[agent].encode(obs, body(agent))
            for agent, obs in observations.items()
        }

    def reset(self, seed: int | None = None, options: dict | None = None):
        for codec in self.codecs.values():
            codec.reset()
        observations, infos = self.env.reset(seed=seed, options=options)
        return self._encode(observations), infos

    def step(self, actions: dict[str, Any]):
        decoded = {
            agent: self.codecs[agent].decode(action, self._phases.get(agent, Phase.IDLE))
            for agent, action in actions.items()
        }
        observations, rewards, terminations, truncations, infos = self.env.step(decoded)
        return self._encode(observations), rewards, terminations, truncations, infos
