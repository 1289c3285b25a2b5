"""The vector env (``imitation_game_v0.vector_env``) is N parallel envs, bit for bit.

Every copy is compared with its own ``parallel_env(obs_type="flat", action_type="normalized")``
stepped with the same actions: observations, rewards, terminations, truncations, game-end infos and
the global state, over whole episodes and across the automatic reset into the next one. Then: a
copy does not depend on N nor on the other copies, refused calls change nothing, the helpers for
the acting seats, and no memory growth.
"""

from __future__ import annotations

import gc
import pickle
import tracemalloc
from typing import Any

import numpy as np
import pytest

from imitation_env import imitation_game_v0, seeding

_NO_MASK: dict[str, Any] = {}


def _parallel(kwargs: dict[str, Any]) -> imitation_game_v0.parallel_env:
    return imitation_game_v0.parallel_env(obs_type="flat", action_type="normalized", **kwargs)


def _stacked(per_agent: dict[str, Any], agents: list[str]) -> np.ndarray:
    return np.stack([np.asarray(per_agent[agent]) for agent in agents])


def _assert_game_info(infos: dict[str, Any], i: int, expected: dict[str, Any], agents) -> None:
    if not expected:
        assert not infos.get("_game", np.zeros(i + 1, dtype=bool))[i]
        return
    optional = {"intent", "ground_truth", "bits"}
    assert set(expected) - optional == {"game", "initiator", "imitator", "success", "distance"}
    for key in optional:
        assert (key in infos) == (key in expected)
    for key in expected:
        assert infos[f"_{key}"][i]
    got = {
        **({"intent": int(infos["intent"][i])} if "intent" in expected else {}),
        **({"ground_truth": bool(infos["ground_truth"][i])} if "ground_truth" in expected else {}),
        **({"bits": float(infos["bits"][i])} if "bits" in expected else {}),
        "game": int(infos["game"][i]),
        "initiator": agents[int(infos["initiator"][i])],
        "imitator": agents[int(infos["imitator"][i])],
        "success": bool(infos["success"][i]),
        "distance": float(infos["distance"][i]),
    }
    assert got == expected
    assert np.float64(infos["distance"][i]).tobytes() == np.float64(expected["distance"]).tobytes()


def _play_against_parallel(
    num_envs: int,
    kwargs: dict[str, Any],
    seed: int,
    steps: int,
    action_seed: int = 0,
    motions: int = 0,
    num_threads: int = 1,
) -> int:
    """Step a vector env (of ``num_threads``) and ``num_envs`` parallel envs with the same random
    actions (``motions > 0``: each action one of that many, so that motions repeat); assert every
    output equal. Return how many episodes ended (auto-resets checked)."""
    vector = imitation_game_v0.vector_env(num_envs=num_envs, num_threads=num_threads, **kwargs)
    envs = [_parallel(kwargs) for _ in range(num_envs)]
    agents = envs[0].possible_agents
    obs, infos = vector.reset(seed=seed)
    assert infos == {}
    assert obs.dtype == np.float32
    assert obs.shape == vector.observation_space.shape
    state = vector.state()
    for i, env in enumerate(envs):
        expected, _ = env.reset(seed=seed + i)
        assert np.array_equal(obs[i], _stacked(expected, agents))
        assert np.array_equal(state[i], env.state())
    rng = np.random.default_rng(action_seed)
    repertoire = rng.uniform(-1, 1, (max(motions, 1), 7))
    resets = 0
    for step in range(steps):
        # beyond the box (clipped) half the time; float32 and float64 alternately
        actions = rng.uniform(-1.2, 1.2, (num_envs, len(agents), 7))
        if motions:
            actions = repertoire[rng.integers(motions, size=(num_envs, len(agents)))]
        if step % 2:
            actions = actions.astype(np.float32)
        active = vector.active
        assert active.sum(axis=1).tolist() == [1] * num_envs
        assert np.array_equal(active, obs[:, :, 0] == 0)  # the acting seat's phase is not IDLE
        obs, rewards, terminations, truncations, infos = vector.step(actions)
        if step == steps // 2:
            vector.close()  # ends the threads; the next step starts them again
        assert rewards.dtype == np.float64
        assert obs.dtype == np.float32
        state = vector.state()
        for i, env in enumerate(envs):
            o, r, te, tr, info = env.step({a: actions[i, k] for k, a in enumerate(agents)})
            ended = bool(infos.get("_final_obs", np.zeros(num_envs, dtype=bool))[i])
            assert np.array_equal(rewards[i], _stacked(r, agents))
            assert terminations[i].tolist() == [te[a] for a in agents]
            assert truncations[i].tolist() == [tr[a] for a in agents]
            assert ended == all(tr.values())
            if ended:
                resets += 1
                assert np.array_equal(infos["final_obs"][i], _stacked(o, agents))
                _assert_game_info(infos["final_info"], i, info[agents[0]], agents)
                _assert_game_info(infos, i, {}, agents)
                o, _ = env.reset(seed=None)  # the per-copy env's stream continues
            else:
                _assert_game_info(infos, i, info[agents[0]], agents)
            assert np.array_equal(obs[i], _stacked(o, agents)), (step, i)
            assert np.array_equal(state[i], env.state()), (step, i)
    return resets


