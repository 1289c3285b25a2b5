"""The robot arm: a Teach-robot-like 5-DOF arm with a gripper, its kinematics and its motions.

## Description

Section 2 of the paper: each agent has "a robot arm with a gripper" (the commercial Teach-robot);
execution is "simulated using the forward and inverse kinematics of the robots", and an action is
"the movement of the gripper from start point to end point". This module is that arm: five revolute
joints and a gripper point, analytic forward and inverse kinematics, the set of points the gripper
can reach, and the motion between two gripper points (linear in joint space, hence curved in
Cartesian space). Noise is not added here (see :mod:`imitation_env.noise`).

## Geometry (defaults of :class:`ArmGeometry`)

| Num | Joint       | Axis                             | Low   | High | Link after the joint    |
|-----|-------------|----------------------------------|-------|------|-------------------------|
| 0   | base        | vertical (world z)               | -150° | 150° | base_height = 0.20 m    |
| 1   | shoulder    | horizontal, across the arm plane | -20°  | 160° | upper_arm   = 0.22 m    |
| 2   | elbow       | parallel to the shoulder         | -150° | 150° | forearm     = 0.22 m    |
| 3   | wrist_pitch | parallel to the shoulder         | -135° | 135° | hand        = 0.10 m    |
| 4   | wrist_roll  | along the hand                   | -170° | 170° | gripper point on axis   |

``base_height`` is table -> shoulder axis (the base joint turns the whole arm about the vertical
axis through the origin); ``hand`` is wrist-pitch axis -> *gripper point*, the point between the
fingers that the vision system tracks. ``min_height = 0.02`` m is the lowest gripper height the
inverse kinematics aims at (the fingers stay above the table).

## Frames, units and angle conventions

Metres and radians. *World frame* = the robot base frame (= every agent's action frame): x forward,
y left, z up, origin on the table under the base axis. The base angle ``q0`` is the azimuth of the
arm's vertical plane, measured from +x towards +y. In that plane, with ``rho`` the horizontal
distance from the base axis, the other pitch joints are elevations: ``q1`` is the upper arm's angle
above the horizontal; ``q2`` and ``q3`` are the forearm's and hand's angles relative to the
previous link (positive raises the link's end). The absolute elevations are ``e1 = q1``,
``e2 = q1 + q2``, ``e3 = q1 + q2 + q3``, and forward kinematics is

    rho = upper_arm cos e1 + forearm cos e2 + hand cos e3
    z   = base_height + upper_arm sin e1 + forearm sin e2 + hand sin e3
    x, y = rho cos q0, rho sin q0

The roll ``q4`` turns the gripper about its own axis and does not move the gripper point.

## Inverse kinematics (gripper position, 3 constraints, 5 joints)

* Redundancy rule: the hand points straight down, ``e3 = HAND_PITCH = -pi/2`` (the usual grasping
  posture of a table-top arm), so the wrist-pitch axis is ``hand`` above the gripper point; the
  roll is 0. What remains is a planar two-link problem for the wrist axis.
* The base turns towards the target (``q0 = atan2(y, x)``), so the wrist is never behind the base
  axis (its elevation ``a`` about the shoulder lies in [-pi/2, pi/2]); on the axis, ``q0 = 0``.
* Elbow-up branch: ``q2 = -acos((d^2 - upper_arm^2 - forearm^2) / (2 upper_arm forearm)) <= 0``,
  with ``d`` the shoulder -> wrist-axis distance; then
  ``q1 = a + atan2(forearm sin(-q2), upper_arm + forearm cos q2)`` and ``q3 = -pi/2 - q1 - q2``.

## Workspace (reachable set)

The points the gripper reaches under this rule with every joint inside its limits. In the shoulder-
centred polar coordinates ``(d, a)`` of the wrist axis and the base angle ``q0``:

* ``q0`` within the base limits;
* ``d`` in [0.1139, 0.4400] m: the elbow-up part of the elbow range, [-150°, 0°];
* ``a`` in an interval ``[a_low(d), a_high(d)]``: the intersection of [-pi/2, pi/2] with what the
  shoulder limits, the wrist-pitch limits (the hand must stay vertical) and ``min_height`` allow.

It is a solid of revolution (swept over 300° of base angle) whose bounding box, world frame, is

| axis | low      | high    |
|------|----------|---------|
| x    | -0.3811  | 0.4400  |
| y    | -0.4400  | 0.4400  |
| z    | 0.0200   | 0.4756  |

``Arm.workspace_low`` / ``Arm.workspace_high`` hold the box, computed from the geometry (on a fine
grid of ``d``, padded outward by 1e-6 m so that it always contains the set). The box also contains
unreachable points (behind the base limits, close to the base axis, near the top corners).

## Projection of unreachable targets

A target outside the reachable set is never an error: the arm goes to the point obtained by
clamping, in this order, (1) the base angle to the nearer base limit around the circle (in the
middle of the excluded sector, rounding decides), (2) ``d`` to its range, (3) ``a`` to
``[a_low(d), a_high(d)]`` at the clamped ``d``. This is not the Euclidean nearest reachable point,
but it is the identity on the reachable set, it is idempotent, and it is continuous except
behind the base (where the nearer limit switches) and on the base axis (where the azimuth is
undefined and taken as 0). ``reachable_point(p) = FK(IK(p))`` is the result and
``is_reachable(p)`` compares it with ``p``. A finite target of any size gives finite joints within
limits; a NaN / inf target, or one of the wrong shape, raises ``ValueError`` naming the argument.

## Motions

``joint_path(start, end, T)``: the joints move linearly from ``IK(start)`` to ``IK(end)`` in
``T >= 2`` equally spaced samples, both ends included. ``trajectory(start, end, T)`` is its forward
kinematics: the gripper path ``(T, 3)``, world frame, float64, starting and ending exactly at the
projected start and end. Because ``e3`` is a sum of linearly interpolated joints, the hand stays
vertical all along. Neither the arm nor the path is checked against the table: a motion between
two low, distant points sags below ``min_height``, and below the table (by up to about 3.5 cm with
the default geometry; the worst case found when sampling pairs of points at the lowest height).

## Sampling

``sample_reachable(rng, n)`` draws points uniformly in the volume of the reachable set: ``q0``
uniform over the base range, ``d^3`` uniform over its range and ``sin a`` uniform over the range of
all ``a_low``, ``a_high`` (so the density is proportional to the volume element ``d^2 cos a``), and
rejection of the draws outside ``[a_low(d), a_high(d)]`` (about 29% are rejected with the
defaults). It uses only ``rng``; the number of variates drawn varies with the rejections.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike

from imitation_env import checks

__all__ = [
    "ARM_RECORD",
    "DEFAULT_GEOMETRY",
    "HAND_PITCH",
    "JOINT_NAMES",
    "Arm",
    "ArmGeometry",
    "elevation_bounds",
    "elevation_bounds_into",
    "forward_into",
    "forward_point",
    "joint_path_into",
    "path_joint",
    "sample_into",
    "solve",
    "solve_into",
    "trajectory_into",
]

JOINT_NAMES = ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll")

HAND_PITCH = -math.pi / 2
"""The redundancy rule: absolute elevation of the hand (wrist-pitch axis -> gripper point), radians.

