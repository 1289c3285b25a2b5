"""Each formula has one kernel; the public calls and the body's fused execution agree with it.

The arm, the camera and the noise each have one numba kernel per formula; ``Body`` composes them into
one call per game turn (``docs/PERFORMANCE.md``). These tests hold the kernels to plain numpy
references (written here, independently), and the fused call to the public calls it fuses: same
values, same random stream state afterwards.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import imitation_env
from imitation_env.body import Body
from imitation_env.noise import Noise, NoiseAnchor
from imitation_env.robot import HAND_PITCH, Arm
from imitation_env.vision import OBSERVATION_BOUND, Camera

ARM = Arm()
ANCHOR = NoiseAnchor.of_arm(ARM)
T = 50
NOISES = [
    Noise(level, mode)
    for mode in ("physical", "relative", "range")
    for level in (0.0, 0.05, 0.4, 2.0, np.float32(0.05))
]


def same_state(a: np.random.Generator, b: np.random.Generator) -> bool:
    return a.bit_generator.state == b.bit_generator.state


def twins(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    return np.random.default_rng(seed), np.random.default_rng(seed)


def camera(seed: int) -> Camera:
    """The camera of ``body(noise, seed)``."""
    return Camera.random(np.random.default_rng(seed))


def body(noise: Noise, seed: int) -> Body:
    return Body(ARM, camera(seed), T, noise, noise, True, np.random.default_rng(seed + 1))


def points(rng: np.random.Generator, n: int) -> np.ndarray:
    """Reachable points, plus a few far outside the box (the arm projects them)."""
    inside = ARM.sample_reachable(rng, n)
    inside[: max(1, n // 4)] *= rng.uniform(1.0, 4.0)
    return inside


@pytest.mark.numpy_assumption
@pytest.mark.parametrize("shape", [(6,), (2, 3), (50, 3), (1,)])
def test_uniform_is_minus_one_plus_two_random(shape):
    """What the fast paths assume of rng.uniform(-1, 1): numpy's low + (high - low) * random()."""
    for seed in range(200):
        r1, r2 = twins(seed)
        np.testing.assert_array_equal(
            r1.uniform(-1.0, 1.0, size=shape), -1.0 + 2.0 * r2.random(shape), strict=True
        )
        assert same_state(r1, r2)


def reference_trajectory(arm: Arm, start: np.ndarray, end: np.ndarray, n: int) -> np.ndarray:
    """The gripper path in numpy: interpolated base angle and elevations, then cos and sin."""
    q0 = arm.inverse_kinematics(start)
    q1 = arm.inverse_kinematics(end)
    ends = np.array(
        [
            (q0[0], q0[1], q0[1] + q0[2], q0[1] + q0[2] + q0[3]),
            (q1[0], q1[1], q1[1] + q1[2], q1[1] + q1[2] + q1[3]),
        ]
    )
    weights = np.empty((n, 2))
    weights[:, 1] = np.arange(n) / (n - 1)
    np.subtract(1.0, weights[:, 1], out=weights[:, 0])
    angles = weights @ ends
    cos, sin = np.cos(angles), np.sin(angles)
    links = np.array([arm.geometry.upper_arm, arm.geometry.forearm, arm.geometry.hand])
    radius = cos[:, 1:] @ links
    out = np.empty((n, 3))
    np.multiply(radius, cos[:, 0], out=out[:, 0])
    np.multiply(radius, sin[:, 0], out=out[:, 1])
    np.add(sin[:, 1:] @ links, arm.geometry.base_height, out=out[:, 2])
    return out


