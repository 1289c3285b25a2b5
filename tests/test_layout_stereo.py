"""Tests of the posed set-up (``layout="facing"``) and the stereo observation model
(``noise_mode="stereo"``): geometry, frame invariance, the depth error's square law, the bound,
the defaults and the refusals."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from baselines.agents.learners import make_learner
from baselines.agents.parameters import GameParameters
from baselines.agents.rollout import rollout
from imitation_env import imitation_game_v0
from imitation_env.body import Body, observation_noise_vector, set_up, view_of_base
from imitation_env.noise import (
    HEAD_AXES,
    OPTICAL_CENTRE,
    STEREO_BASELINE,
    STEREO_DISPARITY_STEP,
    STEREO_FOCAL,
    STEREO_WINDOW,
    Noise,
    NoiseAnchor,
)
from imitation_env.robot import Arm
from imitation_env.seeding import child_seed
from imitation_env.vision import (
    HEAD_HEIGHT,
    OBSERVATION_BOUND,
    TABLE_RADIUS,
    Camera,
    placements,
)

ARM = Arm()
ANCHOR = NoiseAnchor.of_arm(ARM)
POINTS = ARM.sample_reachable(np.random.default_rng(0), 200)
STEREO = Noise(0.05, "stereo")


def random_rigid(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    camera = Camera.random(rng)
    return camera.rotation, camera.translation


def test_stereo_observation_commutes_with_a_change_of_frame() -> None:
    """The same scene (points and head) in a rotated and translated frame: with the same draws,
    the same result, moved."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        rotation, translation = random_rigid(rng)
        seed = child_seed(rng)
        in_world = STEREO.perturb(POINTS, ANCHOR, np.random.default_rng(seed), role="observation")
        in_frame = STEREO.perturb(
            POINTS @ rotation.T + translation,
            ANCHOR.moved(rotation, translation),
            np.random.default_rng(seed),
            role="observation",
        )
        np.testing.assert_allclose(in_frame, in_world @ rotation.T + translation, atol=1e-9)


def depth_errors(noise: Noise, depth: float, draws: int = 20_000) -> np.ndarray:
    """Depth errors (m) of a point on the default head's optical axis at ``depth`` (m)."""
    centre, axis = np.asarray(OPTICAL_CENTRE), np.asarray(HEAD_AXES)[2]
    points = np.repeat((centre + depth * axis)[None], draws, axis=0)
    seen = noise.perturb(points, ANCHOR, np.random.default_rng(7), role="observation")
    return (seen - centre) @ axis - depth


def test_stereo_depth_error_grows_with_the_square_of_the_distance() -> None:
    """RMS depth error at 0.4, 0.8 and 1.6 m: x4 per doubling (SVS: dr = r^2 / (b f) dd), and its
    size the disparity error's (two uniform pixel errors and the 1/16 px step) times r^2 / (b f)."""
    depths = (0.4, 0.8, 1.6)
    rms = [float(np.sqrt(np.mean(depth_errors(STEREO, r) ** 2))) for r in depths]
    for near, far in itertools.pairwise(rms):
        assert 3.6 < far / near < 4.4
    pixels = STEREO.level * STEREO_WINDOW
    disparity_rms = np.sqrt(2 * pixels**2 / 3 + STEREO_DISPARITY_STEP**2 / 12)
    for r, measured in zip(depths, rms, strict=True):
        expected = r**2 / (STEREO_BASELINE * STEREO_FOCAL) * disparity_rms
        assert measured == pytest.approx(expected, rel=0.1)


def test_the_square_law_test_can_fail() -> None:
    """The ray reading's depth error is linear in the distance: the same ratio test rejects it."""
    physical = Noise(0.05, "physical")
    rms = [float(np.sqrt(np.mean(depth_errors(physical, r) ** 2))) for r in (0.4, 0.8)]
    assert not 3.6 < rms[1] / rms[0] < 4.4


def test_stereo_lateral_error_is_smaller_than_the_depth_error() -> None:
    centre, axes = np.asarray(OPTICAL_CENTRE), np.asarray(HEAD_AXES)
    points = np.repeat((centre + 0.8 * axes[2])[None], 20_000, axis=0)
    seen = STEREO.perturb(points, ANCHOR, np.random.default_rng(3), role="observation")
    error = (seen - points) @ axes.T
    lateral = np.sqrt(np.mean(error[:, :2] ** 2, axis=0))
    depth = np.sqrt(np.mean(error[:, 2] ** 2))
    assert (lateral < depth / 3).all()