CONFIGS = [
    pytest.param({"num_samples": 10, "num_games": 3}, id="2-agents-T10"),
    pytest.param(
        {"num_agents": 5, "num_samples": 50, "num_games": 4, "feedback": False},
        id="5-agents-T50-no-feedback",
    ),
    pytest.param(
        {"num_agents": 5, "num_samples": 10, "num_games": 5, "calibrated": False},
        id="uncalibrated-camera-frame",
    ),
    pytest.param(
        {"num_samples": 10, "num_games": 3, "calibrated": True, "frame": "camera"},
        id="calibrated-camera-frame",
    ),
    pytest.param(
        {"num_samples": 50, "num_games": 2, "pairing": "fixed", "reward": "similarity"},
        id="fixed-similarity-T50",
    ),
    pytest.param(
        {"num_samples": 10, "num_games": 4, "execution_noise": 0.0, "observation_noise": 0.0},
        id="no-noise",
    ),
    pytest.param(
        {"num_agents": 3, "num_samples": 10, "num_games": 50, "max_cycles": 7},
        id="max-cycles-inside-a-game",
    ),
    pytest.param(
        {"num_samples": 10, "num_games": 3, "noise_mode": "range", "execution_noise": 0.2},
        id="range-noise",
    ),
    pytest.param({"num_samples": 10, "num_games": 3, "intents": 4}, id="intents"),
    pytest.param(
        {"num_agents": 3, "num_samples": 10, "num_games": 4, "layout": "facing"},
        id="facing-calibrated",
    ),
    pytest.param(
        {"num_samples": 10, "num_games": 3, "layout": "facing", "calibrated": False},
        id="facing-uncalibrated",
    ),
    pytest.param(
        {"num_samples": 10, "num_games": 3, "layout": "facing", "noise_mode": "stereo"},
        id="facing-stereo",
    ),
    pytest.param(
        {"num_agents": 3, "num_samples": 10, "num_games": 4, "intents": 1, "feedback": False},
        id="one-intent",
    ),
]


@pytest.mark.parametrize("kwargs", CONFIGS)
@pytest.mark.parametrize("seed", [0, 41])
def test_every_copy_is_its_parallel_env_bit_for_bit(kwargs: dict[str, Any], seed: int) -> None:
    resets = _play_against_parallel(3, kwargs, seed, steps=30, action_seed=seed)
    assert resets >= 3  # every copy went through an automatic reset into its next episode


@pytest.mark.parametrize(
    "kwargs",
    [
        pytest.param({"num_samples": 10, "num_games": 40}, id="2-agents-T10"),
        pytest.param(
            {"num_agents": 5, "num_samples": 50, "num_games": 12, "feedback": False},
            id="5-agents-T50",
        ),
        pytest.param(
            {
                "num_samples": 10,
                "num_games": 30,
                "similarity": 2.0,
                "similarity_end": 0.5,
                "similarity_horizon": 100,
                "intents": 2,
            },
            id="shaping-annealed-intents",
        ),
        pytest.param(
            {"num_samples": 10, "num_games": 25, "execution_noise": 0.0, "similarity": 1.0},
            id="no-noise-shaping",
        ),
        pytest.param(
            {"num_samples": 10, "num_games": 20, "discrimination_window": 5}, id="window-5"
        ),
        pytest.param({"num_samples": 10, "num_games": 40, "layout": "facing"}, id="facing"),
    ],
)
def test_the_discrimination_reward_is_its_parallel_envs_bit_for_bit(kwargs) -> None:
    # Three motions per seat, so that demonstrations repeat: windows fill, categories form, bits
    # are earned; long enough (> 32 games) for a window to wrap round, then auto-reset.
    kwargs = {**kwargs, "reward": "discrimination"}
    steps = 4 * kwargs["num_games"] + 12
    assert _play_against_parallel(2, kwargs, 3, steps=steps, motions=3) >= 2