def reference_solve(arm: Arm, x: float, y: float, z: float) -> tuple[float, ...]:
    """The inverse kinematics in plain Python, with the builtins min and max."""
    g = arm.geometry
    lo, hi, a, b = g.joint_low, g.joint_high, g.upper_arm, g.forearm
    base = math.atan2(y, x)
    if base < lo[0] or base > hi[0]:
        past_high = (base - hi[0]) % (2 * math.pi)
        before_low = (lo[0] - base) % (2 * math.pi)
        base = hi[0] if past_high <= before_low else lo[0]
    radius = math.hypot(x, y)
    rise = z + (g.hand - g.base_height)
    reach_min, reach_max = float(arm.record["reach_min"][0]), float(arm.record["reach_max"][0])
    distance = min(max(math.hypot(radius, rise), reach_min), reach_max)
    elevation = math.atan2(rise, radius)
    cos_elbow = min(max((distance * distance - (a * a + b * b)) / (2 * a * b), -1.0), 1.0)
    elbow = -math.acos(cos_elbow)
    lift = math.atan2(b * math.sin(-elbow), a + b * cos_elbow)
    floor_rise = g.min_height + g.hand - g.base_height
    floor = math.asin(min(max(floor_rise / distance, -1.0), 1.0))
    e_low = max(-math.pi / 2, lo[1] - lift, HAND_PITCH - hi[3] - lift - elbow, floor)
    e_high = min(math.pi / 2, hi[1] - lift, HAND_PITCH - lo[3] - lift - elbow)
    elevation = min(max(elevation, e_low), e_high)
    shoulder = elevation + lift
    wrist_pitch = HAND_PITCH - shoulder - elbow
    return (
        min(max(base, lo[0]), hi[0]),
        min(max(shoulder, lo[1]), hi[1]),
        min(max(elbow, lo[2]), hi[2]),
        min(max(wrist_pitch, lo[3]), hi[3]),
        min(max(0.0, lo[4]), hi[4]),
    )


def test_inverse_kinematics_equals_the_python_reference():
    rng = np.random.default_rng(3)
    cloud = np.concatenate(
        [
            rng.uniform(-0.6, 0.6, (4000, 3)),
            rng.normal(0.0, 5.0, (500, 3)),
            rng.uniform(-1e-9, 1e-9, (200, 3)),
            [[0.0, 0.0, 0.0], [-0.3, 0.0, 0.2], [-0.3, -0.0, 0.2], [-0.3, 1e-17, 0.2]],
        ]
    )
    for x, y, z in cloud.tolist():
        np.testing.assert_allclose(
            ARM.inverse_kinematics([x, y, z]), reference_solve(ARM, x, y, z), rtol=0, atol=1e-12
        )


@pytest.mark.parametrize("n", [2, 3, 50, 100])
def test_trajectory_equals_the_reference(n):
    cloud = points(np.random.default_rng(n), 400)
    for start, end in zip(cloud[::2], cloud[1::2], strict=True):
        np.testing.assert_allclose(
            ARM.trajectory(start, end, n), reference_trajectory(ARM, start, end, n), atol=1e-12
        )


@pytest.mark.parametrize("noise", NOISES, ids=repr)
def test_execute_equals_noise_then_trajectory(noise):
    b = body(noise, 11)
    for seed in range(40):
        r1, r2 = twins(seed)
        action = points(np.random.default_rng(seed + 5), 2).ravel()
        targets = noise.perturb(action.reshape(2, 3), ANCHOR, r2, role="execution")
        np.testing.assert_array_equal(
            b.execute(action, r1), ARM.trajectory(targets[0], targets[1], T), strict=True
        )
        assert same_state(r1, r2)


