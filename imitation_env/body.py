"""One agent's body: its arm, its camera, its noise, and its own random stream.

The paper assumes that "given an action, the agent can obtain the associated observation, simply by
executing the action and observing the result" (section 2.1). A :class:`Body` is that ability, given
to every agent by the environment (``env.unwrapped.body(agent)``) so that reference policies can build
their action categories without reaching into the game.

* ``execute(action)``: the commanded gripper start and end points (action frame = the agent's base
  frame, metres) are perturbed by the execution noise, mapped onto the reachable set, and the arm
  moves between them in joint space. Returns the executed gripper trajectory, world frame, ``(T, 3)``
  float64: the base-frame points mapped through the agent's base pose (its
  :class:`~imitation_env.vision.Placement`; in the default ``"shared"`` layout the base frame is the
  world frame).
* ``observe(trajectory)``: the trajectory as this agent's stereo camera reports it: the camera's rigid
  transform, then the observation noise, then clipping to ``OBSERVATION_BOUND``. ``(T, 3)`` float32,
  camera frame.
* ``perform(action, observer, rng)``: one game turn in one fused call: ``execute`` on this body,
  then ``observer.observe`` of the result, from one draw of ``6 + 3 T`` variates.
* ``to_action_frame(points)``: the calibration, camera frame -> action frame (camera -> world ->
  the agent's own base frame). Only a calibrated agent
  has it (section 5: without calibration the agent "must never calculate what action caused a given
  observation"); an uncalibrated body raises :class:`CalibrationError`.

The environment uses the same code to execute and observe the motions of a game, each body with the
game's random stream; the body's own stream (used when a policy calls it) is separate, so a policy that
rehearses its categories never changes what happens in the game.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike

from imitation_env import noise, robot, vision
from imitation_env.kernel_cache import source_digest
from imitation_env.noise import Noise, NoiseAnchor, NoiseRole, perturb_point
from imitation_env.robot import Arm, trajectory_into
from imitation_env.vision import (
    OBSERVATION_BOUND,
    Camera,
    Placement,
    placements,
    to_camera_point,
)

__all__ = [
    "ACTION_SIZE",
    "Body",
    "CalibrationError",
    "SetUp",
    "observation_noise_vector",
    "perform_kernel",
    "set_up",
    "view_of_base",
]

ACTION_SIZE = 6  # gripper start (x, y, z) then end (x, y, z), action frame, metres

# The kernels below inline those of these modules: they close over their digest (the rule of
# imitation_env.kernel_cache), or numba's cache would keep them through a change of those files.
_SOURCES = source_digest(noise, robot, vision)


def _noise_vector(noise_model: Noise, anchor: NoiseAnchor, role: NoiseRole) -> np.ndarray:
    """The noise's kernel arguments packed for the kernels below: code, level, reach, extent, centre,
    the head's axes (row by row).

    (One float64 array of 18 instead of six arguments: every argument costs at each call.)
    """
    code, level, extent, reach, centre, axes = noise_model.kernel_arguments(anchor, role=role)
    vector = np.array([code, level, reach, *extent, *centre, *axes], dtype=np.float64)
    vector.flags.writeable = False
    return vector


def _kernels(sources: str):
    """The body's kernels; ``sources`` only keys numba's cache (its one closure variable).

    The kernels call each other through the module's globals (``_perturb``, ...), not through this
    function's scope, so that their closures hold ``sources`` alone: a closure holding a function
    would change the cache key in every process.
    """

    # Inlined (inline="always"), as perturb_point is: one call per point, whose array arguments
    # and slices numba would count at every call.
    @numba.njit(cache=True, inline="always")
    def perturb(x, y, z, draws, start, vector):
        """:func:`imitation_env.noise.perturb_point` of (x, y, z) with ``draws[start:start + 3]``."""
        if sources == "":  # never true: it puts the called modules' digest into the cache key
            return x, y, z
        return perturb_point(
            x, y, z, draws[start], draws[start + 1], draws[start + 2], int(vector[0]), vector[1],
            vector[3:6], vector[2], vector[6:9], vector[9:18],
        )  # fmt: skip

    # execute, observe and perform are inlined into compiled callers too (the vector env's loop
    # calls perform at every turn of every copy): a call would count its arrays' references.
    @numba.njit(cache=True, inline="always")
    def execute(arm, vector, action, draws, out):
        """The executed trajectory of ``action`` (6,) into ``out`` (T, 3); False if not finite.

        ``vector``: the execution noise (:func:`_noise_vector`); ``draws``: its 6 variates.
        """
        if sources == "":
            return False
        for i in range(6):
            if not np.isfinite(action[i]):
                return False
        x0, y0, z0 = _perturb(action[0], action[1], action[2], draws, 0, vector)
        x1, y1, z1 = _perturb(action[3], action[4], action[5], draws, 3, vector)
        trajectory_into(arm, x0, y0, z0, x1, y1, z1, out)
        return True

    @numba.njit(cache=True, inline="always")
    def observe(rotation, translation, vector, bound, points, draws, out):
        """``points`` (N, 3), world frame, seen by the camera (noise, clip) into float32 ``out``.

        ``vector``: the observation noise in the camera's frame; ``draws``: 3 N variates, flat,
        point by point.
        """
        if sources == "":
            return
        for i in range(points.shape[0]):
            x, y, z = to_camera_point(
                rotation, translation, points[i, 0], points[i, 1], points[i, 2]
            )
            x, y, z = _perturb(x, y, z, draws, 3 * i, vector)
            out[i, 0] = min(max(x, -bound), bound)
            out[i, 1] = min(max(y, -bound), bound)
            out[i, 2] = min(max(z, -bound), bound)

    @numba.njit(cache=True, inline="always")
    def perform(arm, vector, action, rotation, translation, seen_vector, bound, draws, trajectory,
                observation):  # fmt: skip
        """:func:`execute` then :func:`observe` in one call; ``draws``: 6 + 3 T variates."""
        if sources == "" or not _execute(arm, vector, action, draws[:6], trajectory):
            return False
        _observe(rotation, translation, seen_vector, bound, trajectory, draws[6:], observation)
        return True

    return perturb, execute, observe, perform


_perturb, _execute, _observe, _perform = _kernels(_SOURCES)

perform_kernel = _perform
"""Kernel of one game turn, for compiled code that steps many games (the vector env):
``perform_kernel(arm, execution_vector, action, rotation, translation, observation_vector,
bound, draws, trajectory, observation)`` executes ``action`` (6,) float64 with the execution noise
and ``draws[:6]``, writes the trajectory (T, 3) float64, the performer's base frame, then the
observer's view of it (``rotation``, ``translation``: the map from that base frame to the
observer's camera frame, :meth:`Body.view_of`; the observation noise, ``draws[6:6 + 3 T]``, clip
to ``bound``) into ``observation`` (T, 3) float32; False (nothing valid) if ``action`` is not
finite. The arguments of a body are :meth:`Body.kernel_arguments`; :meth:`Body.perform` is this
call, then the base's placement (world frame)."""


