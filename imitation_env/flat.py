"""Flat encodings of the imitation game: 1-D float32 observations and normalised actions.

Multi-agent libraries (RLlib, TorchRL, Tianshou, AgileRL, SuperSuit's wrappers) want flat ``Box``
spaces of roughly unit scale; the game's own observation is a ``Dict`` holding a ``(T, 3)`` trajectory
in metres. One codec, :class:`RoleCodec`, maps between the two. It serves the environment's
``obs_type="flat"`` / ``action_type="normalized"`` modes, the wrappers :class:`FlatSeats` (AEC) and
:class:`FlatSeatsParallel` (which give a ``Dict`` environment the same encodings), the single-agent role
environments and the learned-policy adapters of ``baselines.rl``.

Normalised units
----------------
A point ``p`` (metres, action frame = world frame) is mapped per axis to
``u = 2 (p - low) / (high - low) - 1``, ``low, high`` the motion part of the environment's action box
(the arm's workspace box with the origin), so the box is ``[-1, 1]^3``
(:func:`normalise_points`). A normalised action ``[u0, ..., u5, v]`` is clipped into ``[-1, 1]``, its
motion mapped back affinely onto the box (:func:`denormalise_action`); the verdict ``v`` keeps its
value (its box is already ``[-1, 1]``), so its sign, the verdict, is never changed by rounding.

Trajectories (``frame``)
------------------------
* ``frame="action"`` (needs a calibrated game): the observed trajectory mapped to the agent's action
  frame through its own calibration (``Body.to_action_frame``, what the paper's calibrated agents
  have, section 2.1), then normalised. The cameras are drawn anew at every reset, so only this frame
  lets a policy trained on some cameras act under others.
* ``frame="camera"``: the trajectory as the camera reports it, divided by ``OBSERVATION_BOUND``
  (uncalibrated agents; a policy then learns one camera's transform at best).

Encoded values are clipped to ``OBSERVATION_LIMIT = 3`` (execution and observation noise take points
at most a few percent of the box outside ``[-1, 1]``).

Roles
-----
``role="any"`` (every seat of a multi-agent learner; the environment's flat observation):
``Box(-3, 3, (14 + 3 T,), float32)`` = ``[phase one-hot (5: IDLE, DEMONSTRATE, IMITATE, JUDGE,
FEEDBACK), verdict one-hot (3: none, failure, success; set in FEEDBACK), the motion this agent
demonstrated in this game (6, normalised; in JUDGE only, zeros otherwise), the trajectory (3 T, T
points flattened x0, y0, z0, x1, ...: O1 in IMITATE, O2 in JUDGE, zeros otherwise)]``. That is what
the agent legitimately knows in its current phase: a judge must know what it demonstrated. Action
``Box(-1, 1, (7,), float32)``: normalised motion, verdict.

``role="imitator"``: observation ``(3 T,)``, O1 only; action ``(6,)``, the normalised motion.
``role="initiator"``: observation ``(8 + 3 T,)`` = ``[is DEMONSTRATE, is JUDGE, the demonstrated
motion (6, in JUDGE), O2 (3 T, in JUDGE)]``; action ``(7,)`` as for ``"any"``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper, BaseWrapper

from imitation_env.body import ACTION_SIZE, Body
from imitation_env.protocol import VERDICT_INDEX, Phase, Verdict, make_action
from imitation_env.vision import OBSERVATION_BOUND

__all__ = [
    "FRAMES",
    "OBSERVATION_LIMIT",
    "ROLES",
    "FlatSeats",
    "FlatSeatsParallel",
    "RoleCodec",
    "denormalise_action",
    "normalise_points",
]

ROLES = ("imitator", "initiator", "any")
FRAMES = ("action", "camera")
OBSERVATION_LIMIT = 3.0  # normalised units: the clip of every encoded observation
_ROLE_PHASES = {
    "imitator": (Phase.IMITATE,),
    "initiator": (Phase.DEMONSTRATE, Phase.JUDGE),
    "any": (Phase.DEMONSTRATE, Phase.IMITATE, Phase.JUDGE, Phase.FEEDBACK),
}


def _motion_box(action_space: spaces.Box) -> tuple[np.ndarray, np.ndarray]:
    """Return the ``(low, span)`` float64 (3,) of the motion part of the game's action box."""
    low = np.asarray(action_space.low[:3], dtype=np.float64)
    high = np.asarray(action_space.high[:3], dtype=np.float64)
    return low, high - low


def normalise_points(points: Any, action_space: spaces.Box) -> np.ndarray:
    """Return points ``(..., 3)`` (metres, action frame) in normalised units (float64).

    ``action_space`` is the game's (7,) action box in metres; its motion box maps onto ``[-1, 1]^3``.
    """
    low, span = _motion_box(action_space)
    return 2.0 * (np.asarray(points, dtype=np.float64) - low) / span - 1.0