@pytest.mark.parametrize("noise", NOISES, ids=repr)
@pytest.mark.parametrize("shape", [(T, 3), (3,), (2, T, 3)])
def test_observe_equals_camera_noise_clip_cast(noise, shape):
    b, its_camera = body(noise, 13), camera(13)
    for seed in range(20):
        r1, r2 = twins(seed)
        world = points(np.random.default_rng(seed + 9), math.prod(shape) // 3).reshape(shape)
        anchor = ANCHOR.moved(its_camera.rotation, its_camera.translation)
        seen = noise.perturb(its_camera.to_camera(world), anchor, r2, role="observation")
        expected = np.clip(seen, -OBSERVATION_BOUND, OBSERVATION_BOUND).astype(np.float32)
        np.testing.assert_array_equal(b.observe(world, r1), expected, strict=True)
        assert same_state(r1, r2)


@pytest.mark.parametrize("noise", NOISES, ids=repr)
def test_perform_is_execute_then_observe(noise):
    actor, observer = body(noise, 21), body(Noise(0.1, noise.mode), 22)
    for seed in range(40):
        r1, r2 = twins(seed)
        action = points(np.random.default_rng(seed + 3), 2).ravel()
        trajectory, observation = actor.perform(action, observer, r1)
        expected = actor.execute(action, r2)
        np.testing.assert_array_equal(trajectory, expected, strict=True)
        np.testing.assert_array_equal(observation, observer.observe(expected, r2), strict=True)
        assert same_state(r1, r2)


def test_execute_and_observe_uses_the_body_stream():
    b, twin = body(Noise(), 5), body(Noise(), 5)
    action = points(np.random.default_rng(1), 2).ravel()
    expected = twin.observe(twin.execute(action))
    np.testing.assert_array_equal(b.execute_and_observe(action), expected, strict=True)
    assert same_state(b.rng, twin.rng)


def test_forward_kinematics_equals_the_numpy_formula():
    rng = np.random.default_rng(8)
    q = rng.uniform(-3.0, 3.0, (7, 11, 5))
    e = np.cumsum(q[..., 1:4], axis=-1)
    links = np.array([ARM.geometry.upper_arm, ARM.geometry.forearm, ARM.geometry.hand])
    radius = np.cos(e) @ links
    height = np.sin(e) @ links + ARM.geometry.base_height
    expected = np.stack([radius * np.cos(q[..., 0]), radius * np.sin(q[..., 0]), height], -1)
    np.testing.assert_allclose(ARM.forward_kinematics(q), expected, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(ARM.link_points(q[0, 0])[-1], ARM.forward_kinematics(q[0, 0]))


def test_camera_kernels_are_the_rigid_transform_and_its_inverse():
    camera = Camera.random(np.random.default_rng(4))
    world = np.random.default_rng(5).uniform(-1.0, 1.0, (3, 10, 3))
    seen = camera.to_camera(world)
    np.testing.assert_allclose(seen, world @ camera.rotation.T + camera.translation, atol=1e-15)
    np.testing.assert_allclose(camera.to_world(seen), world, atol=1e-15)


# Plays one fused turn and each of its parts, so that every kernel of the body is compiled (or
# loaded from numba's cache), from the package copy on PYTHONPATH.
_PLAY = """
import numpy as np, os, imitation_env
from imitation_env.body import Body
from imitation_env.noise import Noise
from imitation_env.robot import Arm
from imitation_env.vision import Camera

assert imitation_env.__file__.startswith(os.environ["PACKAGE_COPY"]), imitation_env.__file__
body = Body(Arm(), Camera.random(np.random.default_rng(0)), 5, Noise(), Noise(), True,
            np.random.default_rng(1))
action = body.random_action()[:6]
body.perform(action, body, np.random.default_rng(2))
body.observe(body.execute(action))
"""
# perturb is inlined into execute and observe: its code is cached in theirs, it has no entry.
FUSED_KERNELS = ("execute", "observe", "perform")


def _play_and_read_the_cache(
    copy: Path, cache: Path, script: str, module: str, kernels
) -> dict[str, dict[str, str]]:
    """Run ``script`` on the package copy; return each of ``module``'s ``kernels``' cache files
    (name: digest)."""
    env = {**os.environ, "PYTHONPATH": str(copy), "PACKAGE_COPY": str(copy),
           "NUMBA_CACHE_DIR": str(cache), "NUMBA_NUM_THREADS": "1"}  # fmt: skip
    env.pop("NUMBA_DISABLE_JIT", None)
    subprocess.run([sys.executable, "-c", script], env=env, cwd=copy, check=True)
    files: dict[str, dict[str, str]] = {kernel: {} for kernel in kernels}
    for path in cache.rglob(f"{module}.*"):  # MODULE._kernels.locals.NAME-LINE.py311[.k].nb[ic]
        for kernel in kernels:
            if f".{kernel}-" in path.name:
                files[kernel][path.name] = hashlib.sha256(path.read_bytes()).hexdigest()
    return files


def _copy_packages(destination: Path, *packages: str) -> Path:
    for name in packages:
        shutil.copytree(
            Path(imitation_env.__file__).parents[1] / name,
            destination / name,
            ignore=shutil.ignore_patterns("__pycache__"),
        )
    return destination


def _check_cache(copy: Path, cache: Path, script: str, module: str, kernels, called) -> None:
    # The kernels' cache is made, loaded (not made again) by a second process, and made again
    # after a change of each module in ``called`` (paths in the copy).
    first = _play_and_read_the_cache(copy, cache, script, module, kernels)
    assert all(first[kernel] for kernel in kernels), {k: list(v) for k, v in first.items()}
    assert _play_and_read_the_cache(copy, cache, script, module, kernels) == first  # loaded
    before = first
    for path in called:
        with (copy / path).open("a") as source:
            source.write("\n# a change of the source, not of the code\n")
        after = _play_and_read_the_cache(copy, cache, script, module, kernels)
        for kernel in kernels:
            assert after[kernel] != before[kernel], f"{path} changed, {kernel} was not recompiled"
        before = after


@pytest.mark.slow
def test_the_fused_kernels_cache_is_reused_and_follows_the_called_modules(tmp_path):
    """numba's cache of the body's kernels: reused by a second process, renewed when a module changes.

    numba keys a cached kernel on its own file only, so the body's kernels (which inline the
    kernels of noise, robot and vision) must be recompiled when one of those modules changes; and
    their key must be the same in every process, or every process would compile them again.
    """
    copy = _copy_packages(tmp_path / "copy", "imitation_env")
    called = [f"imitation_env/{module}.py" for module in ("noise", "robot", "vision")]
    _check_cache(copy, tmp_path / "cache", _PLAY, "body", FUSED_KERNELS, called)


# Measures the CV of two agents twice, the second time after a few categories moved, so that the
# pair update's kernels run (compiled, or loaded from numba's cache).
_MEASURE = """
import numpy as np, os, baselines
from baselines.agents.random_policy import random_category_sets
from baselines.reproduction.metrics import CategoryVariance, TrajectoryDistance
from imitation_env.robot import Arm

assert baselines.__file__.startswith(os.environ["PACKAGE_COPY"]), baselines.__file__
a, b = random_category_sets([6, 5], np.random.default_rng(0), Arm())
tracker = CategoryVariance(TrajectoryDistance(Arm(), 8))
tracker([a, b])
b[1] += 1e-3
tracker([np.concatenate([a, b[:1] + 2e-3]), b])
"""
PAIR_KERNELS = ("carried", "refine", "updated")


@pytest.mark.slow
def test_the_category_variance_kernels_cache_is_reused_and_follows_dtw(tmp_path):
    """The same for the category variance's pair update, which inlines dtw's search kernel."""
    copy = _copy_packages(tmp_path / "copy", "imitation_env", "baselines")
    _check_cache(
        copy, tmp_path / "cache", _MEASURE, "metrics", PAIR_KERNELS, ["imitation_env/dtw.py"]
    )


# Steps two copies of the vector game with the discrimination reward and intents, and reads their
# state, so that every kernel of its loop is compiled (or loaded from numba's cache).
_VECTOR = """
import numpy as np, os, imitation_env
from imitation_env import imitation_game_v0

assert imitation_env.__file__.startswith(os.environ["PACKAGE_COPY"]), imitation_env.__file__
env = imitation_game_v0.vector_env(2, num_samples=5, reward="discrimination", intents=2,
                                   num_games=2)
env.reset(seed=0)
for _ in range(10):
    env.step(np.random.default_rng(0).uniform(-1, 1, (2, 2, 7)))
env.state()
"""
# start_game is inlined into step and start: its code is cached in theirs, it has no entry.
LOCKSTEP_KERNELS = (
    "first_not_finite", "over", "actor", "observe", "step_borrowed", "step", "start",
    "states_borrowed", "states",
)  # fmt: skip


@pytest.mark.slow
def test_the_vector_envs_kernels_follow_the_modules_they_call(tmp_path):
    """The vector env's loop inlines the verdict's kernels (motions), the encodings (flat), the
    borrowing of its arrays (borrow) and the windows' prefetches (prefetch): a change of any must
    compile every kernel of the loop again, or the old code would run."""
    copy = _copy_packages(tmp_path / "copy", "imitation_env")
    called = [f"imitation_env/{module}.py" for module in ("motions", "flat", "borrow", "prefetch")]
    _check_cache(copy, tmp_path / "cache", _VECTOR, "lockstep", LOCKSTEP_KERNELS, called)


def _kernel_factories() -> list[tuple[str, str, str, bool]]:
    """Every njit kernel built inside a function of the package that takes the cache key
    (``source`` or ``sources``): (file, factory, kernel, whether the kernel reads the key)."""
    import ast

    found = []
    for path in sorted(Path(imitation_env.__file__).parent.rglob("*.py")):
        for factory in ast.walk(ast.parse(path.read_text())):
            if not isinstance(factory, ast.FunctionDef) or not factory.args.args:
                continue
            key = factory.args.args[0].arg
            if key not in ("source", "sources"):
                continue
            for kernel in factory.body:
                if isinstance(kernel, ast.FunctionDef) and any(
                    "njit" in ast.unparse(d) for d in kernel.decorator_list
                ):
                    names = {n.id for n in ast.walk(kernel) if isinstance(n, ast.Name)}
                    found.append((path.name, factory.name, kernel.name, key in names))
    return found


def test_every_kernel_built_under_a_cache_key_reads_it():
    # numba keys a cached kernel on its own file and closure: one whose closure lacks the digest
    # survives a change of the modules it calls (the rule of imitation_env.kernel_cache).
    kernels = _kernel_factories()
    assert {(file, factory) for file, factory, _, _ in kernels} >= {
        ("body.py", "_kernels"), ("lockstep.py", "_kernels"), ("motions.py", "_verdict_kernels")
    }  # fmt: skip
    assert [k for k in kernels if not k[3]] == []


def test_the_source_digest_covers_every_module_in_order_and_refuses_a_built_in():
    from imitation_env import noise, robot
    from imitation_env.kernel_cache import source_digest

    both = Path(noise.__file__).read_bytes() + Path(robot.__file__).read_bytes()
    assert source_digest(noise, robot) == hashlib.sha256(both).hexdigest()
    assert source_digest(robot, noise) != source_digest(noise, robot)
    assert source_digest(noise) != source_digest(noise, robot)
    with pytest.raises(ValueError, match="source file"):
        source_digest(noise, sys)
    with pytest.raises(ValueError, match="at least one"):
        source_digest()


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda b: b.execute(np.zeros(5)), "shape"),
        (lambda b: b.execute([0.0, 0.1, 0.2, 0.0, 0.1, np.nan]), "finite"),
        (lambda b: b.execute(["a"] * 6), "numeric"),
        (lambda b: b.execute(np.zeros(6), rng=object()), "Generator"),
        (lambda b: b.observe(np.zeros((T, 2))), r"\(\.\.\., 3\)"),
        (lambda b: b.observe(np.full((T, 3), np.inf)), "finite"),
        (lambda b: b.observe(np.zeros((T, 3)), rng=1), "Generator"),
        (lambda b: b.execute_and_observe(np.zeros(7)), "shape"),
        (lambda b: b.execute_and_observe(np.array([0.1, 0.0, 0.2, np.inf, 0.0, 0.2])), "finite"),
        (lambda b: b.perform(np.zeros(6), observer=object()), "observer must be a Body"),
        (lambda b: b.perform(np.zeros(6), b, rng="seed"), "Generator"),
    ],
)
def test_body_refuses_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call(body(Noise(), 0))
