"""What an agent's stereo camera reports: gripper points in the agent's own camera frame.

## Description

Section 2 of the paper: the vision system (a stereo head) finds "the coordinates of the gripper in
the captured images"; the result is a three-dimensional time series. In simulation the camera is a
rigid transform of the world frame. Section 5 asks whether the agents need their observation space
*calibrated* to their action space; an uncalibrated agent simply does not know its :class:`Camera`.

## Frames and units

Metres. In the default ``"shared"`` layout the *world frame* is the robot base frame (x forward, y
left, z up, origin on the table under the base axis; see :mod:`imitation_env.robot`), the same for
every agent; in the ``"facing"`` layout it is the table's frame (z up, origin on the table at its
centre) and each agent has its own base frame (below). A camera maps a world point ``p`` to

    c = R p + t          (to_camera)          p = R^T (c - t)          (to_world)

with ``R`` a proper rotation (orthonormal, det +1) and ``t`` a translation (m). Points are row
vectors of shape ``(..., 3)``.

## Layouts

Each agent "has a head with a stereo camera and a robot arm" (section 2). A :class:`Placement` says
where they stand: the agent's *base pose* (base frame -> world, ``w = R_b p + t_b``) and its head
(optical centre and axes, world frame; :mod:`imitation_env.noise` uses them). :func:`placements`:

* ``"shared"`` (default, the environment before layouts): every base is the world frame and every
  head is at :data:`~imitation_env.noise.OPTICAL_CENTRE` = (0, 0, 1) m looking straight down, so an
  agent sees its partner's arm exactly where it sees its own.
* ``"facing"``: the robots around a round table. Agent ``k`` of ``N`` stands at azimuth ``2 pi k /
  N`` on the circle of radius :data:`TABLE_RADIUS` = 0.3 m about the table centre, its base x axis
  pointing at the centre (``R_b`` a turn about z by the azimuth + pi, ``t_b`` its position on the
  table). With two agents the bases stand 0.6 m apart facing each other, and their workspaces
  (0.44 m horizontal reach) overlap over the middle of the table. Each head stands
  :data:`HEAD_HEIGHT` = 1 m above its own base and looks at the point :data:`LOOK_AT_HEIGHT` = 0.2
  m above the table centre (tilted 20.6 degrees from the vertical), its baseline horizontal towards
  the robot's right. (With many agents the bases crowd the circle; the simulation lets them
  overlap.)

An agent executes in its own base frame (its action frame is its base frame, in every layout): a
gripper point ``p`` of agent ``j`` is at ``w = R_bj p + t_bj`` in the world, and agent ``k`` sees it
through its own camera at ``c = R_k w + t_k``. The camera is, in every layout, a random relabelling
of the world frame (below), drawn with the same draws in every layout. *Calibrated* means the agent
knows the map from its camera frame to its own base frame, ``p = R_bk^T (R_k^T (c - t_k) - t_bk)``
(``Body.to_action_frame``); in the ``"shared"`` layout that is the camera's inverse.

## Random cameras

:meth:`Camera.random` (:func:`random_pose`, the same draws as arrays) draws, from the given
``numpy.random.Generator`` only, a rotation uniformly
distributed over SO(3) (Haar measure: a unit quaternion from a normalised 4-D standard Gaussian)
and a translation uniform in the ball of radius ``max_translation`` (a Gaussian direction and a
radius ``max_translation * U^(1/3)``).

## Observation bound

``OBSERVATION_BOUND = 1.5`` (m) bounds every camera-frame coordinate of any observation of a
reachable gripper point, with noise, under any random camera with the default ``max_translation =
0.5``:

* every reachable point of the default arm is within ``P = 0.54`` m of the world origin: its
  wrist-pitch axis is within ``upper_arm + forearm = 0.44`` m of the shoulder axis at ``(0, 0,
  0.20)`` and the gripper hangs ``hand = 0.10`` m below it, so ``|p| <= 0.44 + |0.20 - 0.10|`` (the
  actual maximum is 0.519 m);
* a rotation preserves the norm and ``|t| <= 0.5``, so each camera-frame coordinate satisfies
  ``|c_i| <= |c| <= P + 0.5 = 1.04`` m; execution noise does not matter here because the arm only
  ever reaches reachable points;
* observation noise at level ``l`` adds at most ``l * extent_i <= l * 0.88`` m per coordinate in
  ``"range"`` mode (the workspace extent is (0.82, 0.88, 0.46) m), or multiplies by at most ``1 +
  l`` in ``"relative"`` mode;
* in ``"physical"`` mode observation noise moves a point along the viewing ray by at most ``l``
  times its distance from the optical centre, at most ``P + |OPTICAL_CENTRE| = 1.54`` m.

* in ``"stereo"`` mode (:mod:`imitation_env.noise`) the disparity of a point at depth ``Z`` is ``f
  b / Z`` (``f b = 52.5`` px m), at least 34.1 px for ``Z <= 1.54`` m, and the error the pixel
  errors and the rounding add to it is at most ``e = 2 * 11 l + 1/32`` px; the triangulated point
  moves from ``p`` by at most ``(f b / (f b / Z - e) - Z)`` in depth plus ``Z' * 11 l * sqrt(2) /
  f`` sideways.

So the bound holds for any noise level up to 0.4 in the ``"range"`` and ``"relative"`` modes
(``1.04 * 1.4 = 1.456``, ``1.04 + 0.4 * 0.88 = 1.392``), eight times the paper's 5%, up to 0.29
in ``"physical"`` mode (``0.54 + 0.29 * 1.54 + 0.5 = 1.487``) and up to 0.3 in ``"stereo"`` mode
(``e = 6.63`` px: the point moves by at most 0.39 m, ``0.54 + 0.39 + 0.5 = 1.43``).

In the ``"facing"`` layout every gripper point is within ``TABLE_RADIUS + 0.54 = 0.84`` m of the
world origin (its base is 0.3 m from it; actual maximum 0.733 m), so noise-free ``|c_i| <= 0.84 +
0.5 = 1.34`` m, and every head is ``sqrt(0.3^2 + 1^2) = 1.044`` m from the origin, so a gripper
point is at most 1.884 m from a head. The bound then holds up to 0.08 in the ``"physical"`` mode
(``0.84 + 0.08 * 1.884 + 0.5 = 1.49``) and in the ``"stereo"`` mode (``f b / 1.884 = 27.9`` px,
``e = 1.79`` px: the point moves by at most 0.13 m, ``0.84 + 0.13 + 0.5 = 1.47``), both above the
paper's 5%, up to 0.11 in ``"relative"`` (``1.34 * 1.11 = 1.49``) and up to 0.18 in ``"range"``
(``1.34 + 0.18 * 0.88 = 1.498``). ``tests/test_layout_stereo.py`` checks these numbers and
samples the bound. The environment's observation Box is
``[-OBSERVATION_BOUND, OBSERVATION_BOUND]`` and observations are clipped to it, so an unusual
configuration (larger noise, translation or arm) is clipped rather than leaving the space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numba
import numpy as np
from numpy.typing import ArrayLike

from imitation_env import checks
from imitation_env.noise import HEAD_AXES, OPTICAL_CENTRE

__all__ = [
    "HEAD_HEIGHT",
    "LAYOUTS",
    "LOOK_AT_HEIGHT",
    "OBSERVATION_BOUND",
    "TABLE_RADIUS",
    "Camera",
    "Layout",
    "Placement",
    "placements",
    "random_pose",
    "to_camera_into",
    "to_camera_point",
    "to_world_into",
]

Layout = Literal["shared", "facing"]
"""Where the agents' arms and heads stand (module docstring, "Layouts")."""
LAYOUTS: tuple[str, ...] = get_args(Layout)
"""The :data:`Layout` names, in order."""
TABLE_RADIUS = 0.3
"""``"facing"``: every base stands this far (m) from the table centre, facing it."""
HEAD_HEIGHT = 1.0
"""Height (m) of every stereo head's optical centre above the table, over its own base."""
LOOK_AT_HEIGHT = 0.2
"""``"facing"``: every head looks at the point this high (m) above the table centre (the height of
the shoulder axis, the middle of the workspace's height)."""