@pytest.mark.parametrize(
    ("num_envs", "num_threads", "kwargs"),
    [
        pytest.param(5, 2, {"num_samples": 10, "num_games": 36}, id="5-copies-2-threads"),
        pytest.param(
            7, 3, {"num_samples": 10, "num_games": 36, "layout": "facing"}, id="facing-3-threads"
        ),
        pytest.param(
            4, 4, {"num_agents": 3, "num_samples": 10, "num_games": 34, "intents": 2},
            id="a-thread-a-copy",
        ),
    ],
)  # fmt: skip
def test_threads_step_every_copy_as_its_parallel_env(num_envs, num_threads, kwargs) -> None:
    # The discrimination reward with repeated motions, past a window's wrap and an auto-reset:
    # the verdict's scratch is a thread's own, the windows a copy's.
    kwargs = {**kwargs, "reward": "discrimination"}
    steps = 4 * kwargs["num_games"] + 8
    resets = _play_against_parallel(num_envs, kwargs, 6, steps, motions=3, num_threads=num_threads)
    assert resets >= num_envs


def test_the_number_of_threads_changes_no_value() -> None:
    kwargs = {"num_samples": 10, "num_games": 20, "reward": "discrimination"}
    rng = np.random.default_rng(8)
    actions = rng.uniform(-1, 1, (100, 64, 2, 7))
    runs = []
    for num_threads in (1, 2, 5):
        vector = imitation_game_v0.vector_env(num_envs=64, num_threads=num_threads, **kwargs)
        assert vector.num_threads == num_threads
        outputs = [vector.reset(seed=3)[0]]
        for step_actions in actions:
            obs, rewards, _, truncations, infos = vector.step(step_actions)
            outputs += [obs, rewards, truncations, vector.state()]
            outputs += [infos[key] for key in sorted(infos) if key != "final_info"]
        vector.close()
        runs.append(outputs)
    assert sum(bool(np.any(o)) for o in runs[0]) > 100  # the outputs hold something
    for other in runs[1:]:
        assert len(other) == len(runs[0])
        for mine, theirs in zip(runs[0], other, strict=True):
            assert mine.dtype == theirs.dtype
            assert np.array_equal(mine, theirs)


def test_a_threaded_env_pickles_and_its_copy_plays_on_alike() -> None:
    vector = imitation_game_v0.vector_env(num_envs=4, num_threads=2, num_samples=10)
    vector.reset(seed=1)
    rng = np.random.default_rng(2)
    vector.step(rng.uniform(-1, 1, (4, 2, 7)))  # the threads are running
    twin = pickle.loads(pickle.dumps(vector))
    assert twin.num_threads == 2
    for _ in range(12):
        actions = rng.uniform(-1, 1, (4, 2, 7))
        for mine, theirs in zip(vector.step(actions)[:4], twin.step(actions)[:4], strict=True):
            assert np.array_equal(mine, theirs)


def test_a_copy_does_not_depend_on_the_batch() -> None:
    kwargs = {"num_samples": 10, "num_games": 3, "num_agents": 3}
    rng = np.random.default_rng(5)
    steps = [rng.uniform(-1, 1, (7, 3, 7)) for _ in range(25)]
    big = imitation_game_v0.vector_env(num_envs=7, **kwargs)
    small = imitation_game_v0.vector_env(num_envs=2, **kwargs)
    big_obs, _ = big.reset(seed=[9, 3, 11, 4, 5, 6, 8])
    small_obs, _ = small.reset(seed=[4, 6])
    for actions in steps:
        assert np.array_equal(big_obs[[3, 5]], small_obs)
        assert np.array_equal(big.state()[[3, 5]], small.state())
        big_obs, big_rewards, *_ = big.step(actions)
        small_obs, small_rewards, *_ = small.step(actions[[3, 5]])
        assert np.array_equal(big_rewards[[3, 5]], small_rewards)
    single = imitation_game_v0.vector_env(num_envs=1, **kwargs)
    obs, _ = single.reset(seed=11)
    again, _ = big.reset(seed=9)  # copy 2 gets 9 + 2
    assert np.array_equal(obs[0], again[2])