``-pi/2``: the gripper points straight down at the table, whatever the rest of the arm does.
"""

_HALF_PI = math.pi / 2
# pi/2 - _HALF_PI: the next 53 bits of pi/2 (cos(-_HALF_PI) is this float in every correctly
# rounded libm).
_HALF_PI_LOW = 6.123233995736766e-17
# The hand's elevation within this of HAND_PITCH (2^20 ulps) has its cosine and sine in closed
# form (forward_point); the rule keeps it within a few ulps.
_HAND_NEAR = 2.0**-32
_TWO_PI = 2 * math.pi
# Grid over the wrist distance used to validate a geometry and to tabulate its workspace; the
# bounds of the elevation interval are smooth in the distance, so this is far finer than needed.
_GRID_SIZE = 20001
# Outward padding of the tabulated workspace box (m) and of the sampler's elevation range (rad),
# so that the grid can only make them larger than the true set, never smaller.
_BOX_PAD = 1e-6
_ANGLE_PAD = 1e-6


ARM_RECORD = np.dtype(
    [
        (name, np.float64)
        for name in (
            "base_low", "base_high", "shoulder_low", "shoulder_high", "elbow_low", "elbow_high",
            "pitch_low", "pitch_high", "roll", "upper_arm", "forearm", "hand", "base_height",
            "min_height", "reach_min", "reach_max",
        )
    ]
)  # fmt: skip
"""The arm's constants as the kernels read them: one named record (``Arm.record``, shape (1,)).

