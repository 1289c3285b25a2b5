"""Tests of imitation_env.vision: rigid transforms, random cameras and OBSERVATION_BOUND."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from imitation_env.noise import OPTICAL_CENTRE, Noise, NoiseAnchor
from imitation_env.robot import Arm
from imitation_env.vision import OBSERVATION_BOUND, Camera, random_pose

ARM = Arm()
EXTENT = ARM.workspace_high - ARM.workspace_low
seeds = st.integers(0, 2**32 - 1)
coordinates = st.floats(min_value=-10.0, max_value=10.0)
points = st.lists(st.tuples(coordinates, coordinates, coordinates), min_size=1, max_size=20)


@settings(max_examples=200, deadline=None)
@given(seeds, points)
def test_to_world_inverts_to_camera(seed: int, xs: list) -> None:
    camera = Camera.random(np.random.default_rng(seed))
    x = np.array(xs)
    np.testing.assert_allclose(camera.to_world(camera.to_camera(x)), x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(camera.to_camera(camera.to_world(x)), x, rtol=0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(seeds)
def test_random_rotation_is_proper_and_translation_bounded(seed: int) -> None:
    camera = Camera.random(np.random.default_rng(seed))
    r = camera.rotation
    assert r.shape == (3, 3)
    assert camera.translation.shape == (3,)
    np.testing.assert_allclose(r @ r.T, np.eye(3), rtol=0, atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    assert np.linalg.norm(camera.translation) <= 0.5


@settings(max_examples=50, deadline=None)
# 0, or at least a nanometre: lengths near the smallest normal float round to subnormals (ulps)
@given(seeds, st.just(0.0) | st.floats(1e-9, 3.0))
def test_random_camera_is_deterministic_for_a_seed(seed: int, max_translation: float) -> None:
    a = Camera.random(np.random.default_rng(seed), max_translation)
    b = Camera.random(np.random.default_rng(seed), max_translation)
    np.testing.assert_array_equal(a.rotation, b.rotation)
    np.testing.assert_array_equal(a.translation, b.translation)
    if max_translation > 0:  # scaled first: the squares of a tiny translation underflow
        assert np.linalg.norm(a.translation / max_translation) <= 1 + 1e-12
    else:
        assert not a.translation.any()


def test_random_camera_uses_only_the_given_generator() -> None:
    np.random.seed(0)  # noqa: NPY002 (the legacy global state must not matter)
    a = Camera.random(np.random.default_rng(5))
    np.random.seed(1)  # noqa: NPY002
    b = Camera.random(np.random.default_rng(5))
    np.testing.assert_array_equal(a.rotation, b.rotation)
    c = Camera.random(np.random.default_rng(6))
    assert not np.array_equal(a.rotation, c.rotation)


@settings(max_examples=300, deadline=None)
@given(seeds)
def test_a_random_cameras_rotation_is_scipys_from_the_same_draws(seed: int) -> None:
    # the matrix of Rotation.random bit for bit, and the stream left where scipy leaves it
    ours, theirs = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(20):
        rotation, translation = random_pose(ours, 0.5)
        np.testing.assert_array_equal(rotation, Rotation.random(rng=theirs).as_matrix())
        direction = theirs.standard_normal(3)
        radius = 0.5 * theirs.random() ** (1.0 / 3.0)
        np.testing.assert_array_equal(translation, radius * direction / np.linalg.norm(direction))


def test_random_rotations_are_uniform() -> None:
    rng = np.random.default_rng(0)
    rotations = np.array([Camera.random(rng).rotation for _ in range(4000)])
    # Haar measure on SO(3): E[R] = 0 and E[R_ij^2] = 1/3; the trace of R is 1 + 2 cos(angle) with
    # the angle's density (1 - cos)/pi, hence E[trace] = 0 as well.
    np.testing.assert_allclose(rotations.mean(axis=0), 0.0, atol=0.04)
    np.testing.assert_allclose((rotations**2).mean(axis=0), 1 / 3, atol=0.03)
    angle = np.arccos(np.clip((np.trace(rotations, axis1=1, axis2=2) - 1) / 2, -1, 1))
    counts, _ = np.histogram(angle, bins=4, range=(0, np.pi))
    expected = 4000 * np.diff([(t - np.sin(t)) / np.pi for t in np.linspace(0, np.pi, 5)])
    np.testing.assert_allclose(counts, expected, rtol=0.12)


def test_identity_camera_leaves_points_unchanged() -> None:
    camera = Camera.identity()
    x = ARM.sample_reachable(np.random.default_rng(0), 10)
    np.testing.assert_array_equal(camera.to_camera(x), x)
    np.testing.assert_array_equal(camera.to_world(x), x)


def test_to_camera_is_a_rigid_transform_with_leading_axes() -> None:
    camera = Camera.random(np.random.default_rng(2))
    x = np.random.default_rng(3).normal(size=(4, 6, 3))
    c = camera.to_camera(x)
    assert c.shape == (4, 6, 3)
    assert c.dtype == np.float64
    np.testing.assert_allclose(c, np.einsum("ij,abj->abi", camera.rotation, x) + camera.translation)
    d_world = np.linalg.norm(x[0, 0] - x[1, 2])
    assert np.linalg.norm(c[0, 0] - c[1, 2]) == pytest.approx(d_world, rel=1e-12)


def test_camera_arrays_are_read_only_copies() -> None:
    rotation, translation = np.eye(3), np.zeros(3)
    camera = Camera(rotation, translation)
    rotation[0, 0] = 5.0
    assert camera.rotation[0, 0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        camera.translation[0] = 1.0


def test_observation_bound_holds_for_random_cameras_and_noisy_reachable_points() -> None:
    rng = np.random.default_rng(0)
    targets = ARM.sample_reachable(rng, 2000)
    # The far boundary of the reachable set, reached by projecting far-away targets.
    directions = rng.normal(size=(300, 3))
    far = np.array([ARM.reachable_point(5.0 * d / np.linalg.norm(d)) for d in directions])
    world = np.concatenate([targets, far])
    worst = 0.0
    noises = (
        Noise(0.05, "range"), Noise(0.05, "relative"), Noise(0.4, "relative"),
        Noise(0.05, "physical"), Noise(0.29, "physical"),
    )  # fmt: skip
    for _ in range(300):
        camera = Camera.random(rng)
        anchor = NoiseAnchor.of_arm(ARM).moved(camera.rotation, camera.translation)
        for noise in noises:
            seen = noise.perturb(camera.to_camera(world), anchor, rng, role="observation")
            worst = max(worst, float(np.abs(seen).max()))
    assert worst < OBSERVATION_BOUND


def test_observation_bound_derivation() -> None:
    # Documented derivation: max |reachable point| + max |translation| + noise, with margin.
    reach = ARM.geometry.upper_arm + ARM.geometry.forearm
    radius = reach + abs(ARM.geometry.base_height - ARM.geometry.hand)
    far = ARM.sample_reachable(np.random.default_rng(1), 100_000)
    assert np.linalg.norm(far, axis=1).max() <= radius
    assert (radius + 0.5) * 1.4 < OBSERVATION_BOUND
    assert radius + 0.5 + 0.4 * EXTENT.max() < OBSERVATION_BOUND
    # "physical": the point moves along the ray by at most level * its distance from the centre.
    assert radius + 0.29 * (radius + np.linalg.norm(OPTICAL_CENTRE)) + 0.5 < OBSERVATION_BOUND


@pytest.mark.parametrize(
    ("rotation", "translation", "match"),
    [
        (np.diag([1.0, 1.0, -1.0]), np.zeros(3), "proper"),
        (2 * np.eye(3), np.zeros(3), "orthonormal"),
        (np.eye(2), np.zeros(3), "rotation"),
        (np.eye(3), np.zeros(2), "translation"),
        (np.full((3, 3), np.nan), np.zeros(3), "rotation"),
        (np.eye(3), np.array([0.0, np.inf, 0.0]), "translation"),
        ("eye", np.zeros(3), "rotation"),
    ],
)
def test_bad_cameras_raise_value_error(rotation: object, translation: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Camera(rotation, translation)  # type: ignore[arg-type]


def test_bad_arguments_raise_value_error() -> None:
    camera = Camera.identity()
    with pytest.raises(ValueError, match="points_world"):
        camera.to_camera(np.array([0.1, np.nan, 0.2]))
    with pytest.raises(ValueError, match="points_camera"):
        camera.to_world(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="rng"):
        Camera.random(0)  # type: ignore[arg-type]
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="max_translation"):
            Camera.random(np.random.default_rng(0), bad)
    with pytest.raises(TypeError, match=r"max_translation \(m\) must be a number"):
        Camera.random(np.random.default_rng(0), "0.5")  # type: ignore[arg-type]