def test_reset_seeds_follow_gymnasiums_rule() -> None:
    vector = imitation_game_v0.vector_env(num_envs=3, num_samples=10)
    by_int, _ = vector.reset(seed=10)
    by_list, _ = vector.reset(seed=[10, 11, 12])
    assert np.array_equal(by_int, by_list)
    continued, _ = vector.reset()  # each copy continues its stream: new cameras, new pairs
    env = _parallel({"num_samples": 10})
    env.reset(seed=11)
    expected, _ = env.reset()
    assert np.array_equal(continued[1], _stacked(expected, env.possible_agents))


def _snapshot(vector) -> tuple:
    obs = vector.acting(np.arange(vector.num_envs * vector.num_agents).reshape(vector.num_envs, -1))
    return vector.state().tobytes(), vector.active.tobytes(), obs.tobytes()


@pytest.mark.parametrize(
    ("actions", "error", "match"),
    [
        (np.zeros((3, 2, 6)), ValueError, r"shape must be \(3, 2, 7\)"),
        (np.zeros((2, 2, 7)), ValueError, "shape"),
        (np.zeros((3, 2, 7), dtype=bool), ValueError, "dtype must be numeric"),
        (np.zeros((3, 2, 7), dtype=complex), ValueError, "dtype must be numeric"),
        ([[[0.0] * 7] * 2, [[0.0] * 6] * 2], ValueError, "not an array|shape"),
        ("zeros", ValueError, "dtype must be numeric"),
    ],
)
def test_bad_actions_are_refused_and_change_nothing(actions, error, match) -> None:
    vector = imitation_game_v0.vector_env(num_envs=3, num_samples=10)
    vector.reset(seed=0)
    before = _snapshot(vector)
    with pytest.raises(error, match=match):
        vector.step(actions)
    assert _snapshot(vector) == before


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("idle", [False, True])
def test_a_non_finite_action_names_the_copy_and_agent_and_changes_nothing(bad, idle) -> None:
    kwargs = {"num_samples": 10, "num_games": 2}
    vector = imitation_game_v0.vector_env(num_envs=3, **kwargs)
    twin = imitation_game_v0.vector_env(num_envs=3, **kwargs)
    vector.reset(seed=4)
    twin.reset(seed=4)
    actions = np.zeros((3, 2, 7), dtype=np.float32)
    vector.step(actions)
    twin.step(actions)
    seat = int(vector.acting_agent[2]) ^ int(idle)
    bad_actions = actions.copy()
    bad_actions[2, seat, 4] = bad
    before = _snapshot(vector)
    phase = "IDLE" if idle else "IMITATE"
    with pytest.raises(ValueError, match=f"copy 2, agent_{seat} in phase {phase}: contains NaN"):
        vector.step(bad_actions)
    assert _snapshot(vector) == before
    for _ in range(8):  # no stream was drawn: the refused step left the future unchanged
        step, twin_step = vector.step(actions), twin.step(actions)
        for mine, theirs in zip(step[:4], twin_step[:4], strict=True):
            assert np.array_equal(mine, theirs)