Joint limits (rad) in the order of ``JOINT_NAMES``, the roll the rule holds (0, or the nearer
limit), link lengths and heights (m), and the range of the shoulder -> wrist-axis distance (m).
"""


# -- kernels ----------------------------------------------------------------------------------------
# Each formula of the arm exists once, here, compiled by numba (no fast-math). The public methods of
# Arm validate their arguments and call these; Body composes them into its fused execution. They do
# not check anything: ``arm`` is ``Arm.record`` (passing the (1,) array is cheaper than passing a
# record) and the points are finite floats.


@numba.njit(cache=True, inline="always")
def elevation_bounds(arm, d):
    """Kernel: ``(low, high, elbow, lift)`` (rad) for the wrist at distance ``d`` (m) of the shoulder.

    ``[low, high]`` is the interval of wrist elevations the rule allows (empty if low > high);
    ``elbow`` is the elbow-up angle that puts the wrist at that distance and ``lift`` the angle
    between the upper arm and the shoulder -> wrist line.
    """
    p = arm[0]
    a = p.upper_arm
    b = p.forearm
    cos_elbow = (d * d - (a * a + b * b)) / (2.0 * a * b)
    cos_elbow = min(max(cos_elbow, -1.0), 1.0)
    elbow = -math.acos(cos_elbow)
    lift = math.atan2(b * math.sin(-elbow), a + b * cos_elbow)
    ratio = (p.min_height + p.hand - p.base_height) / d
    floor = math.asin(min(max(ratio, -1.0), 1.0))
    low = max(-_HALF_PI, p.shoulder_low - lift, HAND_PITCH - p.pitch_high - lift - elbow, floor)
    high = min(_HALF_PI, p.shoulder_high - lift, HAND_PITCH - p.pitch_low - lift - elbow)
    return low, high, elbow, lift


@numba.njit(cache=True)
def elevation_bounds_into(arm, distances, low, high):
    """Kernel: :func:`elevation_bounds` of every distance of ``distances`` (n,) into ``low``, ``high``."""
    for i in range(distances.shape[0]):
        low[i], high[i], _, _ = elevation_bounds(arm, distances[i])


@numba.njit(cache=True, inline="always")
def solve(arm, x, y, z):
    """Kernel: the inverse kinematics with projection of the point (x, y, z) (m): the 5 joints (rad).

    A tuple, not an array, so that the fused :func:`trajectory_into` needs no buffer.
    """
    p = arm[0]
    base = math.atan2(y, x)
    if base < p.base_low or base > p.base_high:
        # Turn to the nearer base limit, measuring angles around the circle.
        past_high = (base - p.base_high) % _TWO_PI
        before_low = (p.base_low - base) % _TWO_PI
        base = p.base_high if past_high <= before_low else p.base_low
    # Wrist-pitch axis in the arm's vertical plane, relative to the shoulder axis: the rule puts it
    # `hand` straight above the gripper point.
    radius = math.hypot(x, y)
    rise = z + p.hand - p.base_height
    distance = min(max(math.hypot(radius, rise), p.reach_min), p.reach_max)
    low, high, elbow, lift = elevation_bounds(arm, distance)
    elevation = min(max(math.atan2(rise, radius), low), high)
    shoulder = elevation + lift
    wrist_pitch = HAND_PITCH - shoulder - elbow
    # The clamps above already keep every joint inside its limits; these only absorb rounding.
    return (
        min(max(base, p.base_low), p.base_high),
        min(max(shoulder, p.shoulder_low), p.shoulder_high),
        min(max(elbow, p.elbow_low), p.elbow_high),
        min(max(wrist_pitch, p.pitch_low), p.pitch_high),
        p.roll,
    )


@numba.njit(cache=True)
def solve_into(arm, x, y, z, out):
    """Kernel: :func:`solve` of the point (x, y, z) (m) into ``out`` (5,) (rad)."""
    out[0], out[1], out[2], out[3], out[4] = solve(arm, x, y, z)


# Not inlined: LLVM would compute an inlined libm call on both sides of forward_point's branch.
@numba.njit(cache=True)
def _cos_sin(angle):
    return math.cos(angle), math.sin(angle)


@numba.njit(cache=True, inline="always")
def forward_point(arm, base, shoulder, elbow, pitch):
    """Kernel: the forward kinematics of one posture (rad; the roll moves no point): (x, y, z), m."""
    p = arm[0]
    e1 = shoulder
    e2 = e1 + elbow
    e3 = e2 + pitch
    # The rule holds e3 at HAND_PITCH up to the rounding of the sum (a few ulps), where
    # cos(e3) = sin(e3 + pi/2) rounds to e3 + pi/2 (exact in two terms: e3 + _HALF_PI has no
    # rounding error, Sterbenz) and sin(e3) to -1: the correctly rounded values, which are libm's
    # (tests/test_robot.py compares them over the whole interval), without a call to sincos.
    near = e3 + _HALF_PI
    if -_HAND_NEAR <= near <= _HAND_NEAR:
        cos3 = near + _HALF_PI_LOW
        sin3 = -1.0
    else:
        cos3, sin3 = _cos_sin(e3)
    radius = p.upper_arm * math.cos(e1) + p.forearm * math.cos(e2) + p.hand * cos3
    height = p.upper_arm * math.sin(e1) + p.forearm * math.sin(e2) + p.hand * sin3
    return radius * math.cos(base), radius * math.sin(base), p.base_height + height


@numba.njit(cache=True, inline="always")
def path_joint(start, end, t, n, low, high):
    """Kernel: joint angle ``t`` of ``n`` (rad) on the straight joint-space path start -> end,
    inside ``[low, high]``; the ends exactly ``start`` (t = 0) and ``end`` (t = n - 1)."""
    if t == n - 1:
        return end
    if t == 0:
        return start
    s = t / (n - 1)
    # A convex combination of two in-limit angles can round one ulp past a limit.
    return min(max((1.0 - s) * start + s * end, low), high)


@numba.njit(cache=True)
def forward_into(arm, joints, out):
    """Kernel: the forward kinematics of joints (N, 5) (rad) into gripper points ``out`` (N, 3) (m)."""
    for i in range(joints.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = forward_point(
            arm, joints[i, 0], joints[i, 1], joints[i, 2], joints[i, 3]
        )


@numba.njit(cache=True)
def joint_path_into(arm, x0, y0, z0, x1, y1, z1, out):
    """Kernel: the joint-space path (T, 5) from IK(x0, y0, z0) to IK(x1, y1, z1) into ``out``."""
    p = arm[0]
    n = out.shape[0]
    start = solve(arm, x0, y0, z0)
    end = solve(arm, x1, y1, z1)
    low = (p.base_low, p.shoulder_low, p.elbow_low, p.pitch_low, p.roll)
    high = (p.base_high, p.shoulder_high, p.elbow_high, p.pitch_high, p.roll)
    for t in range(n):
        for j in range(5):
            out[t, j] = path_joint(start[j], end[j], t, n, low[j], high[j])


@numba.njit(cache=True)
def sample_into(arm, sin_low, sin_high, draws, out, found):
    """Kernel: the sampler's points from uniform ``draws`` (n, 3) into ``out[found:]``; new count.

    Each row becomes a wrist distance (``d^3`` uniform over its range), the sine of an elevation
    (uniform over ``[sin_low, sin_high]``) and a base angle (uniform over its limits), so that the
    density is proportional to the volume element; rows outside the elevation bounds are rejected.
    """
    p = arm[0]
    d3_low = p.reach_min**3
    d3_high = p.reach_max**3
    for i in range(draws.shape[0]):
        if found == out.shape[0]:
            break
        distance = np.cbrt(d3_low + draws[i, 0] * (d3_high - d3_low))
        elevation = math.asin(sin_low + draws[i, 1] * (sin_high - sin_low))
        base = p.base_low + draws[i, 2] * (p.base_high - p.base_low)
        low, high, _, _ = elevation_bounds(arm, distance)
        if low <= elevation <= high:
            radius = distance * math.cos(elevation)
            out[found, 0] = radius * math.cos(base)
            out[found, 1] = radius * math.sin(base)
            out[found, 2] = distance * math.sin(elevation) + p.base_height - p.hand
            found += 1
    return found


@numba.njit(cache=True)
def trajectory_into(arm, x0, y0, z0, x1, y1, z1, out):
    """Kernel: the gripper path (T, 3) (m) of :func:`joint_path_into` into ``out``.

    :func:`joint_path_into` then :func:`forward_into`, point by point: no joints array.
    """
    p = arm[0]
    n = out.shape[0]
    b0, s0, e0, w0, _ = solve(arm, x0, y0, z0)
    b1, s1, e1, w1, _ = solve(arm, x1, y1, z1)
    for t in range(n):
        out[t, 0], out[t, 1], out[t, 2] = forward_point(
            arm,
            path_joint(b0, b1, t, n, p.base_low, p.base_high),
            path_joint(s0, s1, t, n, p.shoulder_low, p.shoulder_high),
            path_joint(e0, e1, t, n, p.elbow_low, p.elbow_high),
            path_joint(w0, w1, t, n, p.pitch_low, p.pitch_high),
        )


def _deg(value: float) -> float:
    return math.radians(value)


@dataclass(frozen=True)
class ArmGeometry:
    """Teach-robot-like 5-DOF arm: link lengths (m), joint limits (rad), lowest gripper height (m).

    Joint order: ``JOINT_NAMES`` = base, shoulder, elbow, wrist_pitch, wrist_roll. The angle
    conventions are those of the module docstring. Raises ``ValueError`` if the geometry is not
    usable by the inverse kinematics (see :meth:`__post_init__`).
    """

    base_height: float = 0.20
    upper_arm: float = 0.22
    forearm: float = 0.22
    hand: float = 0.10
    joint_low: tuple[float, ...] = (_deg(-150), _deg(-20), _deg(-150), _deg(-135), _deg(-170))
    joint_high: tuple[float, ...] = (_deg(150), _deg(160), _deg(150), _deg(135), _deg(170))
    min_height: float = 0.02

    def __post_init__(self) -> None:
        """Validate: positive lengths, 5 ordered limits, a non-empty workspace at every reach."""
        for name in ("base_height", "upper_arm", "forearm", "hand"):
            value = getattr(self, name)
            checks.number(f"ArmGeometry.{name} (m)", value, 0.0, low_open=True)
        checks.number("ArmGeometry.min_height (m)", self.min_height)
        for name in ("joint_low", "joint_high"):
            limits = getattr(self, name)
            if not (isinstance(limits, tuple | list) and len(limits) == 5):
                raise ValueError(
                    f"ArmGeometry.{name} must hold 5 finite angles (rad), got {limits!r}"
                )
            for i, value in enumerate(limits):
                checks.number(f"ArmGeometry.{name}[{i}] (rad)", value)
            # A tuple whatever sequence was given: the geometry stays immutable and hashable.
            object.__setattr__(self, name, tuple(limits))
        for name, lo, hi in zip(JOINT_NAMES, self.joint_low, self.joint_high, strict=True):
            if not lo < hi:
                raise ValueError(
                    f"ArmGeometry: {name} limits must satisfy low < high, got {lo}, {hi}"
                )
        if self.joint_high[0] - self.joint_low[0] > _TWO_PI:
            raise ValueError("ArmGeometry: the base range must not exceed one turn (2 pi)")
        elbow_lo, elbow_hi = _elbow_up_range(self)
        if not elbow_lo < elbow_hi:
            raise ValueError("ArmGeometry: the elbow limits leave no elbow-up angle (in [-pi, 0])")
        if _reach(self, elbow_lo) <= 0:
            raise ValueError("ArmGeometry: the elbow can fold the wrist onto the shoulder axis")
        _, distances, low, high = _elevation_grid(self)
        if np.any(low > high):
            bad = distances[np.argmax(low > high)]
            raise ValueError(
                f"ArmGeometry: no elevation satisfies the joint limits and min_height at wrist "
                f"distance {bad:.4f} m from the shoulder; widen the shoulder / wrist-pitch limits"
            )


def _elbow_up_range(g: ArmGeometry) -> tuple[float, float]:
    """Elbow angles the IK may use: the elbow-up half [-pi, 0] intersected with the limits (rad)."""
    return max(g.joint_low[2], -math.pi), min(g.joint_high[2], 0.0)


def _reach(g: ArmGeometry, elbow: float) -> float:
    """Shoulder-axis to wrist-pitch-axis distance (m) for an elbow angle (rad), law of cosines."""
    a, b = g.upper_arm, g.forearm
    return math.sqrt(max(a * a + b * b + 2 * a * b * math.cos(elbow), 0.0))


def _record(g: ArmGeometry) -> np.ndarray:
    """The kernels' record (:data:`ARM_RECORD`, shape (1,), read-only) of a geometry."""
    elbow_lo, elbow_hi = _elbow_up_range(g)
    lo, hi = g.joint_low, g.joint_high
    record = np.zeros(1, dtype=ARM_RECORD)
    values = {
        "base_low": lo[0], "base_high": hi[0], "shoulder_low": lo[1], "shoulder_high": hi[1],
        "elbow_low": lo[2], "elbow_high": hi[2], "pitch_low": lo[3], "pitch_high": hi[3],
        "roll": min(max(0.0, lo[4]), hi[4]),  # roll: 0, or the nearer limit
        "upper_arm": g.upper_arm, "forearm": g.forearm, "hand": g.hand,
        "base_height": g.base_height, "min_height": g.min_height,
        "reach_min": _reach(g, elbow_lo), "reach_max": _reach(g, elbow_hi),
    }  # fmt: skip
    for name, value in values.items():
        record[name] = value
    record.flags.writeable = False
    return record