def test_stereo_disparity_is_quantised_to_the_heads_step() -> None:
    """At a pixel error far below the step, the depth takes only the values f b / (k / 16)."""
    tiny = Noise(1e-6, "stereo")
    centre, axis = np.asarray(OPTICAL_CENTRE), np.asarray(HEAD_AXES)[2]
    depths = np.linspace(0.5, 1.0, 101)
    seen = tiny.perturb(centre + depths[:, None] * axis, ANCHOR, np.random.default_rng(0),
                        role="observation")  # fmt: skip
    disparity = STEREO_FOCAL * STEREO_BASELINE / ((seen - centre) @ axis)
    steps = disparity / STEREO_DISPARITY_STEP
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)


def test_stereo_execution_noise_is_the_physical_arm_ball() -> None:
    draws = np.random.default_rng(4)
    stereo = Noise(0.05, "stereo").perturb(POINTS, ANCHOR, draws, role="execution")
    physical = Noise(0.05, "physical").perturb(
        POINTS, ANCHOR, np.random.default_rng(4), role="execution"
    )
    np.testing.assert_array_equal(stereo, physical)


@pytest.mark.parametrize("num_agents", [2, 3, 5])
def test_facing_bases_stand_around_the_table_facing_its_centre(num_agents: int) -> None:
    for k, placement in enumerate(placements("facing", num_agents)):
        base = placement.base
        azimuth = 2 * np.pi * k / num_agents
        expected = TABLE_RADIUS * np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
        np.testing.assert_allclose(base.translation, expected, atol=1e-12)
        # the base's x axis (forward) points at the table centre, its z axis up
        np.testing.assert_allclose(base.rotation[:, 0], -expected / TABLE_RADIUS, atol=1e-12)
        np.testing.assert_allclose(base.rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
        centre = np.asarray(placement.optical_centre)
        np.testing.assert_allclose(centre, expected + np.array([0.0, 0.0, HEAD_HEIGHT]), atol=1e-12)
        axes = np.asarray(placement.head_axes)
        np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(axes) == pytest.approx(1.0)
        assert axes[2] @ (np.array([0.0, 0.0, 0.2]) - centre) > 0  # looks at the centre
        assert abs(axes[0, 2]) < 1e-12  # the baseline is horizontal


def test_shared_placements_are_todays_set_up() -> None:
    for placement in placements("shared", 3):
        assert placement.shared
        np.testing.assert_array_equal(placement.base.rotation, np.eye(3))
        assert placement.optical_centre == OPTICAL_CENTRE
        assert placement.head_axes == HEAD_AXES
    assert not any(p.shared for p in placements("facing", 2))


def facing_env(**kwargs: object) -> imitation_game_v0.raw_env:
    env = imitation_game_v0.raw_env(
        layout="facing", execution_noise=0.0, observation_noise=0.0, **kwargs
    )
    env.reset(seed=5)
    return env


def test_own_and_partner_grippers_are_seen_at_their_world_places() -> None:
    env = facing_env()
    first, second = env.unwrapped.body("agent_0"), env.unwrapped.body("agent_1")
    action = np.array([0.25, 0.05, 0.15, 0.2, -0.1, 0.3])
    for performer, observer in ((first, second), (second, first), (first, first)):
        world, seen = performer.perform(action, observer)
        base = performer.arm.trajectory(action[:3], action[3:], performer.num_samples)
        # executed in the performer's base frame, recorded in the world frame
        np.testing.assert_allclose(world, performer.placement.to_world(base), atol=1e-12)
        # the observer's camera sees the world points; its calibration gives its base frame
        np.testing.assert_allclose(
            observer.to_action_frame(seen), observer.placement.to_base(world), atol=1e-5
        )
    # two robots facing each other: the same command lands mirrored through the table centre
    start_0 = first.execute(action)[0]
    start_1 = second.execute(action)[0]
    np.testing.assert_allclose(start_0[:2], -start_1[:2], atol=1e-12)
    assert start_0[2] == pytest.approx(start_1[2])


def test_own_observation_maps_back_to_the_own_action_frame() -> None:
    """The calibration (camera -> own base frame) of an agent's own motion is the motion."""
    env = facing_env()
    body = env.unwrapped.body("agent_1")
    action = body.random_action()
    seen = body.execute_and_observe(action)
    np.testing.assert_allclose(body.to_action_frame(seen)[0], action[:3], atol=1e-5)
    np.testing.assert_allclose(body.to_action_frame(seen)[-1], action[3:], atol=1e-5)


def test_layouts_draw_the_same_cameras_and_streams() -> None:
    """The layouts differ in where things stand, not in the draws: the same camera (the same
    world points seen alike, without noise) and the same body stream for the same seed."""
    shared = imitation_game_v0.raw_env(observation_noise=0.0)
    facing = imitation_game_v0.raw_env(layout="facing", observation_noise=0.0)
    shared.reset(seed=9)
    facing.reset(seed=9)
    for agent in shared.possible_agents:
        a, b = shared.unwrapped.body(agent), facing.unwrapped.body(agent)
        np.testing.assert_array_equal(a.observe(POINTS), b.observe(POINTS))
        assert a.rng.random() == b.rng.random()


@pytest.mark.parametrize(
    ("layout", "mode", "level"),
    [
        ("shared", "stereo", 0.05),
        ("shared", "stereo", 0.3),
        ("facing", "physical", 0.05),
        ("facing", "physical", 0.08),
        ("facing", "stereo", 0.05),
        ("facing", "stereo", 0.08),
    ],
)
def test_observation_bound_holds_under_the_new_options(
    layout: str, mode: str, level: float
) -> None:
    """Every observer seeing every performer's reachable points (and the far boundary), through
    random cameras, with noise up to the levels vision.py derives."""
    rng = np.random.default_rng(0)
    base_points = ARM.sample_reachable(rng, 2000)
    directions = rng.normal(size=(300, 3))
    far = np.array([ARM.reachable_point(5.0 * d / np.linalg.norm(d)) for d in directions])
    base_points = np.concatenate([base_points, far])
    noise = Noise(level, mode)  # type: ignore[arg-type]
    worst = 0.0
    seats = placements(layout, 2)
    for _ in range(100):
        camera = Camera.random(rng)
        for observer in seats:
            head = NoiseAnchor.of_arm(ARM, observer.optical_centre, observer.head_axes)
            anchor = head.moved(camera.rotation, camera.translation)
            for performer in seats:
                world = performer.to_world(base_points)
                seen = noise.perturb(camera.to_camera(world), anchor, rng, role="observation")
                worst = max(worst, float(np.abs(seen).max()))
    assert worst < OBSERVATION_BOUND


def test_observation_bound_derivation_for_the_new_options() -> None:
    """The numbers of vision.py's derivation: facing |w| <= 0.84 m, head <= 1.044 m from the
    centre; stereo: the disparity at the farthest point is far above the largest error."""
    radius = 0.54
    far_world = TABLE_RADIUS + radius
    head = float(np.hypot(TABLE_RADIUS, HEAD_HEIGHT))
    assert far_world + 0.05 * (far_world + head) + 0.5 < OBSERVATION_BOUND
    for reach, level in ((radius + 1.0, 0.3), (far_world + head, 0.08)):
        disparity = STEREO_FOCAL * STEREO_BASELINE / reach
        error = 2 * level * STEREO_WINDOW + STEREO_DISPARITY_STEP / 2
        deepest = STEREO_FOCAL * STEREO_BASELINE / (disparity - error)
        lateral = deepest * level * STEREO_WINDOW * np.sqrt(2) / STEREO_FOCAL
        moved = (deepest / reach - 1) * reach + lateral
        origin = radius if reach == radius + 1.0 else far_world
        assert origin + moved + 0.5 < OBSERVATION_BOUND


def test_defaults_are_unchanged() -> None:
    config = imitation_game_v0.GameConfig()
    assert config.layout == "shared"
    assert config.noise_mode == "physical"
    body = Body(ARM, Camera.identity(), 10, Noise(), Noise(), True, np.random.default_rng(0))
    assert body.placement.shared


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"layout": "round"}, "layout"),
        ({"layout": 3}, "layout"),
        ({"noise_mode": "stereos"}, "noise_mode"),
    ],
)
def test_bad_option_values_are_refused(kwargs: dict, match: str) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        imitation_game_v0.raw_env(**kwargs)