@pytest.mark.parametrize(
    ("seed", "error"),
    [(-1, ValueError), (True, TypeError), (1.5, TypeError), ("3", TypeError),
     ([1, 2], ValueError), ([1, 2, -3], ValueError), ([1, 2, 2.0], TypeError)],
)  # fmt: skip
def test_bad_seeds_are_refused_and_change_nothing(seed, error) -> None:
    vector = imitation_game_v0.vector_env(num_envs=3, num_samples=10)
    vector.reset(seed=0)
    before = _snapshot(vector)
    with pytest.raises(error):
        vector.reset(seed=seed)
    assert _snapshot(vector) == before
    with pytest.raises(TypeError, match="options"):
        vector.reset(seed=1, options=[1])
    assert _snapshot(vector) == before


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"num_envs": 0}, ValueError, "num_envs"),
        ({"num_envs": 2.0}, TypeError, "num_envs"),
        ({"num_envs": True}, TypeError, "num_envs"),
        ({"num_envs": 2, "num_threads": 0}, ValueError, "num_threads"),
        ({"num_envs": 2, "num_threads": 3}, ValueError, "num_threads"),
        ({"num_envs": 2, "num_threads": 1.0}, TypeError, "num_threads"),
        ({"num_envs": 2, "num_threads": True}, TypeError, "num_threads"),
        ({"num_envs": 2, "obs_type": "dict"}, ValueError, "obs_type"),
        ({"num_envs": 2, "action_type": "metres"}, ValueError, "action_type"),
        ({"num_envs": 2, "similarity": 0.5}, ValueError, "similarity"),
        ({"num_envs": 2, "num_agents": 1}, ValueError, "num_agents"),
        ({"num_envs": 2, "render_mode": "human"}, TypeError, "unknown argument"),
    ],
)
def test_bad_settings_are_refused(kwargs, error, match) -> None:
    with pytest.raises(error, match=match):
        imitation_game_v0.vector_env(**kwargs)


def test_nothing_runs_before_reset() -> None:
    vector = imitation_game_v0.vector_env(num_envs=2, num_samples=10)
    for call in (lambda: vector.step(np.zeros((2, 2, 7))), vector.state):
        with pytest.raises(RuntimeError, match="reset"):
            call()


def test_spaces_and_acting_seats() -> None:
    vector = imitation_game_v0.vector_env(num_envs=4, num_agents=3, num_samples=10, num_games=2)
    env = _parallel({"num_agents": 3, "num_samples": 10})
    assert vector.single_observation_space == env.observation_space("agent_0")
    assert vector.single_action_space == env.action_space("agent_0")
    assert vector.observation_space.shape == (4, 3, 14 + 30)
    assert vector.action_space.shape == (4, 3, 7)
    assert vector.state_space.shape == (4, *env.state_space.shape)
    assert (vector.num_envs, vector.num_agents) == (4, 3)
    assert vector.possible_agents == env.possible_agents
    obs, _ = vector.reset(seed=1)
    assert vector.observation_space.contains(obs)
    rng = np.random.default_rng(0)
    for _ in range(12):
        active = vector.active
        seats = vector.acting_agent
        assert active.sum(axis=1).tolist() == [1] * 4
        assert np.array_equal(np.argmax(active, axis=1), seats)
        acting_obs = vector.acting(obs)
        assert np.array_equal(acting_obs, obs[np.arange(4), seats])
        assert np.all(acting_obs[:, 0] == 0.0)  # the acting seat is never IDLE
        assert np.all(np.delete(obs.reshape(12, -1), seats + 3 * np.arange(4), axis=0)[:, 0] == 1)
        chosen = rng.uniform(-1, 1, (4, 7)).astype(np.float32)
        full = vector.scatter(chosen)
        assert full.shape == (4, 3, 7)
        assert full.dtype == np.float32
        assert np.array_equal(full[np.arange(4), seats], chosen)
        assert np.count_nonzero(full.sum(axis=2)) <= 4
        obs, *_ = vector.step(full)
    with pytest.raises(ValueError, match="shape"):
        vector.scatter(np.zeros((4, 6)))


def test_step_acting_is_the_step_seen_through_the_seat_that_acted() -> None:
    # num_games=2 of 4 steps (no feedback): both copies end their episode at the 8th step
    settings = {"num_agents": 3, "num_samples": 10, "num_games": 2, "reward": "discrimination"}
    acting, full = (imitation_game_v0.vector_env(num_envs=2, **settings) for _ in range(2))
    acting.reset(seed=3)
    obs, _ = full.reset(seed=3)
    rng = np.random.default_rng(1)
    rows = np.arange(2)
    for t in range(10):
        seat = full.acting_agent
        chosen = rng.uniform(-1, 1, (2, 7))
        step = acting.step_acting(chosen)
        obs, rewards, _, truncations, infos = full.step(full.scatter(chosen))
        assert step.seat.tolist() == seat.tolist()
        np.testing.assert_array_equal(step.obs, obs[rows, full.acting_agent])
        np.testing.assert_array_equal(step.reward, rewards[rows, seat])
        assert step.done.tolist() == truncations[:, 0].tolist() == [t == 7] * 2
        expected = infos["final_obs"][rows, seat] if t == 7 else step.obs
        np.testing.assert_array_equal(step.next_obs, expected)
        assert step.infos.keys() == infos.keys()
    with pytest.raises(ValueError, match="shape"):
        acting.step_acting(np.zeros((2, 3, 7)))