def _elevation_bounds(record: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval of wrist elevations (rad) the rule allows at wrist distances ``d`` (m): (low, high)."""
    d = np.ascontiguousarray(d, dtype=np.float64)
    low, high = np.empty_like(d), np.empty_like(d)
    elevation_bounds_into(record, d, low, high)
    return low, high


def _as_point(value: ArrayLike, name: str) -> tuple[float, float, float]:
    """Validate a (3,) finite point; return it as three Python floats."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a (3,) array of numbers (m), got {value!r}") from error
    if array.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) (x, y, z in m), got shape {array.shape}")
    x, y, z = array.tolist()
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {array}")
    return x, y, z


def _as_joints(value: ArrayLike, name: str) -> np.ndarray:
    """Validate a (..., 5) finite array of joint angles; return it as float64."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be an array of joint angles (rad), got {value!r}") from error
    if array.ndim == 0 or array.shape[-1] != 5:
        raise ValueError(
            f"{name} must have shape (..., 5) (joint angles in rad), got {array.shape}"
        )
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return array


def _as_num_samples(value: int) -> int:
    # at least 2: both ends of a motion are samples
    return checks.integer("num_samples", value, 2)


class _Extent(NamedTuple):
    # What a geometry implies for its arm: the kernels' record, the workspace box (world frame,
    # m, read-only) and the sampler's proposal range of sin(elevation).
    record: np.ndarray
    workspace_low: np.ndarray
    workspace_high: np.ndarray
    sin_lo: float
    sin_hi: float


def _elevation_grid(g: ArmGeometry) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kernels' record of ``g``, a grid of wrist distances (m) over its reach and the elevation
    bounds (rad) the rule allows there: ``(record, distances, low, high)``."""
    record = _record(g)
    reach = (float(record["reach_min"][0]), float(record["reach_max"][0]))
    distances = np.linspace(*reach, _GRID_SIZE)
    low, high = _elevation_bounds(record, distances)
    return record, distances, low, high


