"""Tests of imitation_env.noise: bounds, draw counts, determinism and validation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imitation_env.noise import Noise
from imitation_env.robot import Arm

ARM = Arm()
EXTENT = ARM.workspace_high - ARM.workspace_low
POINTS = ARM.sample_reachable(np.random.default_rng(0), 200)

levels = st.floats(min_value=0.0, max_value=1.0)
seeds = st.integers(0, 2**32 - 1)


@settings(max_examples=100, deadline=None)
@given(levels, seeds)
def test_range_noise_stays_within_level_times_extent(level: float, seed: int) -> None:
    out = Noise(level, "range").perturb(POINTS, EXTENT, np.random.default_rng(seed))
    assert out.shape == POINTS.shape
    assert out.dtype == np.float64
    assert (np.abs(out - POINTS) <= level * EXTENT + 1e-15).all()


@settings(max_examples=100, deadline=None)
@given(levels, seeds)
def test_relative_noise_stays_within_level_times_value(level: float, seed: int) -> None:
    out = Noise(level, "relative").perturb(POINTS, EXTENT, np.random.default_rng(seed))
    assert out.shape == POINTS.shape
    assert out.dtype == np.float64
    assert (np.abs(out - POINTS) <= level * np.abs(POINTS) + 1e-15).all()


def test_noise_is_uniform_over_the_whole_band() -> None:
    points = np.zeros((20_000, 3))
    out = Noise(0.05, "range").perturb(points, EXTENT, np.random.default_rng(1))
    scaled = out / (0.05 * EXTENT)  # U(-1, 1) per coordinate
    assert scaled.min() < -0.99
    assert scaled.max() > 0.99
    np.testing.assert_allclose(scaled.mean(axis=0), 0.0, atol=0.03)
    np.testing.assert_allclose(scaled.std(axis=0), 1 / np.sqrt(3), atol=0.01)
    # Coordinates are perturbed independently.
    assert abs(np.corrcoef(scaled.T)[0, 1]) < 0.03


@pytest.mark.parametrize("mode", ["range", "relative"])
def test_the_number_of_draws_does_not_depend_on_the_level(mode: str) -> None:
    zero, five = np.random.default_rng(7), np.random.default_rng(7)
    Noise(0.0, mode).perturb(POINTS, EXTENT, zero)
    Noise(0.05, mode).perturb(POINTS, EXTENT, five)
    assert zero.bit_generator.state == five.bit_generator.state
    assert zero.random() == five.random()


@pytest.mark.parametrize("mode", ["range", "relative"])
def test_level_zero_returns_an_exact_copy(mode: str) -> None:
    out = Noise(0.0, mode).perturb(POINTS, EXTENT, np.random.default_rng(0))
    np.testing.assert_array_equal(out, POINTS)
    assert out is not POINTS
    assert not np.shares_memory(out, POINTS)


@pytest.mark.parametrize("mode", ["range", "relative"])
def test_perturb_is_deterministic_for_a_seed_and_keeps_the_shape(mode: str) -> None:
    noise = Noise(0.05, mode)
    a = noise.perturb(POINTS, EXTENT, np.random.default_rng(3))
    b = noise.perturb(POINTS, EXTENT, np.random.default_rng(3))
    c = noise.perturb(POINTS, EXTENT, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    for shape in [(3,), (2, 3), (4, 5, 3)]:
        points = np.ones(shape)
        assert noise.perturb(points, EXTENT, np.random.default_rng(0)).shape == shape


def test_input_is_not_modified() -> None:
    points = POINTS.copy()
    Noise(0.1).perturb(points, EXTENT, np.random.default_rng(0))
    np.testing.assert_array_equal(points, POINTS)


def test_defaults_are_the_papers_five_percent_of_the_range() -> None:
    assert Noise() == Noise(0.05, "relative")


@pytest.mark.parametrize(
    ("level", "mode"),
    [(-0.01, "range"), (float("nan"), "range"), (float("inf"), "relative"), ("0.05", "range"),
     (True, "range"), (0.05, "gaussian"), (0.05, "Range")],
)  # fmt: skip
def test_bad_construction_raises_value_error(level: object, mode: object) -> None:
    with pytest.raises(ValueError, match="Noise"):
        Noise(level, mode)  # type: ignore[arg-type]


def test_bad_perturb_arguments_raise_value_error() -> None:
    noise, rng = Noise(), np.random.default_rng(0)
    with pytest.raises(ValueError, match="points"):
        noise.perturb(np.array([[0.1, np.nan, 0.2]]), EXTENT, rng)
    with pytest.raises(ValueError, match="points"):
        noise.perturb(np.zeros((4, 2)), EXTENT, rng)
    with pytest.raises(ValueError, match="extent"):
        noise.perturb(POINTS, EXTENT[:2], rng)
    with pytest.raises(ValueError, match="extent"):
        noise.perturb(POINTS, -EXTENT, rng)
    with pytest.raises(ValueError, match="extent"):
        noise.perturb(POINTS, np.array([1.0, np.inf, 1.0]), rng)
    with pytest.raises(ValueError, match="rng"):
        noise.perturb(POINTS, EXTENT, 42)  # type: ignore[arg-type]
