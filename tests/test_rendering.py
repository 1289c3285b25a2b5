"""Tests of imitation_env.rendering: image type and size, content, no pyplot state, validation."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from imitation_env import imitation_game_v0
from imitation_env.rendering import DEMONSTRATION_COLOUR, IMITATION_COLOUR, render_game, scene
from imitation_env.robot import Arm
from imitation_env.vision import placements

ARM = Arm()
_POINTS = ARM.sample_reachable(np.random.default_rng(4), 4)
DEMONSTRATION = ARM.trajectory(_POINTS[0], _POINTS[1], 50)
IMITATION = ARM.trajectory(_POINTS[2], _POINTS[3], 50)
JOINTS = ARM.inverse_kinematics(_POINTS[3])


def _has_colour(image: np.ndarray, colour: str, tolerance: int = 40) -> bool:
    rgb = np.array([int(colour[i : i + 2], 16) for i in (1, 3, 5)])
    return bool((np.abs(image.astype(int) - rgb).sum(axis=-1) < tolerance).sum() > 50)


@pytest.mark.parametrize("size", [(640, 480), (333, 251)])
def test_render_returns_an_rgb_image_of_the_requested_size(size: tuple[int, int]) -> None:
    image = render_game(ARM, JOINTS, DEMONSTRATION, IMITATION, title="game 1", size=size)
    assert image.dtype == np.uint8
    assert image.shape == (size[1], size[0], 3)


def test_render_draws_both_trajectories_in_their_colours() -> None:
    image = render_game(ARM, JOINTS, DEMONSTRATION, IMITATION, title="game 1")
    assert image.std() > 10  # not blank
    assert _has_colour(image, DEMONSTRATION_COLOUR)
    assert _has_colour(image, IMITATION_COLOUR)
    only_demonstration = render_game(ARM, None, DEMONSTRATION, None)
    assert _has_colour(only_demonstration, DEMONSTRATION_COLOUR)
    assert not _has_colour(only_demonstration, IMITATION_COLOUR)


def test_axes_are_fixed_so_frames_are_comparable() -> None:
    # Without anything drawn, the picture does not depend on what would be drawn: same axes.
    empty = render_game(ARM, None, None, None)
    assert empty.shape == (480, 640, 3)
    assert empty.std() > 5
    a = render_game(ARM, None, DEMONSTRATION, None)
    b = render_game(ARM, None, 0.5 * DEMONSTRATION + 0.05, None)
    unchanged = (a == b).all(axis=-1).mean()
    assert unchanged > 0.9  # only the trajectory moved, not the axes


def test_render_is_deterministic() -> None:
    a = render_game(ARM, JOINTS, DEMONSTRATION, IMITATION, title="t")
    b = render_game(ARM, JOINTS, DEMONSTRATION, IMITATION, title="t")
    np.testing.assert_array_equal(a, b)


def test_render_does_not_use_pyplot_global_state() -> None:
    render_game(ARM, JOINTS, DEMONSTRATION, IMITATION)
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:  # imported by something else: at least we left no figure open
        assert pyplot.get_fignums() == []


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"demonstration": np.zeros((5, 2))}, "demonstration"),
        ({"imitation": np.full((5, 3), np.nan)}, "imitation"),
        ({"joints": np.zeros(4)}, "joints"),
        ({"size": (10, 10)}, r"width \(pixels\) must be >= 64"),
        ({"size": (640, 10)}, r"height \(pixels\) must be >= 64"),
        ({"size": 640}, "size"),
        ({"title": 3}, "title"),
        ({"arm": "arm"}, "arm"),
    ],
)
def test_bad_arguments_raise_value_error(kwargs: dict, match: str) -> None:
    arguments = {"arm": ARM, "joints": None, "demonstration": None, "imitation": None}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=match):
        render_game(**arguments)


def test_a_size_of_the_wrong_type_raises_type_error() -> None:
    arguments = {"arm": ARM, "joints": None, "demonstration": None, "imitation": None}
    with pytest.raises(TypeError, match=r"width \(pixels\) must be an integer"):
        render_game(**arguments, size=(640.0, 480))


def test_the_scene_of_one_arm_is_its_workspace_and_skeleton() -> None:
    skeletons, low, high = scene(ARM, JOINTS)
    assert len(skeletons) == 1
    assert np.array_equal(skeletons[0], ARM.link_points(JOINTS))
    assert np.allclose(skeletons[0][-1], _POINTS[3])  # the gripper at the motion's end
    assert low[2] == 0.0  # the table
    assert (low[:2] < ARM.workspace_low[:2]).all()
    assert (high > ARM.workspace_high).all()
    assert scene(ARM, None)[0] == []


def test_facing_arms_stand_at_their_own_bases_inside_the_axes() -> None:
    bases = [placement.base for placement in placements("facing", 3)]
    postures = np.stack([JOINTS, ARM.inverse_kinematics(_POINTS[1]), JOINTS])
    skeletons, low, high = scene(ARM, postures, bases)
    for base, posture, skeleton in zip(bases, postures, skeletons, strict=True):
        assert np.allclose(skeleton[0], base.translation)  # the foot on the base's place
        gripper = base.to_camera(ARM.link_points(posture)[-1])  # base -> world
        assert np.allclose(skeleton[-1], gripper)
        assert (skeleton >= low - 1e-12).all()
        assert (skeleton <= high + 1e-12).all()
    with pytest.raises(ValueError, match="one posture per base"):
        scene(ARM, postures[:2], bases)
    with pytest.raises(ValueError, match="numeric"):
        scene(ARM, [["a"] * 5] * 3, bases)
    with pytest.raises(ValueError, match="bases"):
        scene(ARM, postures, [None, None, None])  # type: ignore[list-item]


def test_a_facing_game_renders_its_arms_and_motions() -> None:
    env = imitation_game_v0.raw_env(layout="facing", num_samples=10, render_mode="rgb_array")
    env.reset(seed=0)
    for agent in env.agent_iter(4):
        env.step(env.action_space(agent).sample() if not env.terminations[agent] else None)
    image = env.render()
    assert image.shape == (480, 640, 3)
    assert _has_colour(image, DEMONSTRATION_COLOUR)