@functools.lru_cache(maxsize=16)
def _extent(g: ArmGeometry) -> _Extent:
    """The :class:`_Extent` of ``g``, computed once per geometry (every environment makes an arm)."""
    record, distances, low, high = _elevation_grid(g)
    # Horizontal radius and height ranges of the gripper over the (distance, elevation) region:
    # the radius d cos(e) is largest at the allowed elevation nearest 0 and smallest at an end,
    # the height d sin(e) is monotone in e.
    rho_max = float(np.max(distances * np.cos(np.clip(0.0, low, high))))
    rho_min = float(np.min(distances * np.minimum(np.cos(low), np.cos(high))))
    z_min = float(np.min(distances * np.sin(low))) + g.base_height - g.hand
    z_max = float(np.max(distances * np.sin(high))) + g.base_height - g.hand
    # x = rho cos(theta), y = rho sin(theta): extremes at the base limits or at the axes.
    lo0, hi0 = g.joint_low[0], g.joint_high[0]
    thetas = [lo0, hi0] + [k * _HALF_PI for k in range(-4, 5) if lo0 <= k * _HALF_PI <= hi0]
    xs = [r * math.cos(t) for r in (rho_min, rho_max) for t in thetas]
    ys = [r * math.sin(t) for r in (rho_min, rho_max) for t in thetas]
    workspace_low = np.array([min(xs), min(ys), z_min]) - _BOX_PAD
    workspace_high = np.array([max(xs), max(ys), z_max]) + _BOX_PAD
    workspace_low.flags.writeable = False
    workspace_high.flags.writeable = False
    # Proposal range of the uniform sampler (sine of the elevation), padded outward.
    sin_lo = math.sin(max(float(low.min()) - _ANGLE_PAD, -_HALF_PI))
    sin_hi = math.sin(min(float(high.max()) + _ANGLE_PAD, _HALF_PI))
    return _Extent(record, workspace_low, workspace_high, sin_lo, sin_hi)


