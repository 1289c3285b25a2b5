"""Execution and observation noise: the paper's "noise (e.g. 5%)".

## Description

Section 2 of the paper: "Both in the simulated execution and observation of actions, noise (e.g.
5%) is added for simulating imprecision when performed on real physical robots." The paper does not
say 5% *of what*. :class:`Noise` implements four readings, selected by ``mode``; every variate is
``u ~ U(-1, 1)``, three per point, ``(u0, u1, u2)``:

| mode                     | a point ``p`` becomes                       | "5%" means                    |
|--------------------------|---------------------------------------------|-------------------------------|
| ``"physical"`` (default) | execution: ``p + level * reach * w``, ``w`` | 5% of the arm's reach (upper  |
|                          | uniform in the unit ball                    | arm + forearm + hand)         |
|                          | observation: ``o + (p - o) (1 + level u0)`` | 5% of the distance from the   |
|                          |                                             | camera's optical centre ``o`` |
| ``"range"``              | ``p_i + u_i * level * extent_i``            | 5% of the workspace's size    |
|                          |                                             | along that axis               |
| ``"relative"``           | ``p_i * (1 + u_i * level)``                 | 5% of the coordinate's value  |
| ``"stereo"``             | execution: as ``"physical"``                | 5% of the arm's reach         |
|                          | observation: projected into a pinhole       | a pixel error of 5% of SVS's  |
|                          | stereo pair, pixel error in both images,    | correlation window (11 px),   |
|                          | disparity quantised, triangulated back      | i.e. 0.55 px                  |

* ``"physical"`` gives both noises a meaning on the physical set-up, independent of the coordinate
  frame that describes it. *Execution*: a real arm's position error comes from its joints; a small
  joint-angle error ``dq`` moves the gripper by up to ``reach * dq``, in any direction. The noise is
  a displacement uniform in a ball of radius ``level * reach`` (2.7 cm at 5% for the default arm,
  reach 0.22 + 0.22 + 0.10 = 0.54 m): isotropic and additive, so its distribution is the same in
  every rigidly moved frame. The ball is drawn from the three variates by inversion (``cos(theta) =
  u0``, ``phi = pi u1``, radius ``((u2 + 1) / 2)^(1/3)``), which is exactly uniform in volume.
  *Observation*: a stereo head triangulates depth along each viewing ray, and depth is what it
  measures worst; the noise moves the point along the ray from the optical centre ``o`` by up to
  ``level`` times its distance from ``o``. It depends only on where the point is relative to the
  camera, so it commutes exactly with any rigid change of frame (move ``o`` and ``p`` together and
  the same variates give the moved result). The lateral error of a stereo head is smaller than its
  depth error by the ratio baseline / depth and is left out; a real head's depth error grows with
  the square of the depth, and the linear law is used because it anchors "5%" to one stated quantity
  (the distance) without a second, unstated reference depth. Only ``u0`` is used; ``u1`` and ``u2``
  are drawn and ignored, so the random stream advances as in the other modes.
* ``"stereo"`` models the head itself. The point is expressed in the head's frame (origin the
  optical centre ``o``, axes :data:`HEAD_AXES`: ``X`` along the baseline, ``Y`` down the image rows,
  ``Z`` along the optical axis) and projected into a rectified pinhole pair whose cameras sit at
  ``X = -b/2`` and ``X = +b/2``: ``u_left = f (X + b/2) / Z``, ``u_right = f (X - b/2) / Z``,
  ``v = f Y / Z`` (pixels from the principal point). Each gets a pixel error ``s u0``, ``s u1``,
  ``s u2`` with ``s = level * 11`` px (the three variates: two columns and the one row a rectified
  matcher shares between the images); the disparity ``d = u_left - u_right`` is rounded to the
  SVS's 1/16 px (and is at least one step); then ``Z' = f b / d``, ``X' = Z' (u_left + u_right) /
  (2 f)``, ``Y' = Z' v / f``, back to the points' frame. The depth error is ``Z^2 / (f b)`` times
  the disparity error, the SVS manual's range-resolution law ``dr = r^2 / (b f) dd``: it grows with
  the square of the distance; the lateral errors (the pixel error times ``Z / f``) are smaller by
  a factor of about ``b / Z``. Like ``"physical"``, it depends only on where the point is
  relative to the head, so it commutes with any rigid change of frame. ``level = 0`` is a perfect
  head: an exact copy (no pixel error, no quantisation).

  *The head's numbers* (:data:`STEREO_BASELINE`, :data:`STEREO_FOCAL`, :data:`STEREO_IMAGE`,
  :data:`STEREO_DISPARITY_STEP`): the paper's vision system is "based on the Small Vision System
  (SVS)" (K. Konolige, SRI), sold with Videre Design's stereo heads. Baseline ``b = 0.09`` m: the
  STH-MDCS and STH-DCSG user's manuals (Videre Design, 2001 and 2005, "Hardware Overview": two
  imagers "separated by a fixed distance of 9 cm"). Image 640 x 480: the STH-DCSG's two Micron
  MT9V022 imagers (STH-DCSG manual, "Characteristics"), whose pixels are 6.0 um (MT9V022
  datasheet, key performance parameters). Disparity step 1/16 px: the SVS user manual ("Disparities
  are interpolated to 1/16 pixel", section 3.3, "Range Resolution", which also gives ``dr = (r^2 /
  bf) dd``). The lens: the heads take standard C/CS-mount lenses and we found no published value
  for the lens of the paper's set-up, so the focal length is a choice, 3.5 mm (``f = 3.5 mm / 6.0
  um = 583.3`` px, a horizontal field of view of 57.5 degrees): a short lens of the kind sold for
  these heads, wide enough that most of the workspace is in view from 1 m (92.6% of reachable
  points in the default layout; the model does not lose points outside the image, it triangulates
  them as an unbounded image would). The pixel error: no published value either (the manual names
  "video noise, matching errors, and the spreading effect of the correlation window" without a
  number); the level is read as a fraction of the correlation window, whose published typical
  sizes are 9 x 9 and 11 x 11 (SVS user manual, section 2.4), so the paper's 5% is 0.55 px. None of
  these values was fitted to results. At 5% the RMS observation error of a reachable point is 6
  mm (``"physical"``: 24 mm).
* ``"range"`` is independent of where the frame's origin is, but each axis gets its own extent,
  so it depends on the frame's orientation: ``extent`` is the per-axis size of the workspace box.
* ``"relative"`` is de Boer's reading in the vowel games (noise proportional to each formant). In
  Cartesian coordinates it is tied to the frame: the noise vanishes at the frame's origin and
  along its axes' planes, so in the world frame execution noise vanishes near the base axis (x,
  y) and near the table (z), and in a random camera frame its size depends on where the random
  transform put the origin. Kept for comparison with earlier results.

Each coordinate gets its own variate; the number of variates drawn is always ``points.size``,
whatever the level (even 0) and mode, so that a random stream shared with other consumers stays
aligned when the noise changes; ``level = 0`` returns an exact copy.

## Frames and units

Metres; ``level`` is a fraction; the stereo pair's image coordinates are pixels. The noise is
applied in whatever frame ``points`` are given; the :class:`NoiseAnchor` holds the physical
quantities the noise refers to *in that frame* (the workspace extent, the arm's reach, the optical
centre and the head's axes). :meth:`NoiseAnchor.of_arm` gives them in
the world frame; :meth:`NoiseAnchor.moved` expresses the same physical set-up in a frame ``c = R p
+ t`` (the body applies execution noise in its base frame and observation noise in the camera
frame, with the head moved into the camera frame).

The optical centre: :data:`OPTICAL_CENTRE` = (0, 0, 1.0) m, world frame: the stereo head 1 m above
the table on the base axis, looking down. The workspace is a solid of revolution about the base
axis, and this is the one placement that sees it the same at every base angle; the gripper is then
0.52 to 1.1 m from the optical centre. :data:`HEAD_AXES`: that head looks straight down. These are
the ``"shared"`` layout's head; :mod:`imitation_env.vision` places the heads of the other layouts.

## One implementation

Each formula exists once, in the numba kernel :func:`perturb_point` (one point, three variates).
:func:`perturb_kernel` applies it to an array, and :meth:`Noise.perturb` is the checked entry point.
Compiled code elsewhere (the body's fused observation) calls :func:`perturb_point` with the
arguments :meth:`Noise.kernel_arguments` returns; nothing else reimplements the noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numba
import numpy as np
from numpy.typing import ArrayLike

from imitation_env import checks
from imitation_env.robot import Arm

__all__ = [
    "MODE_CODES",
    "OPTICAL_CENTRE",
    "Noise",
    "NoiseAnchor",
    "NoiseMode",
    "NoiseRole",
    "perturb_kernel",
    "perturb_point",
]

NoiseMode = Literal["physical", "range", "relative", "stereo"]
NoiseRole = Literal["execution", "observation"]

OPTICAL_CENTRE: tuple[float, float, float] = (0.0, 0.0, 1.0)
"""The stereo head's optical centre, world frame (m): 1 m above the table on the base axis."""