OBSERVATION_BOUND: float = 1.5
"""Bound (m) on |coordinate| of any camera-frame observation; derivation in the module docstring."""

# -- kernels: the camera transform, once (numba, no fast-math). Camera's methods validate and call
# them; Body composes to_camera_point into its fused observation. They check at most finiteness.


@numba.njit(cache=True, inline="always")
def to_camera_point(rotation, translation, x, y, z):
    """Kernel: ``rotation @ (x, y, z) + translation`` for one world point (m): a tuple (x, y, z)."""
    return (
        (rotation[0, 0] * x + rotation[0, 1] * y + rotation[0, 2] * z) + translation[0],
        (rotation[1, 0] * x + rotation[1, 1] * y + rotation[1, 2] * z) + translation[1],
        (rotation[2, 0] * x + rotation[2, 1] * y + rotation[2, 2] * z) + translation[2],
    )


@numba.njit(cache=True)
def to_camera_into(rotation, translation, points, out):
    """Kernel: ``out[i] = rotation @ points[i] + translation`` for world points (N, 3), m.

    Returns False (``out`` then unspecified) if a point is not finite.
    """
    finite = True
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        finite &= np.isfinite(x) and np.isfinite(y) and np.isfinite(z)
        out[i, 0], out[i, 1], out[i, 2] = to_camera_point(rotation, translation, x, y, z)
    return finite


