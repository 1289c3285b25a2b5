"""Tests of imitation_env.noise: bounds, frame invariance, draw counts, determinism and validation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from imitation_env.noise import OPTICAL_CENTRE, Noise, NoiseAnchor, perturb_kernel
from imitation_env.robot import Arm
from imitation_env.seeding import child_seed
from imitation_env.vision import Camera

ARM = Arm()
ANCHOR = NoiseAnchor.of_arm(ARM)
EXTENT = ARM.workspace_high - ARM.workspace_low
REACH = ARM.geometry.upper_arm + ARM.geometry.forearm + ARM.geometry.hand
POINTS = ARM.sample_reachable(np.random.default_rng(0), 200)
MODES = ["physical", "range", "relative", "stereo"]
ROLES = ["execution", "observation"]

levels = st.floats(min_value=0.0, max_value=1.0)
seeds = st.integers(0, 2**32 - 1)


def perturb(noise: Noise, points: np.ndarray, seed: int, role: str = "execution") -> np.ndarray:
    return noise.perturb(points, ANCHOR, np.random.default_rng(seed), role=role)  # type: ignore[arg-type]


@settings(max_examples=100, deadline=None)
@given(levels, seeds)
def test_range_noise_stays_within_level_times_extent(level: float, seed: int) -> None:
    out = perturb(Noise(level, "range"), POINTS, seed)
    assert out.shape == POINTS.shape
    assert out.dtype == np.float64
    assert (np.abs(out - POINTS) <= level * EXTENT + 1e-15).all()


@settings(max_examples=100, deadline=None)
@given(levels, seeds)
def test_relative_noise_stays_within_level_times_value(level: float, seed: int) -> None:
    out = perturb(Noise(level, "relative"), POINTS, seed)
    assert (np.abs(out - POINTS) <= level * np.abs(POINTS) + 1e-15).all()


@settings(max_examples=100, deadline=None)
@given(levels, seeds)
def test_physical_execution_noise_stays_within_level_times_reach(level: float, seed: int) -> None:
    out = perturb(Noise(level, "physical"), POINTS, seed, "execution")
    assert (np.linalg.norm(out - POINTS, axis=1) <= level * REACH + 1e-12).all()


@settings(max_examples=100, deadline=None)
@given(levels, seeds)
def test_physical_observation_noise_moves_along_the_viewing_ray(level: float, seed: int) -> None:
    out = perturb(Noise(level, "physical"), POINTS, seed, "observation")
    ray = POINTS - np.asarray(OPTICAL_CENTRE)
    moved = out - POINTS
    distance = np.linalg.norm(ray, axis=1)
    assert (np.linalg.norm(moved, axis=1) <= level * distance + 1e-12).all()
    # Parallel to the ray: no component across it.
    across = moved - (np.sum(moved * ray, axis=1) / distance**2)[:, None] * ray
    assert np.abs(across).max() < 1e-12


def test_physical_execution_noise_is_uniform_in_the_ball() -> None:
    out = perturb(Noise(0.05, "physical"), np.zeros((20_000, 3)), 1, "execution")
    radius = 0.05 * REACH
    r = np.linalg.norm(out, axis=1) / radius
    # Uniform in volume: (r / R)^3 ~ U(0, 1); directions isotropic: each coordinate of the unit
    # vector ~ U(-1, 1) (Archimedes).
    assert stats.kstest(r**3, "uniform").pvalue > 0.01
    for axis in range(3):
        assert stats.kstest((out[:, axis] / (r * radius) + 1) / 2, "uniform").pvalue > 0.01


def test_range_noise_is_uniform_over_the_whole_band() -> None:
    out = perturb(Noise(0.05, "range"), np.zeros((20_000, 3)), 1)
    scaled = out / (0.05 * EXTENT)  # U(-1, 1) per coordinate
    assert scaled.min() < -0.99
    assert scaled.max() > 0.99
    np.testing.assert_allclose(scaled.std(axis=0), 1 / np.sqrt(3), atol=0.01)
    assert abs(np.corrcoef(scaled.T)[0, 1]) < 0.03


def random_rigid(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    camera = Camera.random(rng, max_translation=2.0)
    return camera.rotation, camera.translation


def test_physical_observation_noise_commutes_with_a_change_of_frame() -> None:
    """The same scene in a rotated and translated frame: with the same draws, the same result."""
    rng = np.random.default_rng(11)
    noise = Noise(0.05, "physical")
    for _ in range(50):
        rotation, translation = random_rigid(rng)
        seed = child_seed(rng)
        in_world = perturb(noise, POINTS, seed, "observation")
        in_frame = noise.perturb(
            POINTS @ rotation.T + translation,
            ANCHOR.moved(rotation, translation),
            np.random.default_rng(seed),
            role="observation",
        )
        np.testing.assert_allclose(in_frame, in_world @ rotation.T + translation, atol=1e-12)


def noise_in_frame(
    noise: Noise, role: str, rotation: np.ndarray, translation: np.ndarray, seed: int
) -> np.ndarray:
    """Noise displacements of POINTS applied in the frame (R, t), mapped back to the world frame."""
    anchor = ANCHOR.moved(rotation, translation)
    points = np.repeat(POINTS, 20, axis=0)
    seen = noise.perturb(
        points @ rotation.T + translation, anchor, np.random.default_rng(seed), role=role
    )  # type: ignore[arg-type]
    return (seen - translation) @ rotation - points


@pytest.mark.parametrize("role", ROLES)
def test_physical_noise_statistics_do_not_depend_on_the_frame(role: str) -> None:
    """Rotating and translating the frame of the same physical scene leaves the noise's
    distribution unchanged: two-sample KS tests on each world axis and on the norm, fixed seed."""
    rng = np.random.default_rng(5)
    noise = Noise(0.05, "physical")
    reference = noise_in_frame(noise, role, np.eye(3), np.zeros(3), 0)
    for k in range(5):
        rotation, translation = random_rigid(rng)
        moved = noise_in_frame(noise, role, rotation, translation, k + 1)
        for a, b in [*zip(reference.T, moved.T, strict=True), (
            np.linalg.norm(reference, axis=1), np.linalg.norm(moved, axis=1)
        )]:  # fmt: skip
            assert stats.ks_2samp(a, b).pvalue > 0.001


@pytest.mark.parametrize("mode", ["range", "relative"])
def test_the_frame_bound_readings_fail_the_same_invariance_test(mode: str) -> None:
    """The test above can fail: the per-axis readings change with the frame."""
    rng = np.random.default_rng(5)
    noise = Noise(0.05, mode)  # type: ignore[arg-type]
    reference = noise_in_frame(noise, "observation", np.eye(3), np.zeros(3), 0)
    worst = 1.0
    for k in range(5):
        rotation, translation = random_rigid(rng)
        moved = noise_in_frame(noise, "observation", rotation, translation, k + 1)
        for a, b in [*zip(reference.T, moved.T, strict=True), (
            np.linalg.norm(reference, axis=1), np.linalg.norm(moved, axis=1)
        )]:  # fmt: skip
            worst = min(worst, stats.ks_2samp(a, b).pvalue)
    assert worst < 1e-6


def test_physical_observation_noise_size_is_the_same_for_every_random_camera() -> None:
    """The RMS observation noise over random agent cameras: one value in physical mode."""
    rng = np.random.default_rng(3)
    rms = {"physical": [], "relative": []}
    for _ in range(100):
        camera = Camera.random(rng)
        seed = child_seed(rng)
        for mode, values in rms.items():
            moved = noise_in_frame(
                Noise(0.05, mode), "observation", camera.rotation, camera.translation, seed
            )  # type: ignore[arg-type]
            values.append(float(np.sqrt(np.mean(np.sum(moved**2, axis=1)))))
    assert np.std(rms["physical"]) / np.mean(rms["physical"]) < 0.02  # sampling spread only
    assert np.std(rms["relative"]) / np.mean(rms["relative"]) > 0.1


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("role", ROLES)
def test_the_number_of_draws_does_not_depend_on_the_level_or_mode(mode: str, role: str) -> None:
    zero, five, other = (np.random.default_rng(7) for _ in range(3))
    Noise(0.0, mode).perturb(POINTS, ANCHOR, zero, role=role)  # type: ignore[arg-type]
    Noise(0.05, mode).perturb(POINTS, ANCHOR, five, role=role)  # type: ignore[arg-type]
    Noise(0.05, "range").perturb(POINTS, ANCHOR, other, role=role)  # type: ignore[arg-type]
    assert zero.bit_generator.state == five.bit_generator.state == other.bit_generator.state


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("role", ROLES)
def test_level_zero_returns_an_exact_copy(mode: str, role: str) -> None:
    out = perturb(Noise(0.0, mode), POINTS, 0, role)  # type: ignore[arg-type]
    np.testing.assert_array_equal(out, POINTS)
    assert not np.shares_memory(out, POINTS)


@pytest.mark.parametrize("mode", MODES)
def test_perturb_is_deterministic_for_a_seed_and_keeps_the_shape(mode: str) -> None:
    noise = Noise(0.05, mode)  # type: ignore[arg-type]
    a, b, c = perturb(noise, POINTS, 3), perturb(noise, POINTS, 3), perturb(noise, POINTS, 4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    for shape in [(3,), (2, 3), (4, 5, 3)]:
        assert perturb(noise, np.ones(shape), 0).shape == shape


def test_perturb_equals_the_kernel_it_checks() -> None:
    noise = Noise(0.05, "physical")
    for role in ROLES:
        rng = np.random.default_rng(9)
        out = np.empty_like(POINTS)
        perturb_kernel(
            POINTS, rng.random(POINTS.shape), *noise.kernel_arguments(ANCHOR, role=role), out
        )  # type: ignore[arg-type]
        np.testing.assert_array_equal(out, perturb(noise, POINTS, 9, role))


def test_input_is_not_modified() -> None:
    points = POINTS.copy()
    perturb(Noise(0.1), points, 0)
    np.testing.assert_array_equal(points, POINTS)


def test_default_is_the_papers_five_percent_physical() -> None:
    assert Noise() == Noise(0.05, "physical")


@pytest.mark.parametrize(
    ("level", "mode"),
    [(-0.01, "range"), (float("nan"), "range"), (float("inf"), "relative"), (0.05, "gaussian"),
     (0.05, "Range")],
)  # fmt: skip
def test_bad_construction_raises_value_error(level: object, mode: object) -> None:
    with pytest.raises(ValueError, match="Noise"):
        Noise(level, mode)  # type: ignore[arg-type]


@pytest.mark.parametrize("level", ["0.05", True])
def test_a_level_that_is_not_a_number_raises_type_error(level: object) -> None:
    with pytest.raises(TypeError, match="Noise level must be a number"):
        Noise(level)  # type: ignore[arg-type]


def test_bad_perturb_arguments_raise_value_error() -> None:
    noise, rng = Noise(), np.random.default_rng(0)
    with pytest.raises(ValueError, match="points"):
        noise.perturb(np.array([[0.1, np.nan, 0.2]]), ANCHOR, rng, role="execution")
    with pytest.raises(ValueError, match="points"):
        noise.perturb(np.zeros((4, 2)), ANCHOR, rng, role="execution")
    with pytest.raises(ValueError, match="anchor"):
        noise.perturb(POINTS, EXTENT, rng, role="execution")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="role"):
        noise.perturb(POINTS, ANCHOR, rng, role="arm")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rng"):
        noise.perturb(POINTS, ANCHOR, 42, role="execution")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [(dict(extent=EXTENT[:2]), "extent"), (dict(extent=-EXTENT), "extent"),
     (dict(extent=[1.0, np.inf, 1.0]), "extent"), (dict(reach=0.0), "reach"),
     (dict(reach=float("nan")), "reach"), (dict(optical_centre=[0.0, 1.0]), "optical_centre")],
)  # fmt: skip
def test_bad_anchor_raises_value_error(kwargs: dict, match: str) -> None:
    fields = dict(extent=EXTENT, reach=REACH, optical_centre=OPTICAL_CENTRE) | kwargs
    with pytest.raises(ValueError, match=match):
        NoiseAnchor(**fields)


def test_a_moved_anchor_is_the_anchor_the_checks_would_make() -> None:
    camera = Camera.random(np.random.default_rng(12))
    moved = ANCHOR.moved(camera.rotation, camera.translation)
    checked = NoiseAnchor(
        ANCHOR.extent,
        ANCHOR.reach,
        camera.rotation @ ANCHOR.optical_centre + camera.translation,
        np.asarray(ANCHOR.head_axes) @ camera.rotation.T,
    )
    for name in ("extent", "optical_centre", "head_axes"):
        value = getattr(moved, name)
        assert np.array_equal(value, getattr(checked, name))
        assert not value.flags.writeable
    assert moved.reach == checked.reach


@pytest.mark.parametrize(
    ("rotation", "translation", "match"),
    [
        (np.diag([1.0, 1.0, -1.0]), np.zeros(3), "rotation must be a proper rotation"),
        (2 * np.eye(3), np.zeros(3), "rotation must be orthonormal"),
        (np.eye(3)[:2], np.zeros(3), "rotation must be a finite array of shape"),
        (np.eye(3), np.array([np.nan, 0.0, 0.0]), "translation must be a finite array"),
    ],
)
def test_a_move_that_is_not_rigid_is_refused(rotation, translation, match) -> None:
    with pytest.raises(ValueError, match=match):
        ANCHOR.moved(rotation, translation)


def test_a_move_beyond_float64_is_refused() -> None:
    far = NoiseAnchor(ANCHOR.extent, ANCHOR.reach, np.array([1e308, 0.0, 0.0]))
    with pytest.raises(ValueError, match="moves the optical centre"):
        far.moved(np.eye(3), np.array([1e308, 0.0, 0.0]))