HEAD_AXES: tuple[tuple[float, float, float], ...] = (
    (0.0, -1.0, 0.0),
    (-1.0, 0.0, 0.0),
    (0.0, 0.0, -1.0),
)
"""The stereo head's axes, world frame, one per row: along the baseline (left to right camera),
down the image rows, along the optical axis. The default head looks straight down with its
baseline across the arm's forward direction (a proper rotation: row 0 x row 1 = row 2)."""

STEREO_BASELINE = 0.09
"""Baseline b of the stereo pair (m): 9 cm, the STH-MDCS and STH-DCSG heads (module docstring)."""
STEREO_PIXEL = 6.0e-6
"""Pixel pitch (m) of the STH-DCSG's Micron MT9V022 imagers, 6.0 um."""
STEREO_LENS = 3.5e-3
"""Lens focal length (m), a choice (no published value for the lens shipped; module docstring)."""
STEREO_FOCAL = STEREO_LENS / STEREO_PIXEL
"""Focal length f in pixels (583.3 px)."""
STEREO_IMAGE = (640, 480)
"""Image size (columns, rows) of the STH-DCSG, pixels."""
STEREO_DISPARITY_STEP = 1.0 / 16.0
"""SVS's disparity resolution (px): disparities are interpolated to 1/16 pixel."""
STEREO_WINDOW = 11.0
"""SVS correlation window width (px) that the observation level is a fraction of (module docstring)."""