@numba.njit(cache=True)
def to_world_into(rotation, translation, points, out):
    """Kernel: ``out[i] = rotation.T @ (points[i] - translation)`` for camera points (N, 3), m.

    Returns False (``out`` then unspecified) if a point is not finite.
    """
    finite = True
    for i in range(points.shape[0]):
        x = points[i, 0] - translation[0]
        y = points[i, 1] - translation[1]
        z = points[i, 2] - translation[2]
        finite &= np.isfinite(x) and np.isfinite(y) and np.isfinite(z)
        for j in range(3):
            out[i, j] = rotation[0, j] * x + rotation[1, j] * y + rotation[2, j] * z
    return finite


@dataclass(frozen=True, eq=False)
class Camera:
    """A rigid transform world -> camera frame: ``c = rotation @ p + translation`` (m).

    ``rotation`` (3, 3) must be a proper rotation (orthonormal to 1e-9, det +1) and ``translation``
    (3,) finite; otherwise ``ValueError``. Both are stored as read-only float64 copies.
    """

    rotation: np.ndarray
    translation: np.ndarray

    def __post_init__(self) -> None:
        rotation = checks.rotation("rotation", self.rotation)
        translation = checks.vector3("translation", self.translation)
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "translation", translation)

    def to_camera(self, points_world: ArrayLike) -> np.ndarray:
        """Return ``points_world`` (..., 3), world frame, in this camera's frame: float64, m."""
        return self._apply(to_camera_into, points_world, "points_world")

    def to_world(self, points_camera: ArrayLike) -> np.ndarray:
        """Return ``points_camera`` (..., 3), camera frame, in the world frame: float64, m."""
        return self._apply(to_world_into, points_camera, "points_camera")

    def _apply(self, kernel, value: ArrayLike, name: str) -> np.ndarray:
        # The shape is checked here, finiteness by the kernel (one pass instead of two).
        try:
            points = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{name} must be a numeric array of shape (..., 3)") from error
        if points.ndim == 0 or points.shape[-1] != 3:
            raise ValueError(f"{name} must have shape (..., 3), got {points.shape}")
        flat = np.ascontiguousarray(points.reshape(-1, 3))
        out = np.empty(flat.shape)
        if not kernel(self.rotation, self.translation, flat, out):
            raise ValueError(f"{name} must be finite (no NaN or inf)")
        return out.reshape(points.shape)

    @classmethod
    def identity(cls) -> Camera:
        """Return the calibrated-by-construction camera whose frame is the world frame."""
        return cls(np.eye(3), np.zeros(3))

    @classmethod
    def random(cls, rng: np.random.Generator, max_translation: float = 0.5) -> Camera:
        """Return a camera: uniformly random rotation, translation with ``|t| <= max_translation``.

        Draws only from ``rng``: 4 Gaussians for the rotation (uniform over SO(3): the draws and
        the matrix of ``scipy.spatial.transform.Rotation.random(rng=rng)``), then 3 Gaussians and
        1 uniform for the translation (uniform in the ball); a degenerate (near-zero) Gaussian
        vector is redrawn, which has probability ~0.
        """
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        max_translation = checks.number("max_translation (m)", max_translation, 0.0)
        return cls(*random_pose(rng, max_translation))

    def __repr__(self) -> str:
        return f"Camera(rotation={self.rotation.tolist()}, translation={self.translation.tolist()})"