class CalibrationError(RuntimeError):
    """Raised when an uncalibrated agent asks for the map from observations to actions."""


class SetUp(NamedTuple):
    """What an arm, a placement and an execution noise fix for every body made of them."""

    placed: bool
    """Whether the base stands apart from the world frame (not the ``"shared"`` layout's)."""
    head: NoiseAnchor
    """The anchor of the arm's set-up with the placement's stereo head, world frame."""
    execution: np.ndarray
    """The execution noise's vector for :data:`perform_kernel` (read-only; the base frame)."""


@functools.lru_cache(maxsize=64)
def _set_up(arm: Arm, placement: Placement, execution_noise: Noise) -> SetUp:
    return SetUp(
        not placement.shared,
        NoiseAnchor.of_arm(arm, placement.optical_centre, placement.head_axes),
        _noise_vector(execution_noise, NoiseAnchor.of_arm(arm), "execution"),
    )


def set_up(arm: Arm, placement: Placement, execution_noise: Noise) -> SetUp:
    """Return the :class:`SetUp` of bodies of ``arm`` at ``placement`` with ``execution_noise``:
    made once per three (cached), since every body of a game, and every reset, shares it."""
    if not isinstance(arm, Arm):
        raise ValueError(f"arm must be an Arm, got {type(arm).__name__}")
    if not isinstance(placement, Placement):
        raise ValueError(f"placement must be a Placement, got {type(placement).__name__}")
    if not isinstance(execution_noise, Noise):
        raise ValueError(f"execution_noise must be a Noise, got {type(execution_noise).__name__}")
    return _set_up(arm, placement, execution_noise)