# Kernel codes: one per formula.
RELATIVE, RANGE, ARM_BALL, STEREO_RAY, STEREO_PAIR = 0, 1, 2, 3, 4
MODE_CODES: dict[tuple[str, str], int] = {
    ("relative", "execution"): RELATIVE,
    ("relative", "observation"): RELATIVE,
    ("range", "execution"): RANGE,
    ("range", "observation"): RANGE,
    ("physical", "execution"): ARM_BALL,
    ("physical", "observation"): STEREO_RAY,
    ("stereo", "execution"): ARM_BALL,
    ("stereo", "observation"): STEREO_PAIR,
}
"""Kernel code of each (mode, role): the ``code`` argument of :func:`perturb_point`."""


# perturb_point and _stereo_point are inlined into their callers (inline="always"): compiled loops
# call them once per point, and a call counts the references of its array arguments.


@numba.njit(cache=True, inline="always")
def perturb_point(
    x, y, z, r0, r1, r2, code, level, extent, reach, centre, axes
):  # pragma: no cover
    """One point ``(x, y, z)`` perturbed with the three draws ``r0, r1, r2`` in [0, 1).

    Returns the perturbed ``(x, y, z)`` (same frame, m). ``code``: :data:`MODE_CODES`; ``extent``
    (3,), ``reach`` (m), ``centre`` (3,) and ``axes`` (9,: the head's axes, row by row) are the
    :class:`NoiseAnchor`'s quantities in the points' frame. Unchecked: the caller passes finite
    values. Each draw becomes ``u = -1 + 2 r``, which is how numpy computes ``rng.uniform(-1, 1)``
    from ``rng.random()``, so the result is bit for bit the same as with numpy's uniform variates.
    """
    u0 = -1.0 + 2.0 * r0
    u1 = -1.0 + 2.0 * r1
    u2 = -1.0 + 2.0 * r2
    if code == RELATIVE:
        return x * (1.0 + level * u0), y * (1.0 + level * u1), z * (1.0 + level * u2)
    if code == RANGE:
        return (
            x + u0 * (level * extent[0]),
            y + u1 * (level * extent[1]),
            z + u2 * (level * extent[2]),
        )
    if code == ARM_BALL:
        cos_theta = u0
        sin_theta = math.sqrt(max(0.0, 1.0 - cos_theta * cos_theta))
        phi = math.pi * u1
        radius = level * reach * (0.5 * (u2 + 1.0)) ** (1.0 / 3.0)
        return (
            x + radius * sin_theta * math.cos(phi),
            y + radius * sin_theta * math.sin(phi),
            z + radius * cos_theta,
        )
    if code == STEREO_PAIR:
        return _stereo_point(x, y, z, u0, u1, u2, level, centre, axes)
    # STEREO_RAY: along the viewing ray, by up to level times the distance from the optical centre.
    scale = 1.0 + level * u0
    if scale == 1.0:  # exact copy at level 0 (o + (p - o) would round)
        return x, y, z
    return (
        centre[0] + (x - centre[0]) * scale,
        centre[1] + (y - centre[1]) * scale,
        centre[2] + (z - centre[2]) * scale,
    )