def test_only_the_facing_layout_keeps_a_map_per_pair_of_agents() -> None:
    # The shared layout's observers see through their cameras: nothing of size N A^2.
    kwargs = {"num_envs": 64, "num_agents": 300, "num_samples": 10}
    tracemalloc.start()
    try:
        imitation_game_v0.vector_env(**kwargs)
        shared = tracemalloc.get_traced_memory()[1]
        tracemalloc.reset_peak()
        imitation_game_v0.vector_env(**kwargs, layout="facing")
        facing = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    pairs = 64 * 300 * 300 * 12 * 8  # bytes of the facing layout's maps
    assert shared < pairs / 10 < facing


@pytest.mark.parametrize(
    ("steps", "num_games"),
    [
        pytest.param(10_000, 100, id="10k-steps-some-resets"),
        pytest.param(100_000, 10_000, id="100k-steps", marks=pytest.mark.slow),
    ],
)
def test_no_memory_growth_over_many_steps(steps: int, num_games: int) -> None:
    vector = imitation_game_v0.vector_env(num_envs=4, num_samples=10, num_games=num_games)
    vector.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, 4, 2, 7)).astype(np.float32)
    # Warm up past the first automatic reset (an episode is 4 steps a game, the copies in
    # lockstep): compiled, caches filled, every path a reset takes run once.
    for k in range(4 * num_games + 1000):
        vector.step(actions[k % 64])
    # Traced from the start of one half of the steps to the end of the other: what the first half
    # keeps once (some 25 KB of scipy's and numpy's caches, as many after 10^4 steps as after
    # 4 x 10^4) is not growth; a leak per step or per episode grows in the second half too.
    tracemalloc.start()
    try:
        for k in range(steps // 2):
            vector.step(actions[k % 64])
        gc.collect()
        first = tracemalloc.take_snapshot()
        for k in range(steps // 2, steps):
            vector.step(actions[k % 64])
        gc.collect()  # the cycles a reset leaves (scipy's, the bodies') are garbage, not growth
        grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(first, "filename"))
    finally:
        tracemalloc.stop()
    assert grown < 32 * 1024  # bytes: no per-step nor per-episode leak


def test_the_pcg64_kernel_matches_numpy_for_many_seeds_and_lengths() -> None:
    # The rows of one (N, 4) state array, as the vector env keeps them, each advanced alone.
    entropy = np.random.SeedSequence(20261223)
    seeds = [int(s) for s in entropy.generate_state(200, dtype=np.uint64)]
    lengths = np.random.default_rng(0).integers(0, 400, len(seeds))
    generators = [np.random.default_rng(s) for s in seeds]
    words = np.zeros((len(seeds), seeding.PCG64_WORDS), dtype=np.uint64)
    for row, rng in enumerate(generators):
        seeding.pcg64_state(rng, words[row])
    for _ in range(3):
        for row, (rng, length) in enumerate(zip(generators, lengths, strict=True)):
            drawn = np.empty(int(length))
            seeding.pcg64_random_into(words[row], drawn)
            assert np.array_equal(drawn, rng.random(int(length)))
    for row, rng in enumerate(generators):
        copy = np.random.default_rng(0)
        seeding.set_pcg64_state(copy, words[row])
        assert copy.bit_generator.state == rng.bit_generator.state


FINAL = {"num_agents": 2, "num_samples": 10, "num_games": 2}


def test_the_final_state_is_the_parallel_envs_last_state() -> None:
    game = imitation_game_v0.vector_env(1, **FINAL)
    penv = imitation_game_v0.parallel_env(obs_type="flat", action_type="normalized", **FINAL)
    game.reset(seed=3)
    penv.reset(seed=3)
    action = np.zeros(7, dtype=np.float32)
    for _ in range(8):
        _, _, _, _, infos = game.step(np.tile(action, (1, 2, 1)))
        penv.step(dict.fromkeys(penv.agents, action))
    np.testing.assert_array_equal(infos["final_state"][0], penv.state())
    assert infos["_final_obs"].tolist() == [True]
