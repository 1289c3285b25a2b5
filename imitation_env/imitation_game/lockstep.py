"""The vector env's compiled loop: every copy of the game stepped, started and read out at once.

:mod:`imitation_env.imitation_game.vector` holds the arrays of N copies and calls these kernels
over them; each kernel loops over the copies and, for each, calls the very kernels the per-copy
game calls (the arm's execution and the camera's view, DTW, the discrimination verdict and bits,
the flat codec, the pairing and the global state), so copy ``i`` computes what ``parallel_env``
computes, with the same operations.

* :func:`game_scalars`: the settings of the game as the kernels read them (one int64 array).
* ``first_not_finite(actions)``: the flat index (copy * A + agent) of the first seat whose action
  is not finite, or -1.
* ``step(first, stop, scratch, queries, padded, diagonals, ...)``, ``start(copies, ...)``,
  ``states(...)``: one step of copies ``first`` to ``stop - 1`` (``scratch``: the verdict's, and
  the three arrays of :func:`imitation_env.dtw.buffers` ``(T, T)``, the DTWs', each one per
  concurrent call), a new
  episode of the ``copies`` named, and every copy's global state (their arguments: the vector
  env's arrays, in the order :class:`~imitation_env.imitation_game.vector.ImitationGameVectorEnv`
  passes them). ``step`` releases the GIL, so that threads can step disjoint ranges at once.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from imitation_env import body, borrow, dtw, flat, motions, noise, prefetch, robot, seeding, vision
from imitation_env.body import ACTION_SIZE, perform_kernel
from imitation_env.borrow import borrowed
from imitation_env.dtw import squared_distance_in
from imitation_env.flat import denormalise_into, encode_any_into
from imitation_env.imitation_game import kernels
from imitation_env.imitation_game.kernels import pair_of, state_into
from imitation_env.kernel_cache import source_digest
from imitation_env.motions import discrimination_bits, judge_kernel, warm_kernel
from imitation_env.protocol import VERDICT_INDEX, Phase
from imitation_env.seeding import pcg64_integer_below, pcg64_random_into
from imitation_env.vision import OBSERVATION_BOUND, to_camera_into, to_world_into

__all__ = ["REWARDS", "first_not_finite", "game_scalars", "start", "states", "step"]


def game_scalars(
    num_agents: int,
    num_games: int,
    step_limit: int,
    max_cycles: int | None,
    feedback: bool,
    reward: str,
    fixed_pairing: bool,
    action_frame: bool,
    intents: int,
    placed: bool,
) -> np.ndarray:
    """Return the game's settings as the kernels read them: an int64 array (``max_cycles`` None
    is 0; ``reward`` its index in :data:`REWARDS`; ``placed``: the bases are not the world frame,
    the ``"facing"`` layout)."""
    return np.array(
        [
            num_agents, num_games, step_limit, 0 if max_cycles is None else max_cycles, feedback,
            REWARDS.index(reward), fixed_pairing, action_frame, intents, placed,
        ],
        dtype=np.int64,
    )  # fmt: skip


REWARDS = ("verdict", "similarity", "discrimination")
"""The rewards the kernels compute; a reward's code is its index here."""
_VERDICT, _SIMILARITY, _DISCRIMINATION = (
    REWARDS.index(r) for r in ("verdict", "similarity", "discrimination")
)

# the game's scalars as the kernels read them: one int64 array (game_scalars)
(
    _NUM_AGENTS, _NUM_GAMES, _STEP_LIMIT, _MAX_CYCLES, _FEEDBACK, _REWARD, _FIXED, _ACTION_FRAME,
    _INTENTS, _PLACED,
) = range(10)  # fmt: skip
# the flags of each copy's game: whether its record holds a motion, a demonstration, an imitation
_HAS_MOTION, _HAS_DEMONSTRATION, _HAS_IMITATION = range(3)

_DEMONSTRATE, _IMITATE, _JUDGE, _FEEDBACK_PHASE = (
    int(Phase.DEMONSTRATE),
    int(Phase.IMITATE),
    int(Phase.JUDGE),
    int(Phase.FEEDBACK),
)