DEFAULT_GEOMETRY = ArmGeometry()


class Arm:
    """The robot arm: kinematics, reachable set and joint-space motions (world frame, m, rad)."""

    def __init__(self, geometry: ArmGeometry = DEFAULT_GEOMETRY) -> None:
        if not isinstance(geometry, ArmGeometry):
            raise ValueError(f"geometry must be an ArmGeometry, got {type(geometry).__name__}")
        self.geometry = geometry
        g = geometry
        extent = _extent(g)
        self.record = extent.record
        """The kernels' constants (:data:`ARM_RECORD`, shape (1,), read-only)."""
        self._links = np.array([g.upper_arm, g.forearm, g.hand])
        self._d_min = float(self.record["reach_min"][0])
        self._d_max = float(self.record["reach_max"][0])
        self.workspace_low = extent.workspace_low
        self.workspace_high = extent.workspace_high
        self._sin_lo = extent.sin_lo
        self._sin_hi = extent.sin_hi

    def __repr__(self) -> str:
        return f"Arm({self.geometry!r})"

    # --- kinematics -------------------------------------------------------------------------

    def forward_kinematics(self, joints: ArrayLike) -> np.ndarray:
        """Return the gripper point(s) (..., 3), world frame, m, for joint angles (..., 5), rad.

        Joint limits are not checked: any finite angles have a gripper point.
        """
        q = _as_joints(joints, "joints")
        flat = np.ascontiguousarray(q.reshape(-1, 5))
        out = np.empty((flat.shape[0], 3))
        forward_into(self.record, flat, out)
        return out.reshape((*q.shape[:-1], 3))

    def link_points(self, joints: ArrayLike) -> np.ndarray:
        """Return the arm's skeleton (5, 3), world frame, m, for joints (5,): points to draw.

        Rows: base on the table, shoulder axis, elbow axis, wrist-pitch axis, gripper point.
        """
        q = _as_joints(joints, "joints")
        if q.shape != (5,):
            raise ValueError(f"joints must have shape (5,), got {q.shape}")
        elevations = np.cumsum(q[1:4])
        radius = np.concatenate([[0.0, 0.0], np.cumsum(self._links * np.cos(elevations))])
        height = np.concatenate([[0.0, 0.0], np.cumsum(self._links * np.sin(elevations))])
        height[1:] += self.geometry.base_height
        return np.stack([radius * math.cos(q[0]), radius * math.sin(q[0]), height], axis=-1)

    def inverse_kinematics(self, point: ArrayLike) -> np.ndarray:
        """Return joint angles (5,), rad, within the limits, that put the gripper at ``point``.

        ``point`` is (3,), world frame, m. An unreachable point is first projected onto the
        reachable set (module docstring, "Projection"), so the result always exists.
        """
        out = np.empty(5)
        solve_into(self.record, *_as_point(point, "point"), out)
        return out

    def reachable_point(self, point: ArrayLike) -> np.ndarray:
        """Return FK(IK(point)) (3,), world frame, m: where the gripper goes when sent there."""
        out = np.empty((1, 3))
        forward_into(self.record, self.inverse_kinematics(point)[None], out)
        return out[0]

    def is_reachable(self, point: ArrayLike, tol: float = 1e-9) -> bool:
        """Return whether the gripper reaches ``point`` (3,), world frame, to within ``tol`` (m)."""
        target = np.array(_as_point(point, "point"))
        tol = checks.number("tol (m)", tol, 0.0)
        return bool(np.linalg.norm(self.reachable_point(target) - target) <= tol)

    # --- motions ------------------------------------------------------------------------------

    def joint_path(self, start: ArrayLike, end: ArrayLike, num_samples: int) -> np.ndarray:
        """Return the joint-space movement (T, 5), rad, from IK(start) to IK(end), both included.

        ``start`` and ``end`` are gripper points (3,), world frame, m; T = ``num_samples`` >= 2
        samples equally spaced in time, each joint moving linearly.
        """
        out = np.empty((_as_num_samples(num_samples), 5))
        joint_path_into(self.record, *_as_point(start, "start"), *_as_point(end, "end"), out)
        return out

    def trajectory(self, start: ArrayLike, end: ArrayLike, num_samples: int) -> np.ndarray:
        """Return the noise-free gripper path (T, 3), world frame, m, float64: FK of ``joint_path``.

        Curved in Cartesian space (the joints, not the gripper, move linearly). Same arguments as
        :meth:`joint_path`.
        """
        out = np.empty((_as_num_samples(num_samples), 3))
        trajectory_into(self.record, *_as_point(start, "start"), *_as_point(end, "end"), out)
        return out

    # --- sampling ----------------------------------------------------------------------------

    def sample_reachable(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """Return ``size`` reachable gripper points (size, 3), world frame, m, uniform in volume.

        Uses only ``rng``. See the module docstring ("Sampling") for the method.
        """
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        size = checks.integer("size", size, 0)
        out = np.empty((size, 3))
        found = 0
        while found < size:
            found = sample_into(
                self.record, self._sin_lo, self._sin_hi, rng.random((max(2 * (size - found), 16), 3)),
                out, found,
            )  # fmt: skip
        return out