def random_pose(rng: np.random.Generator, max_translation: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the ``(rotation (3, 3), translation (3,) m)`` that :meth:`Camera.random` makes its
    camera of, from the same draws of ``rng``; unchecked (``max_translation`` a float >= 0).

    For code that needs a random camera's map and not the camera (the vector env's resets).
    """
    rotation = _random_rotation(rng)
    direction = rng.standard_normal(3)
    norm = np.linalg.norm(direction)
    while norm < 1e-12:
        direction = rng.standard_normal(3)
        norm = np.linalg.norm(direction)
    radius = max_translation * rng.random() ** (1.0 / 3.0)
    return rotation, radius * direction / norm


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    # The unit quaternion of 4 Gaussians (x, y, z, w), as a matrix. On Python floats, in this
    # order, it is exactly scipy's Rotation.random(rng=rng).as_matrix() (tests/test_vision.py),
    # without the cost of scipy's array machinery at every camera of every reset.
    x, y, z, w = rng.standard_normal(4).tolist()
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    while norm < 1e-12:
        x, y, z, w = rng.standard_normal(4).tolist()
        norm = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    xx, yy, zz, ww = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [xx - yy - zz + ww, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -xx + yy - zz + ww, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -xx - yy + zz + ww],
        ]
    )


@dataclass(frozen=True, eq=False)
class Placement:
    """Where one agent stands: its base pose and its stereo head, world frame (m).

    ``base`` maps the agent's base frame (its action frame) to the world frame, ``w = R p + t``
    (stored as a :class:`Camera`, whose ``to_camera`` is that map); ``optical_centre`` (3,) and
    ``head_axes`` (3, 3, rows: baseline, image rows, optical axis) are the head, world frame.
    ``shared`` is True for the identity base (the ``"shared"`` layout), so that callers can skip
    the maps.
    """

    base: Camera
    optical_centre: tuple[float, float, float]
    head_axes: tuple[tuple[float, float, float], ...]

    @property
    def shared(self) -> bool:
        """Whether the base frame is the world frame (the ``"shared"`` layout's placement)."""
        return bool(
            (self.base.rotation == np.eye(3)).all() and (self.base.translation == 0.0).all()
        )

    def to_world(self, points_base: ArrayLike) -> np.ndarray:
        """Return base-frame points (..., 3) in the world frame: float64, m."""
        return self.base.to_camera(points_base)

    def to_base(self, points_world: ArrayLike) -> np.ndarray:
        """Return world-frame points (..., 3) in this agent's base frame: float64, m."""
        return self.base.to_world(points_world)


def placements(layout: str, num_agents: int) -> tuple[Placement, ...]:
    """Return every agent's :class:`Placement` in ``layout`` (one of :data:`LAYOUTS`), in order.

    ``"shared"``: every base is the world frame and every head is the default one
    (:data:`~imitation_env.noise.OPTICAL_CENTRE`, :data:`~imitation_env.noise.HEAD_AXES`).
    ``"facing"``: agent ``k``'s base stands at azimuth ``2 pi k / num_agents`` on the circle of
    radius :data:`TABLE_RADIUS` around the table centre, its x axis towards the centre; its head
    is :data:`HEAD_HEIGHT` above its base, looking at the point :data:`LOOK_AT_HEIGHT` above the
    centre, the baseline horizontal. Raises ``ValueError`` on an unknown layout or
    ``num_agents < 1``.
    """
    checks.choice("layout", layout, LAYOUTS)
    num_agents = checks.integer("num_agents", num_agents, 1)
    if layout == "shared":
        shared = Placement(Camera.identity(), OPTICAL_CENTRE, HEAD_AXES)
        return (shared,) * num_agents
    result = []
    target = np.array([0.0, 0.0, LOOK_AT_HEIGHT])
    for k in range(num_agents):
        azimuth = 2.0 * math.pi * k / num_agents
        position = TABLE_RADIUS * np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
        yaw = azimuth + math.pi  # the base's x axis points at the centre
        c, s = math.cos(yaw), math.sin(yaw)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        centre = position + np.array([0.0, 0.0, HEAD_HEIGHT])
        optical_axis = (target - centre) / np.linalg.norm(target - centre)
        baseline = -rotation[:, 1]  # towards the robot's right, horizontal
        rows = np.cross(optical_axis, baseline)
        axes = np.stack([baseline, rows, optical_axis])
        result.append(
            Placement(
                Camera(rotation, position),
                _triple(centre),
                (_triple(axes[0]), _triple(axes[1]), _triple(axes[2])),
            )
        )
    return tuple(result)


def _triple(vector: np.ndarray) -> tuple[float, float, float]:
    return float(vector[0]), float(vector[1]), float(vector[2])
