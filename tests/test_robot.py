"""Tests of imitation_env.robot: kinematics, workspace, projection, motions, sampling."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from imitation_env.robot import (
    ARM_RECORD,
    HAND_PITCH,
    Arm,
    ArmGeometry,
    elevation_bounds_into,
    forward_point,
)

ARM = Arm()
G = ARM.geometry
LOW = np.array(G.joint_low)
HIGH = np.array(G.joint_high)
EXTENT = ARM.workspace_high - ARM.workspace_low

finite = st.floats(allow_nan=False, allow_infinity=False)
near = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False)


@st.composite
def rule_joints(draw: st.DrawFn) -> np.ndarray:
    """Joints that satisfy the documented IK rule and limits: they map onto the whole reachable set.

    Every reachable point has exactly one such configuration (hand vertical, roll 0, elbow up, wrist
    in front of the base axis, gripper not below min_height), so drawing the joints uniformly and
    at their limits covers the workspace, its boundary included.
    """
    base = draw(st.floats(G.joint_low[0], G.joint_high[0]))
    shoulder = draw(st.floats(G.joint_low[1], G.joint_high[1]))
    # The elbows whose rule pitch is within its limits, drawn from directly: filtering them out
    # of the whole range rejects so many draws that Hypothesis's health check can fail.
    low = max(G.joint_low[2], -math.pi, HAND_PITCH - shoulder - G.joint_high[3])
    high = min(G.joint_high[2], 0.0, HAND_PITCH - shoulder - G.joint_low[3])
    assume(low <= high)
    elbow = draw(st.floats(low, high))
    wrist_pitch = HAND_PITCH - shoulder - elbow
    assume(G.joint_low[3] <= wrist_pitch <= G.joint_high[3])  # rounding at the interval's ends
    wrist_radius = G.upper_arm * math.cos(shoulder) + G.forearm * math.cos(shoulder + elbow)
    assume(wrist_radius >= 0.0)
    q = np.array([base, shoulder, elbow, wrist_pitch, 0.0])
    assume(ARM.forward_kinematics(q)[2] >= G.min_height)
    return q


reachable_points = rule_joints().map(ARM.forward_kinematics)
# rule_joints can reject a third of its draws, most of them below min_height: Hypothesis favours
# the ranges' ends, where the arm points down. That filtering is the strategy's own, so the
# tests that draw from it allow it rather than fail a health check at random.
FILTERED = [HealthCheck.filter_too_much]
any_points = st.tuples(finite, finite, finite).map(np.array)
points_near = st.tuples(near, near, near).map(np.array)


# --- inverse and forward kinematics ---------------------------------------------------------------


@settings(max_examples=400, deadline=None, suppress_health_check=FILTERED)
@given(reachable_points)
def test_ik_then_fk_returns_every_reachable_point(point: np.ndarray) -> None:
    q = ARM.inverse_kinematics(point)
    assert np.linalg.norm(ARM.forward_kinematics(q) - point) <= 1e-9
    assert ARM.is_reachable(point)
    np.testing.assert_allclose(ARM.reachable_point(point), point, rtol=0, atol=1e-9)


@settings(max_examples=200, deadline=None, suppress_health_check=FILTERED)
@given(rule_joints())
def test_ik_recovers_the_rule_configuration(q: np.ndarray) -> None:
    solved = ARM.inverse_kinematics(ARM.forward_kinematics(q))
    radius = G.upper_arm * math.cos(q[1]) + G.forearm * math.cos(q[1] + q[2])
    assume(radius > 1e-6 and q[2] < -1e-3)  # azimuth defined, elbow away from the straight arm
    np.testing.assert_allclose(solved, q, rtol=0, atol=1e-6)


@settings(max_examples=400, deadline=None)
@given(st.one_of(any_points, points_near))
def test_joint_limits_hold_for_any_target(point: np.ndarray) -> None:
    q = ARM.inverse_kinematics(point)
    assert q.shape == (5,)
    assert q.dtype == np.float64
    assert np.isfinite(q).all()
    assert (q >= LOW).all()
    assert (q <= HIGH).all()
    assert q[1] + q[2] + q[3] == pytest.approx(HAND_PITCH, abs=1e-12)
    assert ARM.forward_kinematics(q)[2] >= G.min_height - 1e-12


@settings(max_examples=400, deadline=None)
@given(st.one_of(any_points, points_near))
def test_projection_is_idempotent_and_lands_in_the_workspace(point: np.ndarray) -> None:
    projected = ARM.reachable_point(point)
    assert np.isfinite(projected).all()
    np.testing.assert_allclose(ARM.reachable_point(projected), projected, rtol=0, atol=1e-9)
    assert ARM.is_reachable(projected)
    assert (projected >= ARM.workspace_low).all()
    assert (projected <= ARM.workspace_high).all()


def test_projection_examples() -> None:
    # Straight ahead and far away: the stretched arm at the shoulder's height minus the hand.
    np.testing.assert_allclose(ARM.reachable_point([10.0, 0.0, 0.1]), [0.44, 0.0, 0.1], atol=1e-12)
    # Below the table: lifted to min_height.
    assert ARM.reachable_point([0.3, 0.0, -1.0])[2] == pytest.approx(G.min_height, abs=1e-12)
    # Straight behind (180 deg, midway between the base limits): turned to one of them.
    behind = ARM.reachable_point([-0.3, 0.0, 0.2])
    assert abs(math.atan2(behind[1], behind[0])) == pytest.approx(G.joint_high[0], abs=1e-12)
    # Just past the upper base limit: turned to the upper limit.
    angle = G.joint_high[0] + 0.1
    past = ARM.reachable_point([0.3 * math.cos(angle), 0.3 * math.sin(angle), 0.2])
    assert math.atan2(past[1], past[0]) == pytest.approx(G.joint_high[0], abs=1e-12)
    # Just past the lower base limit: turned to the lower limit.
    angle = G.joint_low[0] - 0.1
    past = ARM.reachable_point([0.3 * math.cos(angle), 0.3 * math.sin(angle), 0.2])
    assert math.atan2(past[1], past[0]) == pytest.approx(G.joint_low[0], abs=1e-12)
    assert not ARM.is_reachable([0.0, 0.0, 2.0])
    assert not ARM.is_reachable([-0.3, 0.0, 0.2])


def test_forward_kinematics_is_vectorised_over_leading_axes() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(LOW, HIGH, size=(4, 6, 5))
    points = ARM.forward_kinematics(q)
    assert points.shape == (4, 6, 3)
    assert points.dtype == np.float64
    for index in np.ndindex(4, 6):
        np.testing.assert_allclose(points[index], ARM.forward_kinematics(q[index]), atol=1e-15)


@numba.njit
def _hand_mismatches(hand_only, elevations):
    # forward_point of a posture whose only link is a unit hand at the given elevations, against
    # libm's cosine and sine: (x, z) is (cos e3, sin e3) exactly (every other term is an exact 0).
    bad = 0
    for e3 in elevations:
        x, y, z = forward_point(hand_only, 0.0, 0.0, 0.0, e3)
        if x != math.cos(e3) or y != 0.0 or z != math.sin(e3):
            bad += 1
    return bad


def test_the_vertical_hand_gives_libms_cosine_and_sine() -> None:
    # The rule holds the hand's elevation within a few ulps of HAND_PITCH, where forward_point
    # has the cosine and sine in closed form: every float of the 2^20 ulps either side of it
    # (past the closed form's interval too), and angles far from it, must give libm's values.
    hand_only = np.zeros(1, dtype=ARM_RECORD)
    hand_only[0]["hand"] = 1.0
    ulps = np.arange(-(2**20) - 64, 2**20 + 65, dtype=np.float64)
    near_vertical = HAND_PITCH + ulps * 2.0**-52
    assert np.all(np.diff(near_vertical) > 0)  # 2^21 + 129 distinct floats, in order
    rng = np.random.default_rng(0)
    # every scale of offset, so that a closed form used too far from HAND_PITCH is caught
    scales = np.repeat(2.0 ** -np.arange(0.0, 53.0, 0.25), 64)
    offsets = scales * rng.uniform(-2.0, 2.0, scales.size)
    far = np.concatenate([HAND_PITCH + offsets, rng.uniform(-3.5, 3.5, 10_000)])
    assert _hand_mismatches(hand_only, near_vertical) == 0
    assert _hand_mismatches(hand_only, far) == 0


def test_roll_does_not_move_the_gripper_point() -> None:
    q = np.array([0.3, 0.8, -1.2, -0.5, 0.0])
    rolled = q.copy()
    rolled[4] = 1.4
    np.testing.assert_array_equal(ARM.forward_kinematics(q), ARM.forward_kinematics(rolled))


def test_link_points_draw_the_links() -> None:
    q = np.array([0.5, 0.9, -1.3, -0.4, 0.2])
    points = ARM.link_points(q)
    assert points.shape == (5, 3)
    np.testing.assert_array_equal(points[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(points[1], [0.0, 0.0, G.base_height])
    np.testing.assert_allclose(points[-1], ARM.forward_kinematics(q), atol=1e-15)
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    np.testing.assert_allclose(lengths, [G.base_height, G.upper_arm, G.forearm, G.hand])


# --- workspace and sampling -----------------------------------------------------------------------


def test_workspace_box_matches_the_documented_numbers() -> None:
    np.testing.assert_allclose(ARM.workspace_low, [-0.3811, -0.4400, 0.0200], atol=5e-5)
    np.testing.assert_allclose(ARM.workspace_high, [0.4400, 0.4400, 0.4756], atol=5e-5)
    assert ARM.workspace_low.shape == (3,)
    assert ARM.workspace_low.dtype == np.float64
    assert not ARM.workspace_low.flags.writeable


@settings(max_examples=200, deadline=None, suppress_health_check=FILTERED)
@given(reachable_points)
def test_workspace_box_contains_the_reachable_set(point: np.ndarray) -> None:
    assert (point >= ARM.workspace_low).all()
    assert (point <= ARM.workspace_high).all()


def test_sample_reachable_covers_the_workspace_uniformly() -> None:
    points = ARM.sample_reachable(np.random.default_rng(0), 50_000)
    assert points.shape == (50_000, 3)
    assert points.dtype == np.float64
    assert (points >= ARM.workspace_low).all()
    assert (points <= ARM.workspace_high).all()
    # Fills the box: every face is approached to within 2 cm.
    assert (points.min(axis=0) - ARM.workspace_low < 0.02).all()
    assert (ARM.workspace_high - points.max(axis=0) < 0.02).all()
    # Uniform in volume: for a solid of revolution the azimuth is uniform over the base range.
    azimuth = np.arctan2(points[:, 1], points[:, 0])
    counts, _ = np.histogram(azimuth, bins=10, range=(G.joint_low[0], G.joint_high[0]))
    assert counts.min() > 0.9 * counts.mean()
    assert counts.max() < 1.1 * counts.mean()


def test_workspace_boundary_agrees_with_the_inverse_kinematics() -> None:
    # The elevation bounds the sampler and the workspace box use are the IK's own kernel: points on
    # the boundary are reached exactly, points just outside are not.
    d_min = np.linalg.norm(
        ARM.link_points([0.0, 0.0, max(G.joint_low[2], -np.pi), 0.0, 0.0])[3]
        - [0, 0, G.base_height]
    )
    d = np.linspace(d_min, G.upper_arm + G.forearm, 101)
    low, high = np.empty_like(d), np.empty_like(d)
    elevation_bounds_into(ARM.record, d, low, high)
    for base in (G.joint_low[0], 0.0, G.joint_high[0]):
        for elevation, outward in ((low, -1e-4), (high, 1e-4)):
            for di, ei in zip(d, elevation, strict=True):
                radius = di * math.cos(ei)
                rise = di * math.sin(ei) + G.base_height - G.hand
                point = np.array([radius * math.cos(base), radius * math.sin(base), rise])
                assert ARM.is_reachable(point)
                if abs(ei) < math.pi / 2 - 1e-3:
                    e_out = ei + outward
                    radius = di * math.cos(e_out)
                    rise = di * math.sin(e_out) + G.base_height - G.hand
                    outside = [radius * math.cos(base), radius * math.sin(base), rise]
                    assert not ARM.is_reachable(outside, tol=1e-7)


def test_sampled_points_are_reachable() -> None:
    for point in ARM.sample_reachable(np.random.default_rng(1), 500):
        assert np.linalg.norm(ARM.reachable_point(point) - point) <= 1e-9


def test_sample_reachable_is_deterministic_and_uses_only_rng() -> None:
    a = ARM.sample_reachable(np.random.default_rng(42), 100)
    b = ARM.sample_reachable(np.random.default_rng(42), 100)
    np.testing.assert_array_equal(a, b)
    assert ARM.sample_reachable(np.random.default_rng(42), 0).shape == (0, 3)


# --- motions --------------------------------------------------------------------------------------


@settings(max_examples=150, deadline=None, suppress_health_check=FILTERED)
@given(
    st.one_of(reachable_points, points_near),
    st.one_of(reachable_points, points_near),
    st.integers(2, 120),
)
def test_trajectory_runs_between_the_projected_ends(
    start: np.ndarray, end: np.ndarray, num_samples: int
) -> None:
    path = ARM.trajectory(start, end, num_samples)
    assert path.shape == (num_samples, 3)
    assert path.dtype == np.float64
    np.testing.assert_allclose(path[0], ARM.reachable_point(start), rtol=0, atol=1e-12)
    np.testing.assert_allclose(path[-1], ARM.reachable_point(end), rtol=0, atol=1e-12)
    joints = ARM.joint_path(start, end, num_samples)
    assert joints.shape == (num_samples, 5)
    np.testing.assert_array_equal(joints[0], ARM.inverse_kinematics(start))
    np.testing.assert_array_equal(joints[-1], ARM.inverse_kinematics(end))
    assert (joints >= LOW).all()
    assert (joints <= HIGH).all()
    # The trajectory kernel fuses the two (no joints array): bit for bit their composition.
    np.testing.assert_array_equal(path, ARM.forward_kinematics(joints))
    # The hand stays vertical along the whole motion.
    np.testing.assert_allclose(joints[:, 1:4].sum(axis=1), HAND_PITCH, rtol=0, atol=1e-12)


def test_joint_path_is_linear_in_joint_space_and_curved_in_space() -> None:
    start, end = np.array([0.35, -0.15, 0.1]), np.array([0.1, 0.3, 0.35])
    joints = ARM.joint_path(start, end, 11)
    steps = np.diff(joints, axis=0)
    np.testing.assert_allclose(steps, np.broadcast_to(steps[0], steps.shape), rtol=0, atol=1e-12)
    path = ARM.trajectory(start, end, 11)
    chord = path[-1] - path[0]
    offsets = path - path[0]
    off_line = offsets - np.outer(offsets @ chord / (chord @ chord), chord)
    assert np.linalg.norm(off_line, axis=1).max() > 0.01


def test_trajectory_of_a_point_to_itself_stands_still() -> None:
    point = ARM.sample_reachable(np.random.default_rng(5), 1)[0]
    np.testing.assert_allclose(ARM.trajectory(point, point, 7), np.tile(point, (7, 1)), atol=1e-12)


# --- validation -----------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_points_raise_value_error_naming_the_argument(bad: float) -> None:
    point = [0.3, bad, 0.2]
    good = [0.3, 0.0, 0.2]
    with pytest.raises(ValueError, match="point"):
        ARM.inverse_kinematics(point)
    with pytest.raises(ValueError, match="point"):
        ARM.reachable_point(point)
    with pytest.raises(ValueError, match="point"):
        ARM.is_reachable(point)
    with pytest.raises(ValueError, match="start"):
        ARM.trajectory(point, good, 10)
    with pytest.raises(ValueError, match="end"):
        ARM.trajectory(good, point, 10)
    with pytest.raises(ValueError, match="end"):
        ARM.joint_path(good, point, 10)
    with pytest.raises(ValueError, match="joints"):
        ARM.forward_kinematics([0.0, bad, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("bad", [[0.1, 0.2], [[0.1, 0.2, 0.3]], [0.1, 0.2, 0.3, 0.4], 0.3, "abc"])
def test_wrong_shape_points_raise_value_error(bad: object) -> None:
    with pytest.raises(ValueError, match="point"):
        ARM.inverse_kinematics(bad)
    with pytest.raises(ValueError, match="start"):
        ARM.trajectory(bad, [0.3, 0.0, 0.2], 10)


@pytest.mark.parametrize(
    ("num_samples", "error", "message"),
    [
        *((n, ValueError, "num_samples must be >= 2") for n in (1, 0, -3)),
        *((n, TypeError, "num_samples must be an integer") for n in (2.5, True, "50")),
    ],
)
def test_num_samples_below_two_or_not_an_integer_raise(
    num_samples: object, error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        ARM.trajectory([0.3, 0.0, 0.2], [0.2, 0.1, 0.3], num_samples)
    with pytest.raises(error, match=message):
        ARM.joint_path([0.3, 0.0, 0.2], [0.2, 0.1, 0.3], num_samples)


def test_other_bad_arguments_raise_value_error() -> None:
    with pytest.raises(ValueError, match="joints"):
        ARM.forward_kinematics([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="joints"):
        ARM.link_points(np.zeros((2, 5)))
    with pytest.raises(ValueError, match="rng"):
        ARM.sample_reachable(np.random.RandomState(0), 3)
    with pytest.raises(ValueError, match="size"):
        ARM.sample_reachable(np.random.default_rng(0), -1)
    with pytest.raises(ValueError, match="tol"):
        ARM.is_reachable([0.3, 0.0, 0.2], tol=float("nan"))
    with pytest.raises(ValueError, match="geometry"):
        Arm("not a geometry")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "changes",
    [
        {"upper_arm": -0.2},
        {"hand": float("nan")},
        {"joint_low": (0.0,) * 4},
        {"joint_low": None},
        {"base_height": True},
        {"joint_high": (1.0, 1.0, 1.0, 1.0, float("inf"))},
        {"joint_low": (0.0, 0.0, 0.0, 0.0, 0.0), "joint_high": (0.0, 1.0, 1.0, 1.0, 1.0)},
        {"joint_low": (-4.0, -0.3, -2.6, -2.3, -3.0), "joint_high": (4.0, 2.8, 2.6, 2.3, 3.0)},
        {"joint_low": (-2.6, -0.3, 0.1, -2.3, -3.0)},  # no elbow-up angle
        {"joint_low": (-2.6, 1.5, -2.6, -2.3, -3.0), "joint_high": (2.6, 1.6, 2.6, -2.0, 3.0)},
    ],
)
def test_unusable_geometries_are_rejected(changes: dict) -> None:
    # a value of the wrong type (a bool for a length) is a TypeError, the rest ValueErrors
    error = TypeError if changes == {"base_height": True} else ValueError
    with pytest.raises(error, match="ArmGeometry"):
        ArmGeometry(**changes)


def test_another_valid_geometry_works() -> None:
    arm = Arm(ArmGeometry(base_height=0.25, upper_arm=0.25, forearm=0.2, hand=0.08))
    for point in arm.sample_reachable(np.random.default_rng(2), 200):
        assert arm.is_reachable(point)
    assert arm.workspace_high[0] == pytest.approx(0.45, abs=2e-6)


def test_arms_of_one_geometry_have_the_same_extent() -> None:
    # The extent is computed once per geometry (a cache keyed by it): limits given as lists become
    # tuples, so that such a geometry is a key too, and equal to the one given tuples.
    limits = ArmGeometry()
    listed = ArmGeometry(joint_low=list(limits.joint_low), joint_high=list(limits.joint_high))
    assert listed == limits
    assert hash(listed) == hash(limits)
    assert isinstance(listed.joint_low, tuple)
    assert isinstance(listed.joint_high, tuple)
    for other in (Arm(), Arm(limits), Arm(listed)):
        np.testing.assert_array_equal(other.workspace_low, ARM.workspace_low)
        np.testing.assert_array_equal(other.workspace_high, ARM.workspace_high)
        assert other.record.tobytes() == ARM.record.tobytes()
        assert not other.workspace_low.flags.writeable
        assert not other.record.flags.writeable
        rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
        np.testing.assert_array_equal(
            other.sample_reachable(rng_a, 50), ARM.sample_reachable(rng_b, 50)
        )
    moved = Arm(ArmGeometry(base_height=0.25))
    assert moved.workspace_high[2] == pytest.approx(ARM.workspace_high[2] + 0.05)