def test_the_vector_env_runs_the_facing_layout_and_stereo() -> None:
    # bit for bit against parallel_env: tests/test_vector_env.py
    for kwargs in ({"layout": "facing"}, {"noise_mode": "stereo"}):
        env = imitation_game_v0.vector_env(2, num_games=3, **kwargs)
        observations, _ = env.reset(seed=0)
        assert np.isfinite(observations).all()


def test_a_posed_body_sees_another_through_both_placements() -> None:
    # view_of: base p -> world -> camera o, what perform executes and observes through
    env = facing_env()
    first, second = (env.unwrapped.body(agent) for agent in env.possible_agents)
    rotation, translation = second.view_of(first)
    camera_rotation, camera_translation = second.kernel_arguments()[2:4]
    points = np.array([[0.2, 0.05, 0.3], [0.25, -0.1, 0.1]])
    expected = first.placement.to_world(points) @ camera_rotation.T + camera_translation
    assert np.allclose(points @ rotation.T + translation, expected, atol=1e-12)
    assert not np.allclose(rotation, camera_rotation)  # the base's pose is in the map
    shared = imitation_game_v0.raw_env()
    shared.reset(seed=0)
    one, other = (shared.body(agent) for agent in shared.possible_agents)
    assert all(  # a shared base is the world frame: the camera's own map, the same arrays
        a is b for a, b in zip(other.view_of(one), other.kernel_arguments()[2:4], strict=True)
    )