def denormalise_action(unit: np.ndarray, action_space: spaces.Box) -> np.ndarray:
    """Return the game's action (7,) float32, metres, of a finite normalised action (7,).

    ``unit`` is clipped into ``[-1, 1]``; the motion (components 0-5) is mapped affinely onto the
    motion box of ``action_space`` (the game's action box in metres), the verdict (component 6) is
    kept. The caller checks that ``unit`` is finite.
    """
    unit = np.clip(np.asarray(unit, dtype=np.float64), -1.0, 1.0)
    low, span = _motion_box(action_space)
    points = low + (unit[:ACTION_SIZE].reshape(2, 3) + 1.0) / 2.0 * span
    action = make_action(points.reshape(ACTION_SIZE))
    action[VERDICT_INDEX] = unit[VERDICT_INDEX]
    # float32 rounding of low + span may step past a bound by one ulp
    return np.clip(action, action_space.low, action_space.high)


class RoleCodec:
    """How a seat of one role sees the game and how its actions become the game's actions.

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
        """``action_space``: the environment's (7,) action box in metres; ``num_samples``: T."""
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
        """The phases in which the seat acts (its role's turns)."""
        return _ROLE_PHASES[self.role]

    def reset(self) -> None:
        """Forget the current game (the demonstrated motion)."""
        self._demonstrated = np.zeros(ACTION_SIZE, dtype=np.float64)

    def normalise_points(self, points: np.ndarray) -> np.ndarray:
        """Return action-frame points ``(..., 3)`` (metres) in normalised units (float64)."""
        return normalise_points(points, self.env_action_space)

    def motion(self, unit: np.ndarray) -> np.ndarray:
        """Return the motion (6,) float32, metres, action frame, of a normalised motion (6,).

        ``unit`` is clipped into ``[-1, 1]`` first; NaN or infinity raises ``ValueError``.
        """
        unit = np.asarray(unit, dtype=np.float64).reshape(-1)
        if unit.shape != (ACTION_SIZE,) or not np.all(np.isfinite(unit)):
            raise ValueError(f"a normalised motion must be 6 finite numbers, got {unit.tolist()}")
        return denormalise_action(np.append(unit, -1.0), self.env_action_space)[:ACTION_SIZE]

    def _trajectory(self, trajectory: Any, body: Body) -> np.ndarray:
        trajectory = np.asarray(trajectory, dtype=np.float64)
        if self.frame == "action":
            return self.normalise_points(body.to_action_frame(trajectory))
        return trajectory / OBSERVATION_BOUND

    def encode(
        self,
        observation: Mapping[str, Any],
        body: Body,
        demonstrated: np.ndarray | None = None,
    ) -> np.ndarray:
        """Return the encoded observation (float32, in ``observation_space``) of a game observation.

        ``observation`` is the environment's Dict observation of the seat, ``body`` its body (for
        ``frame="action"``, its calibration), ``demonstrated`` the normalised motion (6,) the seat
        demonstrated in this game (default: the one :meth:`decode` remembered). The trajectory is
        encoded in IMITATE (O1) and JUDGE (O2) only, zeros otherwise; the demonstrated motion in
        JUDGE only.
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
            flat[self._demo_at : self._demo_at + ACTION_SIZE] = (
                self._demonstrated if demonstrated is None else demonstrated
            )
        return np.clip(flat, -OBSERVATION_LIMIT, OBSERVATION_LIMIT).astype(np.float32)

    def decode(self, action: Any, phase: int) -> np.ndarray:
        """Return the game's action (7,) float32, metres, for a role action taken in ``phase``.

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
        success = self.role != "imitator" and action[VERDICT_INDEX] > 0
        return denormalise_action(
            np.append(action[:ACTION_SIZE], 1.0 if success else -1.0), self.env_action_space
        )


def _seat_codecs(raw: Any, frame: str) -> dict[str, RoleCodec]:
    """Return one ``role="any"`` :class:`RoleCodec` per agent of the unwrapped env ``raw``."""
    return {
        agent: RoleCodec("any", raw.num_samples, raw.action_space(agent), frame)
        for agent in raw.possible_agents
    }


class FlatSeats(BaseWrapper):
    """AEC wrapper: every seat of a ``Dict`` game sees :class:`RoleCodec` ``role="any"`` encodings.

    Observations ``Box(-3, 3, (14 + 3 T,), float32)`` and actions ``Box(-1, 1, (7,), float32)`` as
    in the module docstring; rewards, infos and the turn order are the environment's. The
    environment's own ``obs_type="flat", action_type="normalized"`` gives the same encodings
    without a wrapper. ``frame="action"`` needs a calibrated game.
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
