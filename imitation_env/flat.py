"""Flat encodings of the imitation game: 1-D float32 observations and normalised actions.

Multi-agent libraries (RLlib, TorchRL, Tianshou, AgileRL, SuperSuit's wrappers) want flat ``Box``
spaces of roughly unit scale; the game's own observation is a ``Dict`` holding a ``(T, 3)`` trajectory
in metres. One codec, :class:`RoleCodec`, maps between the two. It serves the environment's
``obs_type="flat"`` / ``action_type="normalized"`` modes, the wrappers :class:`FlatSeats` (AEC) and
:class:`FlatSeatsParallel` (which give a ``Dict`` environment the same encodings, bit for bit), the
single-agent role environments and the learned-policy adapters of ``baselines.rl``. This module is
the encoding's one specification: the layout of each role below (``_LAYOUTS``), the normalisation
and its inverse written once each, in the kernels, which every other encoder calls (the vector
env's and the global state's too).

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

The two maps a step needs, a normalised action to metres and a trajectory to its encoding, are one
compiled kernel each, built on one function per formula (the normalisation, its inverse, the clip
and float32 rounding of an encoded value; the same operations in the same order as the numpy
formulas above, so the same values bit for bit); :func:`normalise_points` runs the same
normalisation. :class:`RoleCodec` validates, keeps its boxes and the encodings of the phases
without a trajectory, and calls them. Multi-agent learners step every seat at every step,
so this is most of what the flat modes cost beyond the game (``docs/PERFORMANCE.md``).

Roles
-----
``role="any"`` (every seat of a multi-agent learner; the environment's flat observation):
``Box(-3, 3, (14 + 3 T,), float32)`` = ``[phase one-hot (5: IDLE, DEMONSTRATE, IMITATE, JUDGE,
FEEDBACK), verdict one-hot (3: none, failure, success; set in FEEDBACK), the motion this agent
demonstrated in this game (6: the motion the game executed, float32 metres, normalised; in JUDGE
only, zeros otherwise), the trajectory (3 T, T
points flattened x0, y0, z0, x1, ...: O1 in IMITATE, O2 in JUDGE, zeros otherwise)]``. That is what
the agent legitimately knows in its current phase: a judge must know what it demonstrated. Action
``Box(-1, 1, (7,), float32)``: normalised motion, verdict.

Intents
-------
``intents=M > 0`` (a codec of an environment built with ``intents=M``): ``M`` components in
``[0, 1]`` appended at the end of the observation, the Dict observation's ``"intent"`` as it is
(the one-hot of the game's intent for the initiator in ``DEMONSTRATE``, zeros otherwise).

``role="imitator"``: observation ``(3 T,)``, O1 only; action ``(6,)``, the normalised motion.
``role="initiator"``: observation ``(8 + 3 T,)`` = ``[is DEMONSTRATE, is JUDGE, the demonstrated
motion (6, in JUDGE), O2 (3 T, in JUDGE)]``; action ``(7,)`` as for ``"any"``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numba
import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper, BaseWrapper

from imitation_env import checks
from imitation_env.body import ACTION_SIZE, Body
from imitation_env.protocol import VERDICT_INDEX, Phase, Verdict
from imitation_env.vision import OBSERVATION_BOUND

__all__ = [
    "FRAMES",
    "OBSERVATION_LIMIT",
    "ROLES",
    "FlatSeats",
    "FlatSeatsParallel",
    "RoleCodec",
    "denormalise_action",
    "denormalise_into",
    "encode_any_into",
    "encode_points_into",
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


# -- kernels: the two maps of the module docstring, each formula written once (numba, no fast-math,
# so every value is the one numpy's elementwise expression gives: same operations in the same
# order). The public functions and RoleCodec validate and call them; the codec keeps the boxes
# they read. The vector env's loop calls the encodings and the decoding per seat and copy, so they
# are inlined there (inline="always"): a call would count the references of its array arguments.


@numba.njit(cache=True)
def _unit_of(metres, low, span):
    # A coordinate (m) in normalised units: the motion box [low, low + span] onto [-1, 1].
    return 2.0 * (metres - low) / span - 1.0


@numba.njit(cache=True)
def _metres_of(unit, low, span):
    # The inverse map: a normalised coordinate in [-1, 1] onto the motion box (m).
    return low + (unit + 1.0) / 2.0 * span


@numba.njit(cache=True)
def _normalise_into(points, low, span, out):
    # Points (n, 3) float64 (m, action frame) into ``out`` (n, 3) float64, in normalised units.
    for i in range(points.shape[0]):
        for d in range(3):
            out[i, d] = _unit_of(points[i, d], low[d], span[d])


@numba.njit(cache=True)
def _encoded(value):
    # The last step of every encoded component: clipped to +-OBSERVATION_LIMIT, rounded to float32.
    return np.float32(min(max(value, -OBSERVATION_LIMIT), OBSERVATION_LIMIT))


@numba.njit(cache=True, inline="always")
def _clipped_into(values, out, at):
    # Values (n,) float64 already in the encoding's units into ``out[at : at + n]``, encoded.
    for i in range(values.shape[0]):
        out[at + i] = _encoded(values[i])


@numba.njit(cache=True, inline="always")
def denormalise_into(unit, low, span, box_low, box_high, out):
    """Kernel: the game's action of a normalised action, into ``out`` (7,); False if not finite.

    ``unit`` (7,) float32 or float64: the motion clipped into [-1, 1], mapped onto the box (low,
    span: float64 (3,)) and rounded to float32, the clipped verdict rounded to float32, then each
    clipped into the float32 action box ``box_low``, ``box_high`` (the rounding of low + span may
    step past a bound by one ulp). Nothing else is checked.
    """
    for i in range(ACTION_SIZE + 1):
        if not np.isfinite(unit[i]):
            return False
    for i in range(ACTION_SIZE):
        u = min(max(unit[i], -1.0), 1.0)
        value = np.float32(_metres_of(u, low[i % 3], span[i % 3]))
        out[i] = min(max(value, box_low[i]), box_high[i])
    verdict = np.float32(min(max(unit[ACTION_SIZE], -1.0), 1.0))
    out[ACTION_SIZE] = min(max(verdict, box_low[ACTION_SIZE]), box_high[ACTION_SIZE])
    return True


@numba.njit(cache=True, inline="always")
def encode_points_into(points, low, span, action_frame, out, at):
    """Kernel: points (T, 3) float64 into ``out[at : at + 3 T]`` (float32), encoded and clipped.

    Clipped to +-OBSERVATION_LIMIT after being normalised (action frame: ``2 (p - low) / span -
    1``) or divided by the observation bound (camera frame; ``low`` and ``span`` are then unused).
    """
    for i in range(points.shape[0]):
        for d in range(3):
            if action_frame:
                value = _unit_of(points[i, d], low[d], span[d])
            else:
                value = points[i, d] / OBSERVATION_BOUND
            out[at + 3 * i + d] = _encoded(value)


# The layout of each role's observation (the module docstring's "Roles"): where its phase flags,
# verdict one-hot, demonstrated motion (6) and trajectory (3 T) start, None for a part the role does
# not see; the M intent components follow the trajectory. RoleCodec and the kernel read it here.
_ANY_VERDICT_AT = len(Phase)
_ANY_DEMO_AT = len(Phase) + len(Verdict)
_ANY_TRAJECTORY_AT = _ANY_DEMO_AT + ACTION_SIZE
_LAYOUTS: dict[str, tuple[int | None, int | None, int | None, int]] = {
    "imitator": (None, None, None, 0),
    "initiator": (0, None, 2, 2 + ACTION_SIZE),
    "any": (0, _ANY_VERDICT_AT, _ANY_DEMO_AT, _ANY_TRAJECTORY_AT),
}


@numba.njit(cache=True, inline="always")
def encode_any_into(phase, verdict, points, motion, motion_in_metres, low, span, action_frame, out):
    """Kernel: the ``role="any"`` encoding of one seat into ``out`` (float32 (14 + 3 T + M,)).

    The phase and verdict one-hots; in IMITATE and JUDGE the trajectory ``points`` (T, 3) float64,
    in the encoding's frame (:func:`encode_points_into`); in JUDGE the demonstrated ``motion`` (6,)
    float64, normalised (``motion_in_metres=False``: clipped only) or in metres (normalised by
    :func:`encode_points_into`); zeros elsewhere (the M intent components too: the caller sets
    the intent's one). Nothing is checked. :meth:`RoleCodec.encode` and the vector env both
    assemble observations with it.
    """
    out[:] = 0.0
    out[phase] = 1.0
    out[_ANY_VERDICT_AT + verdict] = 1.0
    if phase == 2 or phase == 3:  # Phase.IMITATE, Phase.JUDGE
        encode_points_into(points, low, span, action_frame, out, _ANY_TRAJECTORY_AT)
    if phase == 3:
        if motion_in_metres:
            encode_points_into(motion.reshape((2, 3)), low, span, True, out, _ANY_DEMO_AT)
        else:
            _clipped_into(motion, out, _ANY_DEMO_AT)


def normalise_points(points: Any, action_space: spaces.Box) -> np.ndarray:
    """Return points ``(..., 3)`` (metres, action frame) in normalised units (float64).

    ``action_space`` is the game's (7,) action box in metres; its motion box maps onto ``[-1, 1]^3``.
    """
    return _normalised(points, *_motion_box(action_space))


def _normalised(points: Any, low: np.ndarray, span: np.ndarray) -> np.ndarray:
    # The motion box (low, span) onto [-1, 1]^3, float64, by the kernels' formula.
    array = np.asarray(points, dtype=np.float64)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {array.shape}")
    flat = np.ascontiguousarray(array.reshape(-1, 3))
    out = np.empty_like(flat)
    _normalise_into(flat, low, span, out)
    return out.reshape(array.shape)


def denormalise_action(unit: np.ndarray, action_space: spaces.Box) -> np.ndarray:
    """Return the game's action (7,) float32, metres, of a finite normalised action (7,).

    ``unit`` is clipped into ``[-1, 1]``; the motion (components 0-5) is mapped affinely onto the
    motion box of ``action_space`` (the game's action box in metres), the verdict (component 6) is
    kept. ``ValueError`` if ``unit`` is not 7 finite numbers.
    """
    low, span = _motion_box(action_space)
    out = np.empty(ACTION_SIZE + 1, dtype=np.float32)
    if not denormalise_into(
        _as_unit(unit, ACTION_SIZE + 1, "a normalised action"), low, span,
        np.asarray(action_space.low, dtype=np.float32),
        np.asarray(action_space.high, dtype=np.float32), out,
    ):  # fmt: skip
        raise ValueError(f"a normalised action must be finite, got {np.asarray(unit).tolist()}")
    return out


_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))


def _as_unit(value: Any, size: int, what: str) -> np.ndarray:
    """``value`` as a contiguous float64 (size,) array, or ValueError naming ``what``."""
    try:
        array = np.ascontiguousarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{what} must be numeric, got {value!r}") from error
    if array.shape != (size,):
        raise ValueError(f"{what} must have shape ({size},), got {np.shape(value)}")
    return array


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
        intents: int = 0,
    ) -> None:
        """``action_space``: the environment's (7,) action box in metres; ``num_samples``: T;
        ``intents``: M, the components of the observation's ``"intent"`` appended at the end."""
        self.role = checks.choice("role", role, ROLES)
        self.frame = checks.choice("frame", frame, FRAMES)
        self.num_samples = checks.integer("num_samples (T)", num_samples, 2)
        if not isinstance(action_space, spaces.Box) or action_space.shape != (ACTION_SIZE + 1,):
            raise ValueError(
                f"action_space must be the game's Box of shape (7,), got {action_space}"
            )
        self.intents = checks.integer("intents", intents, 0)
        self.env_action_space = action_space
        # where each part of the observation starts (None: the role does not see it)
        self._phase_at, self._verdict_at, self._demo_at, self._trajectory_at = _LAYOUTS[role]
        self._intent_at = self._trajectory_at + 3 * self.num_samples
        low = np.full(self._intent_at + self.intents, -OBSERVATION_LIMIT, dtype=np.float32)
        high = np.full(self._intent_at + self.intents, OBSERVATION_LIMIT, dtype=np.float32)
        low[self._intent_at :], high[self._intent_at :] = 0.0, 1.0
        self.observation_space = (
            spaces.Box(low, high, dtype=np.float32)
            if self.intents
            else spaces.Box(-OBSERVATION_LIMIT, OBSERVATION_LIMIT, low.shape, dtype=np.float32)
        )
        width = ACTION_SIZE if role == "imitator" else ACTION_SIZE + 1
        self.action_space = spaces.Box(-1.0, 1.0, (width,), dtype=np.float32)
        # What every call reads, made once: the boxes of the kernels, and (when first needed) the
        # encoding of each (phase, verdict) before its trajectory and motion are filled in.
        self._low, self._span = _motion_box(action_space)
        self._box_low = np.asarray(action_space.low, dtype=np.float32)
        self._box_high = np.asarray(action_space.high, dtype=np.float32)
        views = []
        for array in (self._low, self._span, self._box_low, self._box_high):
            view = array.view()
            view.flags.writeable = False
            views.append(view)
        self._kernel_arguments = (views[0], views[1], views[2], views[3])
        self._flags: dict[tuple[int, int], np.ndarray] = {}
        self.reset()

    @property
    def phases(self) -> tuple[Phase, ...]:
        """The phases in which the seat acts (its role's turns)."""
        return _ROLE_PHASES[self.role]

    def reset(self) -> None:
        """Forget the current game (the demonstrated motion)."""
        self._demonstrated = np.zeros(ACTION_SIZE, dtype=np.float64)

    def kernel_arguments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return the boxes the kernels read: ``(low, span)`` float64 (3,) of the motion box and
        ``(box low, box high)`` float32 (7,) of the game's action box (read-only views)."""
        return self._kernel_arguments

    def normalise_points(self, points: np.ndarray) -> np.ndarray:
        """Return action-frame points ``(..., 3)`` (metres) in normalised units (float64)."""
        return _normalised(points, self._low, self._span)

    def motion(self, unit: np.ndarray) -> np.ndarray:
        """Return the motion (6,) float32, metres, action frame, of a normalised motion (6,).

        ``unit`` is clipped into ``[-1, 1]`` first; NaN or infinity raises ``ValueError``.
        """
        full = np.full(ACTION_SIZE + 1, -1.0)
        full[:ACTION_SIZE] = _as_unit(unit, ACTION_SIZE, "a normalised motion")
        out = self.denormalise(full)
        if out is None:
            raise ValueError(f"a normalised motion must be 6 finite numbers, got {full.tolist()}")
        return out[:ACTION_SIZE]

    def denormalise(self, unit: np.ndarray, out: np.ndarray | None = None) -> np.ndarray | None:
        """Return the game's action (7,), metres, of a normalised action ``unit`` (7,).

        :func:`denormalise_action` with this codec's box, into ``out`` (float32 or float64 (7,);
        default: a new float32 array). ``None`` if ``unit`` is not finite; ``ValueError`` for a
        wrong shape. A float32 or float64 ``unit`` is read as it is (other dtypes are converted).
        """
        if not (isinstance(unit, np.ndarray) and unit.dtype in _FLOATS):
            unit = np.asarray(unit, dtype=np.float64)
        if out is None:
            out = np.empty(ACTION_SIZE + 1, dtype=np.float32)
        # the kernel reads and writes 7 values without bounds checks
        if unit.shape != (ACTION_SIZE + 1,) or out.shape != (ACTION_SIZE + 1,):
            raise ValueError(
                f"a normalised action and its output must have shape (7,), got {unit.shape} "
                f"and {out.shape}"
            )
        if out.dtype not in _FLOATS:
            raise ValueError(f"the output must be float32 or float64, got {out.dtype}")
        ok = denormalise_into(unit, self._low, self._span, self._box_low, self._box_high, out)
        return out if ok else None

    def _flags_of(self, phase: int, verdict: int) -> np.ndarray:
        # The encoding of (phase, verdict) with no trajectory nor motion: the one-hots of the role.
        flat = np.zeros(self.observation_space.shape, dtype=np.float32)
        if self.role == "initiator":
            if phase in (Phase.DEMONSTRATE, Phase.JUDGE):
                flat[0 if phase == Phase.DEMONSTRATE else 1] = 1.0
        elif self.role == "any":  # a phase without trajectory nor motion (the others: encode)
            no_points = np.zeros((self.num_samples, 3))
            no_motion = np.zeros(ACTION_SIZE)
            encode_any_into(
                phase, verdict, no_points, no_motion, False, self._low, self._span, True, flat
            )
        return flat

    def _points(self, trajectory: Any, body: Body) -> np.ndarray:
        # The observed trajectory (T, 3) float64 in the encoding's frame: the action frame through
        # the body's calibration, or the camera's as it is.
        points = np.asarray(trajectory, dtype=np.float64)
        if points.shape != (self.num_samples, 3):
            raise ValueError(
                f"the observed trajectory must have shape ({self.num_samples}, 3), "
                f"got {points.shape}"
            )
        if self.frame == "action":
            return body.to_action_frame(points)
        if not np.isfinite(points).all():
            raise ValueError("the observed trajectory must be finite (no NaN or inf)")
        return np.ascontiguousarray(points)

    def encode(
        self,
        observation: Mapping[str, Any],
        body: Body,
        demonstrated: np.ndarray | None = None,
    ) -> np.ndarray:
        """Return the encoded observation (float32, in ``observation_space``) of a game observation.

        ``observation`` is the environment's Dict observation of the seat, ``body`` its body (for
        ``frame="action"``, its calibration), ``demonstrated`` the normalised motion (6,) the seat
        demonstrated in this game (default: the one :meth:`decode` remembered, the motion the game
        executes normalised). The trajectory is
        encoded in IMITATE (O1) and JUDGE (O2) only, zeros otherwise; the demonstrated motion in
        JUDGE only; with ``intents`` the observation's ``"intent"`` (M,) last.
        """
        phase = int(observation["phase"])
        verdict = int(observation["verdict"]) if self._verdict_at is not None else 0
        if self.role == "any" and (phase == Phase.IMITATE or phase == Phase.JUDGE):
            if not 0 <= verdict < len(Verdict):
                raise ValueError(f"observation verdict must be a Verdict, got {verdict}")
            motion = np.ascontiguousarray(
                self._demonstrated if demonstrated is None else demonstrated, dtype=np.float64
            )
            if motion.shape != (ACTION_SIZE,):
                raise ValueError(
                    f"the demonstrated motion must have shape (6,), got {motion.shape}"
                )
            flat = np.empty(self.observation_space.shape, dtype=np.float32)
            points = self._points(observation["trajectory"], body)
            encode_any_into(
                phase, verdict, points, motion, False, self._low, self._span,
                self.frame == "action", flat,
            )  # fmt: skip
            return self._with_intent(flat, observation)
        flags = self._flags.get((phase, verdict))
        if flags is None:
            if not (0 <= phase < len(Phase) and 0 <= verdict < len(Verdict)):
                raise ValueError(
                    "observation phase and verdict must be a Phase and a Verdict, "
                    f"got {phase}, {verdict}"
                )
            flags = self._flags[(phase, verdict)] = self._flags_of(phase, verdict)
        if self.role == "any":  # no trajectory nor motion: the kernel's encoding, cached
            return self._with_intent(flags.copy(), observation)
        flat = flags.copy()
        if phase in (Phase.IMITATE, Phase.JUDGE):
            points = self._points(observation["trajectory"], body)
            action_frame = self.frame == "action"
            encode_points_into(
                points, self._low, self._span, action_frame, flat, self._trajectory_at
            )
        if phase == Phase.JUDGE and self._demo_at is not None:
            motion = self._demonstrated if demonstrated is None else demonstrated
            motion = np.ascontiguousarray(motion, dtype=np.float64)
            if motion.shape != (ACTION_SIZE,):
                raise ValueError(
                    f"the demonstrated motion must have shape (6,), got {motion.shape}"
                )
            _clipped_into(motion, flat, self._demo_at)
        return self._with_intent(flat, observation)

    def _with_intent(self, flat: np.ndarray, observation: Mapping[str, Any]) -> np.ndarray:
        # The observation's "intent" into the last M components of ``flat`` (intents > 0).
        if self.intents:
            if "intent" not in observation:
                raise ValueError(
                    f"a codec with intents={self.intents} needs the observation's 'intent' "
                    "(build the environment with the same intents)"
                )
            flat[self._intent_at :] = observation["intent"]
        return flat

    def decode(self, action: Any, phase: int) -> np.ndarray:
        """Return the game's action (7,) float32, metres, for a role action taken in ``phase``.

        Any finite role action is valid: it is clipped into the role's box, then mapped onto the
        environment's action box (NaN, infinity or a wrong shape: ``ValueError``). Remembers the
        motion of a DEMONSTRATE turn: the returned motion (metres, float32) normalised, which is
        the commanded normalised motion clipped into ``[-1, 1]`` up to the float32 rounding of the
        metres.
        """
        action = _as_unit(action, self.action_space.shape[0], f"{self.role} action")
        unit = np.empty(ACTION_SIZE + 1)
        unit[:ACTION_SIZE] = action[:ACTION_SIZE]
        success = self.role != "imitator" and action[VERDICT_INDEX] > 0
        unit[VERDICT_INDEX] = 1.0 if success else -1.0
        out = np.empty(ACTION_SIZE + 1, dtype=np.float32)
        # The kernel checks the motion's finiteness and clips it; the verdict is checked here
        # (only its sign is passed on).
        if not denormalise_into(
            unit, self._low, self._span, self._box_low, self._box_high, out
        ) or (self.role != "imitator" and not math.isfinite(action[VERDICT_INDEX])):
            raise ValueError(f"{self.role} action contains NaN or infinity: {action.tolist()}")
        if int(phase) == Phase.DEMONSTRATE:
            # what the game executes (float32 metres), normalised: what the environment's own
            # flat mode shows its judge, bit for bit
            self._demonstrated = self.normalise_points(out[:ACTION_SIZE].reshape(2, 3)).ravel()
        return out


def _seat_codecs(raw: Any, frame: str) -> dict[str, RoleCodec]:
    """Return one ``role="any"`` :class:`RoleCodec` per agent of the unwrapped env ``raw`` (with its
    intents, if it has any)."""
    intents = getattr(raw, "intents", 0)
    return {
        agent: RoleCodec("any", raw.num_samples, raw.action_space(agent), frame, intents=intents)
        for agent in raw.possible_agents
    }


class FlatSeats(BaseWrapper):
    """AEC wrapper: every seat of a ``Dict`` game sees :class:`RoleCodec` ``role="any"`` encodings.

    Observations ``Box(-3, 3, (14 + 3 T + M,), float32)`` and actions ``Box(-1, 1, (7,),
    float32)`` as in the module docstring; rewards, infos and the turn order are the environment's.
    The environment's own ``obs_type="flat", action_type="normalized"`` gives the same encodings,
    bit for bit, without a wrapper. ``frame="action"`` needs a calibrated game.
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
    Its observations are those of the parallel env's ``obs_type="flat",
    action_type="normalized"``, bit for bit, for the same actions.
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