@numba.njit(cache=True, inline="always")
def _stereo_point(x, y, z, u0, u1, u2, level, centre, axes):  # pragma: no cover
    # The pinhole stereo pair of the module docstring: project, add pixel error, quantise the
    # disparity, triangulate, back to the points' frame.
    if level == 0.0:  # a perfect head: an exact copy, as every mode at level 0
        return x, y, z
    dx, dy, dz = x - centre[0], y - centre[1], z - centre[2]
    across = axes[0] * dx + axes[1] * dy + axes[2] * dz
    down = axes[3] * dx + axes[4] * dy + axes[5] * dz
    # a point on or behind the image plane is never seen by a real head; keep the division finite
    depth = max(axes[6] * dx + axes[7] * dy + axes[8] * dz, 1e-9)
    half = 0.5 * STEREO_BASELINE
    pixels = level * STEREO_WINDOW
    u_left = STEREO_FOCAL * (across + half) / depth + pixels * u0
    u_right = STEREO_FOCAL * (across - half) / depth + pixels * u1
    row = STEREO_FOCAL * down / depth + pixels * u2
    step = STEREO_DISPARITY_STEP
    # SVS reports disparities in 1/16 px; a match never has a disparity below one step
    disparity = max(math.floor((u_left - u_right) / step + 0.5) * step, step)
    seen_depth = STEREO_FOCAL * STEREO_BASELINE / disparity
    seen_across = seen_depth * 0.5 * (u_left + u_right) / STEREO_FOCAL
    seen_down = seen_depth * row / STEREO_FOCAL
    return (
        centre[0] + seen_across * axes[0] + seen_down * axes[3] + seen_depth * axes[6],
        centre[1] + seen_across * axes[1] + seen_down * axes[4] + seen_depth * axes[7],
        centre[2] + seen_across * axes[2] + seen_down * axes[5] + seen_depth * axes[8],
    )


@numba.njit(cache=True)
def perturb_kernel(
    points, draws, code, level, extent, reach, centre, axes, out
):  # pragma: no cover
    """:func:`perturb_point` over rows: ``points``, ``draws`` and ``out`` are (N, 3) float64.

    ``out`` may be ``points`` itself. Unchecked (see :meth:`Noise.perturb` for the checked call).
    """
    for i in range(points.shape[0]):
        x, y, z = perturb_point(
            points[i, 0], points[i, 1], points[i, 2], draws[i, 0], draws[i, 1], draws[i, 2],
            code, level, extent, reach, centre, axes,
        )  # fmt: skip
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = z