def observation_noise_vector(
    observation_noise: Noise, head: NoiseAnchor, rotation: np.ndarray, translation: np.ndarray
) -> np.ndarray:
    """Return the observation noise's vector for :data:`perform_kernel` (read-only) of a camera
    with the map ``rotation`` (3, 3), ``translation`` (3,) m from the world frame: the noise is
    anchored in that camera's frame, where its observations are (``head``: :attr:`SetUp.head`)."""
    return _noise_vector(observation_noise, head.moved(rotation, translation), "observation")


def view_of_base(
    rotation: np.ndarray, translation: np.ndarray, base: Camera | None
) -> tuple[np.ndarray, np.ndarray]:
    """Return the rigid map ``(rotation (3, 3), translation (3,) m)`` from a base frame to a camera
    frame: the base's placement ``base`` (base -> world; None: the base is the world frame) then
    the camera's map ``rotation``, ``translation`` (world -> camera)."""
    if base is None:
        return rotation, translation
    return rotation @ base.rotation, rotation @ base.translation + translation


class Body:
    """An agent's arm, camera and noise, with its own seeded random stream.

    ``placement`` (default: the ``"shared"`` layout's) is where the agent's base and stereo head
    stand in the world (:func:`imitation_env.vision.placements`); ``camera`` maps the world frame
    to the agent's camera frame.
    """

    def __init__(
        self,
        arm: Arm,
        camera: Camera,
        num_samples: int,
        execution_noise: Noise,
        observation_noise: Noise,
        calibrated: bool,
        rng: np.random.Generator,
        placement: Placement | None = None,
    ) -> None:
        if placement is None:
            placement = placements("shared", 1)[0]
        fixed = set_up(arm, placement, execution_noise)
        if not isinstance(observation_noise, Noise):
            raise ValueError(
                f"observation_noise must be a Noise, got {type(observation_noise).__name__}"
            )
        self.placement = placement
        # The shared layout's base is the world frame: no map to apply, the default path unchanged.
        self._placed = fixed.placed
        self.arm = arm
        self.num_samples = int(num_samples)
        self.calibrated = bool(calibrated)
        self.execution_noise = execution_noise
        self.observation_noise = observation_noise
        self._camera = camera
        self._rng = rng
        # What the kernels read, made once: they are called at every step of a game. The physical
        # set-up the noise refers to is in the base (action) frame for the execution, in this
        # agent's camera frame for the observation (its head, moved from the world frame).
        self._arm = arm.record
        self._execution = fixed.execution
        self._observation = observation_noise_vector(
            observation_noise, fixed.head, camera.rotation, camera.translation
        )
        self._draws = ACTION_SIZE + 3 * self.num_samples

    @property
    def rng(self) -> np.random.Generator:
        """The body's own random stream (also the one a reference policy draws its choices from)."""
        return self._rng

    def execute(self, action: ArrayLike, rng: np.random.Generator | None = None) -> np.ndarray:
        """Execute ``action`` (6,) on the arm; return the gripper trajectory ``(T, 3)``, world frame, m.

        ``action`` is in the agent's action frame (its base frame); the trajectory is mapped to the
        world frame through the base's placement. ``rng`` defaults to the body's own stream; the
        environment passes the game's stream. Draws 6 uniform variates (the execution noise).
        """
        action = _as_action(action)
        rng = self._stream(rng)
        out = np.empty((self.num_samples, 3))
        if not _execute(self._arm, self._execution, action, rng.random(ACTION_SIZE), out):
            raise ValueError(f"action must be finite (no NaN or inf), got {action}")
        return self.placement.to_world(out) if self._placed else out

    def observe(self, trajectory: ArrayLike, rng: np.random.Generator | None = None) -> np.ndarray:
        """Return ``trajectory`` (world frame) as this agent's camera sees it: ``(T, 3)`` float32, m.

        Any ``(..., 3)`` array of points is accepted; draws 3 uniform variates per point.
        """
        rng = self._stream(rng)
        points = _as_points(trajectory)
        flat = np.ascontiguousarray(points.reshape(-1, 3))
        out = np.empty(flat.shape, dtype=np.float32)
        camera = self._camera
        _observe(
            camera.rotation, camera.translation, self._observation, OBSERVATION_BOUND, flat,
            rng.random(flat.size), out,
        )  # fmt: skip
        return out.reshape(points.shape)

    def perform(
        self, action: ArrayLike, observer: Body, rng: np.random.Generator | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Execute ``action`` (6,) and let ``observer`` see it, in one call (one game turn).

        Returns the executed trajectory ``(T, 3)`` float64, world frame, m, and ``observer``'s
        observation of it ``(T, 3)`` float32, its camera frame, m: the same values as
        ``observer.observe(self.execute(action, rng), rng)``. Draws 6 + 3 T uniform variates from
        ``rng`` (default: this body's own stream).
        """
        action = _as_action(action)
        rng = self._stream(rng)
        if not isinstance(observer, Body) or observer.num_samples != self.num_samples:
            raise ValueError(
                f"observer must be a Body with num_samples={self.num_samples}, got {observer!r}"
            )
        trajectory = np.empty((self.num_samples, 3))
        observation = np.empty((self.num_samples, 3), dtype=np.float32)
        rotation, translation = observer.view_of(self)
        if not _perform(
            self._arm, self._execution, action, rotation, translation, observer._observation,
            OBSERVATION_BOUND, rng.random(self._draws), trajectory, observation,
        ):  # fmt: skip
            raise ValueError(f"action must be finite (no NaN or inf), got {action}")
        if self._placed:
            trajectory = self.placement.to_world(trajectory)
        return trajectory, observation

    def kernel_arguments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return what :data:`perform_kernel` reads of this body: ``(arm record, execution noise
        vector, camera rotation, camera translation, observation noise vector)`` (read-only; the
        camera maps the world frame to this body's camera frame).

        For compiled code that steps many games (the vector env), not for policies: it holds the
        camera's transform, which an uncalibrated agent must not use. The kernel's observer
        transform is :meth:`view_of` the performer, which is the camera's own in the ``"shared"``
        layout.
        """
        camera = self._camera
        return self._arm, self._execution, camera.rotation, camera.translation, self._observation

    def view_of(self, performer: Body) -> tuple[np.ndarray, np.ndarray]:
        """Return the rigid map ``(rotation (3, 3), translation (3,) m)`` from ``performer``'s base
        frame (where its arm executes) to this body's camera frame: base -> world -> camera.

        This camera's own transform when the base is the world frame (the ``"shared"`` layout).
        For compiled code that executes in the base frame (:data:`perform_kernel`), like
        :meth:`kernel_arguments`.
        """
        base = performer.placement.base if performer._placed else None
        return view_of_base(self._camera.rotation, self._camera.translation, base)

    def execute_and_observe(self, action: ArrayLike) -> np.ndarray:
        """Execute ``action`` and observe it with the body's own stream: ``(T, 3)`` float32, camera frame."""
        return self.perform(action, self, self._rng)[1]

    def to_action_frame(self, points: ArrayLike) -> np.ndarray:
        """Map camera-frame points ``(..., 3)`` to the action frame (float64, m); calibrated agents only.

        The action frame is the agent's own base frame: camera -> world -> base.
        """
        if not self.calibrated:
            raise CalibrationError(
                "this agent is uncalibrated: its observation and action spaces are not related by a "
                "known transform (paper, section 5)"
            )
        world = self._camera.to_world(points)
        return self.placement.to_base(world) if self._placed else world

    def random_action(self) -> np.ndarray:
        """Return a random action (6,): two reachable gripper points, action frame, m."""
        return self.arm.sample_reachable(self._rng, 2).reshape(ACTION_SIZE)

    def _stream(self, rng: np.random.Generator | None) -> np.random.Generator:
        if rng is None:
            return self._rng
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        return rng


def _as_action(action: ArrayLike) -> np.ndarray:
    """Return ``action`` as a contiguous float64 (6,) array (finiteness: the kernels check it)."""
    if (
        type(action) is np.ndarray
        and action.dtype == np.float64
        and action.shape == (ACTION_SIZE,)
        and action.flags.c_contiguous
    ):
        return action
    try:
        array = np.ascontiguousarray(action, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError("action must be a numeric array of shape (6,)") from error
    if array.shape != (ACTION_SIZE,):
        raise ValueError(f"action must have shape (6,) (start xyz, end xyz), got {array.shape}")
    return array


def _as_points(value: ArrayLike) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError("trajectory must be a numeric array of shape (..., 3)") from error
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(f"trajectory must have shape (..., 3), got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError("trajectory must be finite (no NaN or inf)")
    return array