def test_bad_head_axes_are_refused() -> None:
    with pytest.raises(ValueError, match="head_axes"):
        NoiseAnchor(np.ones(3), 0.5, np.zeros(3), np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="layout"):
        placements("round", 2)


@pytest.mark.parametrize(
    ("learner", "calibrated", "feedback"), [("imitator", True, True), ("initiator", False, False)]
)
@pytest.mark.parametrize(("layout", "mode"), [("facing", "physical"), ("facing", "stereo"),
                                              ("shared", "stereo")])  # fmt: skip
def test_the_papers_agents_play_under_the_new_options(
    learner: str, calibrated: bool, feedback: bool, layout: str, mode: str
) -> None:
    parameters = GameParameters(noise_mode=mode, layout=layout)  # type: ignore[arg-type]
    policies = {f"agent_{i}": make_learner(learner, parameters) for i in range(2)}
    result = rollout(
        policies, 0, 300, calibrated=calibrated, feedback=feedback, **parameters.env_kwargs()
    )
    assert result["games"] == 300
    assert 0.0 <= result["success_ratio"] <= 1.0
    assert all(count >= 1 for count in result["categories"].values())


def test_game_parameters_carry_the_layout_to_the_environment_and_refuse_an_unknown_one() -> None:
    assert GameParameters().env_kwargs()["layout"] == "shared"
    assert GameParameters(layout="facing").env_kwargs()["layout"] == "facing"
    with pytest.raises(ValueError, match=r"GameParameters\.layout"):
        GameParameters(layout="round")  # type: ignore[arg-type]


@pytest.mark.parametrize("layout", ["shared", "facing"])
def test_the_poses_a_game_draws_are_its_bodies_draws(layout: str) -> None:
    # The vector env resets from draw_poses and the body's functions, without making bodies:
    # they must be what the bodies hold, and leave the stream where draw_bodies leaves it.
    game = imitation_game_v0.raw_env(num_agents=3, num_samples=10, layout=layout).game
    poses_rng, bodies_rng = np.random.default_rng(4), np.random.default_rng(4)
    poses = game.draw_poses(poses_rng)
    bodies = list(game.draw_bodies(bodies_rng).values())
    assert poses_rng.bit_generator.state == bodies_rng.bit_generator.state
    fixed = [set_up(game.arm, p, game.execution_noise) for p in game.placements]
    assert [f.placed for f in fixed] == [not p.shared for p in game.placements]
    for (rotation, translation, seed), body, own in zip(poses, bodies, fixed, strict=True):
        _, execution, camera_rotation, camera_translation, observation = body.kernel_arguments()
        assert np.array_equal(rotation, camera_rotation)
        assert np.array_equal(translation, camera_translation)
        assert execution is own.execution  # made once for every body of the game
        vector = observation_noise_vector(game.observation_noise, own.head, rotation, translation)
        assert np.array_equal(vector, observation)
        assert body.rng.bit_generator.state == np.random.default_rng(seed).bit_generator.state
        for performer, placement, theirs in zip(bodies, game.placements, fixed, strict=True):
            base = placement.base if theirs.placed else None
            for mine, expected in zip(
                view_of_base(rotation, translation, base), body.view_of(performer), strict=True
            ):
                assert np.array_equal(mine, expected)


def test_a_set_up_refuses_what_is_not_an_arm_a_placement_or_a_noise() -> None:
    placement = placements("shared", 1)[0]
    with pytest.raises(ValueError, match="arm"):
        set_up("arm", placement, Noise())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="placement"):
        set_up(ARM, "here", Noise())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="execution_noise"):
        set_up(ARM, placement, 0.05)  # type: ignore[arg-type]
    camera = Camera.identity()
    with pytest.raises(ValueError, match="observation_noise"):
        Body(ARM, camera, 10, Noise(), [0.05], True, np.random.default_rng(0))  # type: ignore[arg-type]