@dataclass(frozen=True, eq=False)
class NoiseAnchor:
    """The physical quantities the noise refers to, expressed in one frame (m).

    ``extent`` (3,): the workspace box's size per axis (``"range"``, >= 0); ``reach``: the arm's
    reach (``"physical"`` and ``"stereo"`` execution, > 0); ``optical_centre`` (3,): the stereo
    head's optical centre (``"physical"`` and ``"stereo"`` observation); ``head_axes`` (3, 3): the
    head's axes, one per row (baseline, image rows, optical axis; ``"stereo"`` observation), a
    proper rotation, default :data:`HEAD_AXES`. Raises ``ValueError`` on non-finite, negative or
    wrongly shaped values, or axes that are not a proper rotation.
    """

    extent: np.ndarray
    reach: float
    optical_centre: np.ndarray
    head_axes: np.ndarray | None = None

    def __post_init__(self) -> None:
        extent = checks.vector3("extent", self.extent)
        if (extent < 0).any():
            raise ValueError(f"extent must be >= 0, got {extent}")
        centre = checks.vector3("optical_centre", self.optical_centre)
        reach = checks.number("reach (m)", self.reach, 0.0, low_open=True)
        axes = checks.rotation("head_axes", HEAD_AXES if self.head_axes is None else self.head_axes)
        object.__setattr__(self, "extent", extent)
        object.__setattr__(self, "reach", float(reach))
        object.__setattr__(self, "optical_centre", centre)
        object.__setattr__(self, "head_axes", axes)

    @classmethod
    def of_arm(
        cls,
        arm: Arm,
        optical_centre: ArrayLike = OPTICAL_CENTRE,
        head_axes: ArrayLike = HEAD_AXES,
    ) -> NoiseAnchor:
        """Return the anchor of ``arm``'s set-up in the world frame.

        Extent: ``workspace_high - workspace_low``; reach: upper arm + forearm + hand (the stretched
        arm's length, the lever arm of its joint errors); the head: ``optical_centre`` (m) and
        ``head_axes`` (rows), world frame.
        """
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be an Arm, got {type(arm).__name__}")
        g = arm.geometry
        return cls(
            arm.workspace_high - arm.workspace_low,
            g.upper_arm + g.forearm + g.hand,
            np.asarray(optical_centre, dtype=np.float64),
            np.asarray(head_axes, dtype=np.float64),
        )

    def moved(self, rotation: ArrayLike, translation: ArrayLike) -> NoiseAnchor:
        """Return this set-up expressed in the frame ``c = rotation @ p + translation``.

        The optical centre is a point and moves; the head's axes are directions and turn; the reach
        is a length and stays. The extent stays per axis: the ``"range"`` reading has no frame-free
        meaning, which is its known flaw.
        """
        rotation = checks.rotation("rotation", rotation)
        centre = rotation @ self.optical_centre + checks.vector3("translation", translation)
        if not np.isfinite(centre).all():
            raise ValueError(f"translation moves the optical centre to {centre}")
        axes = np.asarray(self.head_axes) @ rotation.T
        # A proper rotation of valid axes is valid, and the extent and the reach do not move: the
        # checks of __init__ would only repeat themselves (a moved anchor is made at every reset
        # of every camera).
        centre.flags.writeable = False
        axes.flags.writeable = False
        moved = object.__new__(NoiseAnchor)
        object.__setattr__(moved, "extent", self.extent)
        object.__setattr__(moved, "reach", self.reach)
        object.__setattr__(moved, "optical_centre", centre)
        object.__setattr__(moved, "head_axes", axes)
        return moved


@dataclass(frozen=True)
class Noise:
    """Noise at ``level`` (a fraction, e.g. 0.05 = 5%) of the reading ``mode``.

    Raises ``ValueError`` at construction if ``level`` is negative, NaN or infinite, or ``mode`` is
    unknown. Where it applies is given at each call by ``role``: ``"execution"`` (the arm) or
    ``"observation"`` (the stereo head); only the ``"physical"`` mode treats them differently.
    """

    level: float = 0.05
    mode: NoiseMode = "physical"

    def __post_init__(self) -> None:
        checks.number("Noise level", self.level, 0.0)
        checks.choice("Noise mode", self.mode, get_args(NoiseMode))

    def kernel_arguments(
        self, anchor: NoiseAnchor, *, role: NoiseRole
    ) -> tuple[int, float, np.ndarray, float, np.ndarray, np.ndarray]:
        """Return ``(code, level, extent, reach, centre, axes)``: what :func:`perturb_point` takes
        after the point and its draws, for ``role`` and points in ``anchor``'s frame (``axes``: the
        head's axes flattened row by row, (9,))."""
        if not isinstance(anchor, NoiseAnchor):
            raise ValueError(f"anchor must be a NoiseAnchor, got {type(anchor).__name__}")
        checks.choice("noise role", role, get_args(NoiseRole))
        return (
            MODE_CODES[(self.mode, role)],
            float(self.level),  # the float64 value numpy would broadcast
            anchor.extent,
            anchor.reach,
            anchor.optical_centre,
            np.asarray(anchor.head_axes).reshape(9),
        )

    def perturb(
        self,
        points: ArrayLike,
        anchor: NoiseAnchor,
        rng: np.random.Generator,
        *,
        role: NoiseRole,
    ) -> np.ndarray:
        """Return a perturbed copy of ``points`` (..., 3): float64, same shape, frame and units.

        ``anchor`` holds the set-up's quantities in the frame of ``points``; ``role`` is the noise's
        source (``"execution"``: the arm, ``"observation"``: the stereo head). Draws exactly
        ``points.size`` variates from ``rng`` (``rng.random``, see the module docstring).
        """
        try:
            points = np.asarray(points, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError("points must be a numeric array of shape (..., 3)") from error
        if points.ndim == 0 or points.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {points.shape}")
        if not np.isfinite(points).all():
            raise ValueError("points must be finite (no NaN or inf)")
        arguments = self.kernel_arguments(anchor, role=role)
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        draws = rng.random(points.shape)
        out = np.empty(points.shape, dtype=np.float64)
        perturb_kernel(points.reshape(-1, 3), draws.reshape(-1, 3), *arguments, out.reshape(-1, 3))
        return out