def _kernels(sources: str):
    """The vector env's kernels; ``sources`` only keys numba's cache (see
    :mod:`imitation_env.kernel_cache`: they inline the kernels of the modules it digests, and
    those modules' own)."""

    @numba.njit(cache=True)
    def first_not_finite(actions):
        # The flat index (copy * A + agent) of the first seat whose action is not finite, or -1.
        # Never true: it puts the called modules' digest into the cache key. Every kernel here
        # tests it: a kernel whose closure lacks it would be loaded from numba's cache after a
        # change of a module it inlines (or calls: a callee's cached code is linked in), and run
        # the old code.
        if sources == "":
            return -1
        for i in range(actions.shape[0]):
            for a in range(actions.shape[1]):
                for k in range(actions.shape[2]):
                    if not np.isfinite(actions[i, a, k]):
                        return i * actions.shape[1] + a
        return -1

    # The per-copy helpers take numbers, not arrays: numba counts the references of every array
    # argument (an atomic increment and decrement per call), which per copy-step cost more than
    # the helpers' work (benchmarks/bench_vector.py).

    @numba.njit(cache=True)
    def over(games, steps, num_games, step_limit):
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return False
        return games >= num_games or steps >= step_limit

    @numba.njit(cache=True)
    def actor(phase, initiator, imitator):
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return 0
        if phase in (_DEMONSTRATE, _JUDGE):
            return initiator
        return imitator

    @numba.njit(cache=True, inline="always")
    def start_game(i, rng, intent_rng, intent, initiator, imitator, phase, success, has, scalars,
                   pair):  # fmt: skip
        # A new game of copy i: its pair (two doubles from its stream unless fixed), its intent
        # (from the intents' stream, with intents > 0), DEMONSTRATE.
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return
        if scalars[_FIXED]:
            initiator[i], imitator[i] = 0, 1
        else:
            pcg64_random_into(rng[i], pair)
            initiator[i], imitator[i] = pair_of(pair[0], pair[1], scalars[_NUM_AGENTS])
        if scalars[_INTENTS] > 0:
            intent[i] = pcg64_integer_below(intent_rng[i], scalars[_INTENTS])
        phase[i] = _DEMONSTRATE
        success[i] = -1
        has[i, :] = False

    @numba.njit(cache=True)
    def observe(copies, scalars, phase, initiator, imitator, success, intent, games, steps, motion,
                o1, o2, rotation, translation, base_rotation, base_translation, low, span, active,
                acting, obs):  # fmt: skip
        # Every seat's observation of the listed copies into obs; their acting seats into active
        # and acting. One call for many copies: its arrays are counted once, not once per copy.
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return
        num_agents = scalars[_NUM_AGENTS]
        action_frame = scalars[_ACTION_FRAME] != 0
        size = obs.shape[2]
        num_samples = o1.shape[1]
        points = np.empty((num_samples, 3))
        world = np.empty((num_samples, 3))
        idle = np.empty(size, dtype=obs.dtype)  # an idle seat's observation, the same for all
        encode_any_into(0, 0, world, motion[0], True, low, span, action_frame, idle)
        for i in copies:
            who = -1
            if not _over(games[i], steps[i], scalars[_NUM_GAMES], scalars[_STEP_LIMIT]):
                who = _actor(phase[i], initiator[i], imitator[i])
            acting[i] = who
            for a in range(num_agents):
                active[i, a] = a == who
                if a != who:
                    for k in range(size):
                        obs[i, a, k] = idle[k]
                    continue
                p = phase[i]
                verdict = 0
                seen = world
                if p in (_IMITATE, _JUDGE):
                    observed = o1 if p == _IMITATE else o2
                    for t in range(num_samples):
                        for d in range(3):
                            points[t, d] = np.float64(observed[i, t, d])
                    if action_frame:  # camera -> world -> this agent's base (Body.to_action_frame)
                        to_world_into(rotation[i, a], translation[i, a], points, world)
                        if scalars[_PLACED]:
                            to_world_into(base_rotation[a], base_translation[a], world, world)
                    else:
                        seen = points
                elif p == _FEEDBACK_PHASE:
                    verdict = 2 if success[i] == 1 else 1
                encode_any_into(
                    p, verdict, seen, motion[i], True, low, span, action_frame, obs[i, a]
                )
                if p == _DEMONSTRATE and scalars[_INTENTS] > 0:  # the intent's one-hot, last
                    obs[i, a, size - scalars[_INTENTS] + intent[i]] = 1.0

    @numba.njit(cache=True)
    def step_borrowed(first, stop, window_scratch, queries, padded, diagonals, actions, scalars,
                      weight, threshold, windows, window_lengths, window_adjacency, window_states,
                      ground_truth, bits, rng,
                      intent_rng, intent, phase, initiator, imitator, success, last_success,
                      games, steps, has, motion, demonstration, imitation, o1, o2, distance, arm,
                      execution, rotation, translation, seen_noise, view_rotation,
                      view_translation, base_rotation, base_translation, low, span, box_low,
                      box_high, rewards, ended, ended_game, ended_initiator, ended_imitator,
                      ended_success, ended_distance, ended_intent, ended_ground_truth, ended_bits,
                      done, active, acting, obs):  # fmt: skip
        # step's work for copies first..stop-1, its arrays borrowed. A call touches only those
        # copies' rows and its own window_scratch and DTW buffers, so calls over disjoint ranges
        # may run at once.
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return
        num_samples = demonstration.shape[1]
        draws = np.empty(ACTION_SIZE + 3 * num_samples)
        pair = np.empty(2)
        action = np.empty(ACTION_SIZE + 1)
        num_games, step_limit = scalars[_NUM_GAMES], scalars[_STEP_LIMIT]
        held = (queries, padded, diagonals)  # no DTW of the loop makes an array
        for i in range(first, stop):
            # The next copy's window, if it judges at this step: a window is seldom in the caches
            # (there are N A of them), and its first reads would wait for memory.
            if scalars[_REWARD] == _DISCRIMINATION and i + 1 < stop and phase[i + 1] == _IMITATE:
                nxt = initiator[i + 1]
                warm_kernel(windows[i + 1, nxt], window_lengths[i + 1, nxt],
                            window_adjacency[i + 1, nxt], window_states[i + 1, nxt])  # fmt: skip
            rewards[i, :] = 0.0
            ended[i] = False
            init, imit = initiator[i], imitator[i]
            p = phase[i]
            who = _actor(p, init, imit)
            denormalise_into(actions[i, who], low, span, box_low, box_high, action)
            steps[i] += 1
            finished = False
            if p in (_DEMONSTRATE, _IMITATE):
                # the acting seat executes, the other player observes: one call site, one copy of
                # the kernel in the compiled loop
                observer = imit if p == _DEMONSTRATE else init
                executed = demonstration if p == _DEMONSTRATE else imitation
                observed = o1 if p == _DEMONSTRATE else o2
                pcg64_random_into(rng[i], draws)
                # base -> camera: the observer's camera itself when the bases are the world
                if scalars[_PLACED]:
                    seen_rotation = view_rotation[i, who, observer]
                    seen_translation = view_translation[i, who, observer]
                else:
                    seen_rotation = rotation[i, observer]
                    seen_translation = translation[i, observer]
                perform_kernel(
                    arm, execution, action[:ACTION_SIZE], seen_rotation, seen_translation,
                    seen_noise[i, observer], OBSERVATION_BOUND, draws, executed[i], observed[i],
                )  # fmt: skip
                if scalars[_PLACED]:  # executed in the performer's base frame: to the world's
                    to_camera_into(base_rotation[who], base_translation[who], executed[i],
                                   executed[i])  # fmt: skip
            if p == _DEMONSTRATE:
                motion[i, :] = action[:ACTION_SIZE]
                has[i, _HAS_MOTION] = True
                has[i, _HAS_DEMONSTRATION] = True
                phase[i] = _IMITATE
            elif p == _IMITATE:
                has[i, _HAS_IMITATION] = True
                if scalars[_REWARD] == _DISCRIMINATION:  # the initiator's window judges
                    _, judged, repeated, categories, squared = judge_kernel(
                        windows[i, init], window_lengths[i, init], window_adjacency[i, init],
                        window_states[i, init], window_scratch, held, demonstration[i],
                        imitation[i], threshold,
                    )  # fmt: skip
                    distance[i] = math.sqrt(squared)  # the judge's D(d, m): no second DTW
                    ground_truth[i] = judged
                    bits[i] = discrimination_bits(judged, repeated, categories)
                    rewards[i, init] = rewards[i, imit] = bits[i]
                else:
                    distance[i] = math.sqrt(
                        squared_distance_in(demonstration[i], imitation[i], held)
                    )
                    if scalars[_REWARD] == _SIMILARITY:
                        rewards[i, init] = rewards[i, imit] = -distance[i]
                phase[i] = _JUDGE
            elif p == _JUDGE:
                judged = action[VERDICT_INDEX] > 0
                success[i] = 1 if judged else 0
                if scalars[_REWARD] == _VERDICT:
                    rewards[i, init] = rewards[i, imit] = 1.0 if judged else 0.0
                if scalars[_FEEDBACK]:
                    phase[i] = _FEEDBACK_PHASE
                else:
                    finished = True
            else:  # FEEDBACK: the imitator has observed the verdict; its action is ignored
                finished = True
            if finished:
                ended[i] = True
                ended_game[i] = games[i]
                ended_initiator[i], ended_imitator[i] = init, imit
                ended_success[i] = success[i] == 1
                ended_distance[i] = distance[i]
                ended_intent[i] = intent[i]
                ended_ground_truth[i] = ground_truth[i]
                ended_bits[i] = bits[i]
                if weight != 0.0:  # the similarity shaping, at the step that ends the game
                    rewards[i, init] -= weight * distance[i]
                    rewards[i, imit] -= weight * distance[i]
                last_success[i] = success[i]
                games[i] += 1
                if _over(games[i], steps[i], num_games, step_limit):
                    phase[i] = 0  # IDLE
                else:
                    _start_game(
                        i, rng, intent_rng, intent, initiator, imitator, phase, success, has,
                        scalars, pair,
                    )  # fmt: skip
            done[i] = _over(games[i], steps[i], num_games, step_limit)
        _observe(
            np.arange(first, stop), scalars, phase, initiator, imitator, success, intent,
            games, steps, motion, o1, o2, rotation, translation, base_rotation, base_translation,
            low, span, active, acting, obs,
        )  # fmt: skip

    @numba.njit(cache=True, nogil=True)
    def step(*arguments):
        # One step of copies first..stop-1 (the parallel env's step, copy by copy), then their
        # observations. Its arrays borrowed (imitation_env.borrow): the loop's views of them are
        # not counted. Without the GIL: the vector env's threads step disjoint ranges at once.
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return
        _step_borrowed(*borrowed(arguments))

    @numba.njit(cache=True)
    def start(copies, scalars, rng, intent_rng, intent, phase, initiator, imitator, success,
              last_success, games,
              steps, has, motion, o1, o2, rotation, translation, base_rotation, base_translation,
              low, span, active, acting, obs):  # fmt: skip
        # The first game of the listed copies (their cameras and streams already drawn).
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return
        pair = np.empty(2)
        for i in copies:
            games[i] = 0
            steps[i] = 0
            last_success[i] = -1
            motion[i, :] = 0.0
            _start_game(
                i, rng, intent_rng, intent, initiator, imitator, phase, success, has, scalars,
                pair,
            )  # fmt: skip
        _observe(
            copies, scalars, phase, initiator, imitator, success, intent, games, steps, motion,
            o1, o2, rotation, translation, base_rotation, base_translation, low, span, active,
            acting, obs,
        )  # fmt: skip

    @numba.njit(cache=True)
    def states(*arguments):
        # Every copy's global state into the last argument, out (N, S); the arrays borrowed, as
        # in step.
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return
        _states_borrowed(*borrowed(arguments))

    @numba.njit(cache=True)
    def states_borrowed(scalars, phase, initiator, imitator, success, last_success, games,
                        steps, has, motion, demonstration, imitation, low, span,
                        out):  # fmt: skip
        # states' work, its arrays borrowed.
        if sources == "":  # never true: the cache key (first_not_finite says why)
            return
        for i in range(out.shape[0]):
            verdict = 0
            judged = success[i] if success[i] >= 0 else last_success[i]
            if judged >= 0:
                verdict = 2 if judged == 1 else 1
            idle = _over(games[i], steps[i], scalars[_NUM_GAMES], scalars[_STEP_LIMIT])
            p = 0 if idle else phase[i]
            state_into(
                p, initiator[i], imitator[i], scalars[_NUM_AGENTS], verdict, games[i],
                scalars[_NUM_GAMES], steps[i], scalars[_MAX_CYCLES], motion[i],
                has[i, _HAS_MOTION], demonstration[i], has[i, _HAS_DEMONSTRATION], imitation[i],
                has[i, _HAS_IMITATION], low, span, out[i],
            )  # fmt: skip

    return (
        first_not_finite, over, actor, start_game, observe, step_borrowed, step, start,
        states_borrowed, states,
    )  # fmt: skip


(
    first_not_finite,
    _over,
    _actor,
    _start_game,
    _observe,
    _step_borrowed,
    step,
    start,
    _states_borrowed,
    states,
) = _kernels(
    source_digest(
        body, borrow, noise, robot, vision, dtw, flat, kernels, motions, prefetch, seeding
    )
)
