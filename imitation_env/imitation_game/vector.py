"""N copies of the imitation game stepped in lockstep by compiled kernels: the vectorised game.

| Import        | ``from imitation_env import imitation_game_v0``                        |
|---------------|------------------------------------------------------------------------|
| Make          | ``imitation_game_v0.vector_env(num_envs=N, num_threads=1, **kwargs)``  |
| Class         | :class:`ImitationGameVectorEnv`                                        |
| Observations  | ``(N, A, 14 + 3 T + M)`` float32 (A agents, M ``intents``)             |
| Actions       | ``(N, A, 7)`` float32 or float64, normalised                           |
| Rewards       | ``(N, A)`` float64                                                     |
| State         | ``(N, 15 + 2 A + 6 T)`` float32                                        |

Description
-----------
``vector_env(num_envs=N, **kwargs)`` behaves as N copies of
``imitation_game_v0.parallel_env(obs_type="flat", action_type="normalized", **kwargs)``, every copy
stepped at every step, in one compiled loop over the copies (numba,
:mod:`imitation_env.imitation_game.lockstep`) that calls the very kernels the per-copy game calls:
the arm's execution and the camera's view (:data:`imitation_env.body.perform_kernel`, through the
base's placement in the ``"facing"`` layout, :meth:`imitation_env.body.Body.view_of`), the DTW
distance (:func:`imitation_env.dtw.squared_distance_in`, the kernel under
:func:`imitation_env.dtw.distance`, with buffers each thread keeps), the discrimination verdict
(:data:`imitation_env.motions.judge_kernel`), the action decoding and the observation encoding
(:mod:`imitation_env.flat`'s kernels), the pairing and the global state
(:mod:`imitation_env.imitation_game.kernels`). Each copy's game stream is numpy's PCG64
``Generator``; during an episode the game only draws uniform doubles, which the loop draws from the
same 128-bit state (:func:`imitation_env.seeding.pcg64_random_into`); a reset draws the cameras and
the bodies' streams in Python with the game's own code (``Game.draw_poses``, the draws of
``Game.draw_bodies``), and takes each camera's noise and views from the body's own functions
(:func:`imitation_env.body.observation_noise_vector`, :func:`~imitation_env.body.view_of_base`).

So copy ``i`` reset with seed ``s`` gives bit for bit what ``parallel_env(...).reset(seed=s)`` and
the same actions give (observations, rewards, terminations, truncations, the game-end infos),
whatever N and whatever the other copies do, also across its automatic resets (a copy resets with
``seed=None``: its stream continues, as the per-copy env's does). ``tests/test_vector_env.py``
checks it.

The keyword arguments are :class:`~imitation_env.imitation_game.config.GameConfig`'s fields but
``obs_type`` and ``action_type``, which can only be ``"flat"`` and ``"normalized"``; with
``intents=M`` the observations end with the intent's M components, each copy's intents drawn by the
kernels from its intents' stream (``core.intent_stream(seed)``, as the per-copy game
draws them, numpy's ``Generator.integers``: :func:`imitation_env.seeding.pcg64_integer_below`).
``reward="discrimination"`` keeps, per copy and agent, the arrays of one
:class:`~imitation_env.motions.RecentDemonstrations` window and judges with its kernel
(:data:`imitation_env.motions.judge_kernel`): N x A x 2 (W + 1) x T x 3 float64 of trajectories
(W = 32; 32 MB at N = 1024, A = 2, T = 10). ``layout="facing"`` keeps a rigid map (12 float64)
per copy and ordered pair of agents: N x A^2 of them. The similarity shaping's weight is that of
the env's step counted since construction, as the per-copy env counts its steps over every reset.
No rendering.

``num_threads=k`` (default 1) steps the copies in k threads at once, each over its own range of
about N / k copies: the compiled loop releases the GIL, and a range reads and writes only its own
copies' arrays (and its own scratch of the verdict). So every value is the same for every k; only
the time a step takes changes, and only the step is threaded (the resets, the state and the checks
of the actions run in the calling thread). With too few copies a thread the hand-off outweighs the
work and a step takes longer (``benchmarks/bench_vector.py --threads`` times N = 64, 256 and 1024).
``close()`` ends the threads; a pickled or copied env starts its own.

API (Gymnasium's vector conventions, with an agent axis)
--------------------------------------------------------
* ``reset(seed=None, options=None) -> (obs, infos)``: ``seed`` an int ``s`` (copy ``i`` gets
  ``s + i``, Gymnasium's rule), a sequence of N seeds (an int or None each), or None (every copy
  continues its stream; a never-seeded copy starts from fresh entropy). ``infos`` is ``{}``.
* ``step(actions) -> (obs, rewards, terminations, truncations, infos)``: ``actions`` (N, A, 7), one
  normalised action per seat (``Box(-1, 1)``; a finite value outside is clipped; only the acting
  seat's is read, the others' must still be finite). ``rewards`` (N, A) float64,
  ``terminations`` and ``truncations`` (N, A) bool (a copy's agents are truncated together after
  ``num_games`` games or ``max_cycles`` steps; nothing terminates).
* Automatic reset in the same step (Gymnasium's ``AutoresetMode.SAME_STEP``): a copy whose episode
  ended at this step is reset inside it; ``obs`` holds its new first observation,
  ``infos["final_obs"]`` (N, A, D) its last one, with the mask ``infos["_final_obs"]`` (N,),
  ``infos["final_state"]`` (N, S) its last ``state()`` (zeros for the other copies), and
  ``infos["final_info"]`` the game-end infos of its last step (a dict as below), with the mask
  ``infos["_final_info"]``. These keys are present only at a step where some copy ended.
* Game-end infos, as the per-copy env gives them at the step that ends a game, as arrays (N,) with a
  mask each (Gymnasium's ``_add_info`` layout): ``infos["game"]`` (int64, the game's index),
  ``infos["initiator"]`` and ``infos["imitator"]`` (int64: agent ``k`` is
  ``possible_agents[k]``), ``infos["success"]`` (bool), ``infos["distance"]`` (float64), with
  ``intents`` ``infos["intent"]`` (int64), and ``infos["_game"]``, ``infos["_initiator"]``, ...
  (bool (N,): which copies ended a game); with ``reward="discrimination"`` also
  ``infos["ground_truth"]`` (bool) and ``infos["bits"]`` (float64). Present
  only at a step where some copy ended a game; a copy reset at this step has them in
  ``final_info`` instead (its top-level info is its reset's, empty), as Gymnasium does.
* ``active`` (N, A) bool: which seat acts at the next step of each copy (exactly one per copy);
  ``acting_agent`` (N,) int64, its index. ``acting(x)`` gathers the acting seats' rows of any
  (N, A, ...) array (``acting(obs)``: (N, D)); ``scatter(actions)`` turns the acting seats'
  actions (N, 7) into the (N, A, 7) array ``step`` takes (idle seats get zeros, which the game
  ignores): a shared-parameter learner computes only the acting seats.
  ``step_acting(actions)`` steps with the acting seats' (N, 7) actions and returns the step as
  the acting seats' stream (:class:`ActingStep`: each copy's next observation, the acting seat's
  reward, done, the transition's next observation, the seat, the infos).
* ``state() -> (N, S)`` float32: each copy's ``parallel_env.state()``.
* ``single_observation_space``, ``single_action_space`` (one seat's ``Box``), ``observation_space``
  (N, A, D), ``action_space`` (N, A, 7) (batched ``Box``), ``state_space``, ``num_envs``,
  ``num_agents``, ``possible_agents``, ``config`` (the :class:`GameConfig` of every copy).

Bad input is refused as the per-copy envs refuse it, and a refused call changes nothing (no copy
advances, no stream draws): ``num_envs`` not an integer in ``[1, MAX_NUM_ENVS]``,
``num_threads`` not one in ``[1, min(num_envs, MAX_NUM_THREADS)]``, or a bad setting
(``TypeError``/``ValueError`` naming it); a seed that is not an integer >= 0, or a sequence of the
wrong length; actions that are not a real array (bool, complex, object: ``ValueError``), of the
wrong shape, or holding NaN or infinity (``ValueError`` naming the copy, the agent and its phase);
``step`` before ``reset`` (``RuntimeError``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any, ClassVar, NamedTuple

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding as gym_seeding

from imitation_env import checks, dtw, motions, seeding
from imitation_env.body import ACTION_SIZE, observation_noise_vector, set_up, view_of_base
from imitation_env.imitation_game import lockstep
from imitation_env.imitation_game.config import GameConfig, checked_seed
from imitation_env.imitation_game.core import Game, intent_stream
from imitation_env.protocol import Phase

__all__ = [
    "MAX_NUM_ENVS",
    "MAX_NUM_THREADS",
    "SEATS",
    "ActingStep",
    "ImitationGameVectorEnv",
    "vector_env",
]

MAX_NUM_ENVS = 1 << 20
"""The most copies one vector env holds."""

MAX_NUM_THREADS = 256
"""The most threads one vector env steps its copies with."""

SEATS = ("every", "acting")
"""The two views of a step: every seat's (:meth:`ImitationGameVectorEnv.step`) or the acting
seats' stream (:meth:`ImitationGameVectorEnv.step_acting`), as the batched adapters name them."""

_DISCRIMINATION_KEYS = ("ground_truth", "bits")
_FIXED_MODES = {"obs_type": "flat", "action_type": "normalized"}
_INFO_KEYS = ("game", "initiator", "imitator", "success", "distance", "intent", "ground_truth",
              "bits")  # fmt: skip


class ActingStep(NamedTuple):
    """One step of the acting-seat stream (:meth:`ImitationGameVectorEnv.step_acting`), per copy."""

    obs: np.ndarray
    """(N, D) float32: the observation of the seat that acts at the next step (for a copy whose
    episode ended at this step, its new episode's first)."""
    reward: np.ndarray
    """(N,) float64: the reward the seat that acted earned at this step."""
    done: np.ndarray
    """(N,) bool: the copy's episode ended at this step (a truncation)."""
    next_obs: np.ndarray
    """(N, D) float32: the transition's next observation: ``obs``, or for a copy whose episode
    ended, the last observation of the seat that acted (its terminal observation)."""
    seat: np.ndarray
    """(N,) int64: the index of the seat that acted."""
    infos: dict[str, Any]
    """The step's infos, as :meth:`ImitationGameVectorEnv.step` gives them."""


class ImitationGameVectorEnv:
    """``num_envs`` copies of the flat, normalised parallel game, stepped together.

    The specification is this module's docstring (:mod:`imitation_env.imitation_game.vector`).
    """

    metadata: ClassVar[dict[str, Any]] = {"name": "imitation_game_v0", "autoreset_mode": "SameStep"}

    def __init__(self, num_envs: int, num_threads: int = 1, **kwargs: Any) -> None:
        num_envs = checks.integer("num_envs", num_envs, 1, MAX_NUM_ENVS)
        num_threads = checks.integer("num_threads", num_threads, 1, min(num_envs, MAX_NUM_THREADS))
        for name, value in _FIXED_MODES.items():
            if name in kwargs and kwargs[name] != value:
                raise ValueError(
                    f"the vector env is the flat game: {name} must be {value!r}, "
                    f"got {kwargs[name]!r}"
                )
        config = GameConfig.from_kwargs(**{**kwargs, **_FIXED_MODES})
        self.config = config
        self._shaped = config.similarity != 0.0 or config.similarity_end not in (None, 0.0)
        self.num_envs = num_envs
        self.num_threads = num_threads
        # Thread k steps copies bounds[k]..bounds[k + 1] - 1; the pool runs all but the first
        # range, made at the first threaded step (close() ends it).
        self._bounds = [k * num_envs // num_threads for k in range(num_threads + 1)]
        self._pool: ThreadPoolExecutor | None = None
        self._game = game = Game(config)  # the per-copy game: spaces, codec, how bodies are drawn
        self.num_agents = game.num_agents
        self.possible_agents = list(game.agents)
        self.num_samples = game.num_samples
        self.single_observation_space: spaces.Box = game.observation_space  # type: ignore[assignment]
        self.single_action_space: spaces.Box = game.action_space
        shape = (num_envs, self.num_agents)
        self.observation_space = _batched(self.single_observation_space, shape)
        self.action_space = _batched(self.single_action_space, shape)
        self._observation_size = int(self.single_observation_space.shape[0])
        placed = game.placed
        self._scalars = lockstep.game_scalars(
            game.num_agents, game.num_games, game.step_limit, game.max_cycles, game.feedback,
            config.reward, config.pairing == "fixed", game.frame == "action", game.intents,
            placed,
        )  # fmt: skip
        # The codec's boxes as tuples, not arrays: the loop passes them to its inlined kernels at
        # every copy-step, and numba counts an array's references at each pass, not a tuple's.
        self._low, self._span, self._box_low, self._box_high = (
            tuple(box)
            for box in game.codec.kernel_arguments()  # numpy scalars: dtypes kept
        )
        # Every body has the same arm and execution noise; the cameras differ (drawn at reset),
        # and with them the observation noise's vectors, anchored in each camera's frame.
        self._set_ups = [
            set_up(game.arm, placement, game.execution_noise) for placement in game.placements
        ]
        self._arm, self._execution = game.arm.record, self._set_ups[0].execution
        n, a, t = num_envs, self.num_agents, self.num_samples
        # One stream per copy: the Generator Python draws the resets from, and its state as the
        # kernels advance it (the Generator is brought up to date before each reset's draws).
        self._generators = [gym_seeding.np_random(None)[0] for _ in range(n)]
        self._rng = np.zeros((n, seeding.PCG64_WORDS), dtype=np.uint64)
        # The intents' streams (intents > 0): drawn only by the kernels, seeded at reset.
        self._intent_rng = np.zeros((n, seeding.PCG64_WORDS), dtype=np.uint64)
        if game.intents:
            for i in range(n):
                seeding.pcg64_state(np.random.default_rng(), self._intent_rng[i])
        self._intent = np.zeros(n, dtype=np.int64)
        # The discrimination reward's windows: one RecentDemonstrations' arrays per (copy, agent)
        # (a ring of W + 1 slots, each trajectory twice); empty arrays for the other rewards.
        windowed = self._windowed = config.reward == "discrimination"
        self._threshold = 0.0 if game.motion_threshold is None else float(game.motion_threshold)
        (
            self._windows, self._window_lengths, self._window_adjacency, self._window_states,
            scratch,
        ) = motions.window_arrays(
            config.discrimination_window, t, (n, a) if windowed else (0, 0)
        )  # fmt: skip
        self._window_scratch = np.stack([scratch] * num_threads)  # one per thread
        # The DTWs' buffers of the game's distance and of the verdict (dtw.buffers), one per thread.
        self._held = tuple(np.stack([b] * num_threads) for b in dtw.buffers(t, t))
        self._ground_truth = np.zeros(n, dtype=np.bool_)
        self._bits = np.zeros(n)
        self._lifetime_steps = 0  # the shaping's weights are those of the steps since construction
        self._rotation = np.zeros((n, a, 3, 3))  # every agent's camera (world -> camera)
        self._translation = np.zeros((n, a, 3))
        # What the arm of agent p executes, seen by agent o's camera: base p -> camera o
        # (Body.view_of), at [copy, p, o], when the bases stand apart (else the cameras serve:
        # no N A^2 arrays); and every base's placement (base -> world).
        pairs = (n, a, a) if placed else (0, 0, 0)
        self._view_rotation = np.zeros((*pairs, 3, 3))
        self._view_translation = np.zeros((*pairs, 3))
        self._base_rotation = np.stack([p.base.rotation for p in game.placements])
        self._base_translation = np.stack([p.base.translation for p in game.placements])
        self._seen_noise = np.zeros((n, a, self._execution.shape[0]))
        self._phase = np.zeros(n, dtype=np.int64)
        self._initiator = np.zeros(n, dtype=np.int64)
        self._imitator = np.zeros(n, dtype=np.int64)
        self._success = np.full(n, -1, dtype=np.int64)
        self._last_success = np.full(n, -1, dtype=np.int64)
        self._games = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._has = np.zeros((n, 3), dtype=np.bool_)
        self._motion = np.zeros((n, ACTION_SIZE))
        self._demonstration = np.zeros((n, t, 3))
        self._imitation = np.zeros((n, t, 3))
        self._o1 = np.zeros((n, t, 3), dtype=np.float32)
        self._o2 = np.zeros((n, t, 3), dtype=np.float32)
        self._distance = np.full(n, np.nan)
        self._active = np.zeros((n, a), dtype=np.bool_)
        self._acting = np.full(n, -1, dtype=np.int64)
        self._obs = np.zeros((n, a, self._observation_size), dtype=np.float32)
        self._started = False
        self._rows = np.arange(n)

    # -- spaces and readouts ---------------------------------------------------------------------

    @property
    def state_space(self) -> spaces.Box:
        """The batched ``Box`` of :meth:`state`: (N, S)."""
        return _batched(self._game.state_space, (self.num_envs,))

    @property
    def active(self) -> np.ndarray:
        """(N, A) bool: the seat of each copy that acts at the next step (a copy)."""
        return self._active.copy()

    @property
    def acting_agent(self) -> np.ndarray:
        """(N,) int64: the index of the seat of each copy that acts at the next step (a copy)."""
        return self._acting.copy()

    def acting(self, batch: Any) -> np.ndarray:
        """Return the acting seats' rows of ``batch`` (N, A, ...): (N, ...), e.g. ``acting(obs)``."""
        array = np.asarray(batch)
        if array.shape[:2] != (self.num_envs, self.num_agents):
            raise ValueError(
                f"batch must have shape ({self.num_envs}, {self.num_agents}, ...), "
                f"got {array.shape}"
            )
        self._require_reset("acting()")
        return array[self._rows, self._acting]

    def scatter(self, actions: Any) -> np.ndarray:
        """Return the (N, A, 7) actions of the acting seats' ``actions`` (N, 7); zeros elsewhere."""
        array = np.asarray(actions)
        size = ACTION_SIZE + 1
        if array.shape != (self.num_envs, size) or array.dtype.kind not in "fiu":
            raise ValueError(
                f"actions must be a real array of shape ({self.num_envs}, {size}), "
                f"got {array.dtype} {array.shape}"
            )
        self._require_reset("scatter()")
        dtype = array.dtype if array.dtype in (np.float32, np.float64) else np.float64
        out = np.zeros((self.num_envs, self.num_agents, size), dtype=dtype)
        out[self._rows, self._acting] = array
        return out

    def state(self) -> np.ndarray:
        """Return every copy's global state, (N, S) float32 (each ``parallel_env.state()``)."""
        self._require_reset("state()")
        out = np.empty((self.num_envs, *self._game.state_space.shape), dtype=np.float32)
        lockstep.states(
            self._scalars, self._phase, self._initiator, self._imitator, self._success,
            self._last_success, self._games, self._steps, self._has, self._motion,
            self._demonstration, self._imitation, self._low, self._span, out,
        )  # fmt: skip
        return out

    # -- episodes --------------------------------------------------------------------------------

    def reset(
        self, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every copy (see the module docstring for ``seed``); return ``(obs, {})``."""
        seeds = self._seeds(seed)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
        for i, copy_seed in enumerate(seeds):
            self._draw_copy(i, copy_seed)
        lockstep.start(self._rows, *self._start_arguments())
        self._started = True
        return self._obs.copy(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every copy with its seats' ``actions`` (N, A, 7); see the module docstring."""
        self._require_reset("step()")
        actions = self._checked_actions(actions)
        n, a = self.num_envs, self.num_agents
        rewards = np.zeros((n, a))
        ended = np.zeros(n, dtype=np.bool_)
        game = np.zeros(n, dtype=np.int64)
        initiator = np.zeros(n, dtype=np.int64)
        imitator = np.zeros(n, dtype=np.int64)
        success = np.zeros(n, dtype=np.bool_)
        distance = np.zeros(n)
        done = np.zeros(n, dtype=np.bool_)
        intent = np.zeros(n, dtype=np.int64)
        ground_truth = np.zeros(n, dtype=np.bool_)
        bits = np.zeros(n)
        config = self.config
        weight = config.similarity_weight(self._lifetime_steps) if self._shaped else 0.0
        obs = self._obs
        arguments = (
            actions, self._scalars, weight, self._threshold, self._windows,
            self._window_lengths, self._window_adjacency, self._window_states,
            self._ground_truth, self._bits, self._rng, self._intent_rng,
            self._intent, self._phase, self._initiator, self._imitator,
            self._success, self._last_success, self._games, self._steps, self._has, self._motion,
            self._demonstration, self._imitation, self._o1, self._o2, self._distance, self._arm,
            self._execution, self._rotation, self._translation, self._seen_noise,
            self._view_rotation, self._view_translation, self._base_rotation,
            self._base_translation, self._low, self._span, self._box_low, self._box_high,
            rewards, ended, game, initiator, imitator,
            success, distance, intent, ground_truth, bits, done, self._active, self._acting, obs,
        )  # fmt: skip
        self._step_copies(arguments)
        self._lifetime_steps += 1
        values = (game, initiator, imitator, success, distance, intent, ground_truth, bits)
        infos: dict[str, Any] = {}
        truncations = np.repeat(done[:, None], a, axis=1)
        terminations = np.zeros((n, a), dtype=np.bool_)
        if done.any():
            final_obs = np.zeros_like(obs)
            final_obs[done] = obs[done]
            final_state = np.zeros((n, *self._game.state_space.shape), dtype=np.float32)
            final_state[done] = self.state()[done]
            final_ended = ended & done
            final_info = (
                _game_infos(values, final_ended, self._game.intents, self._windowed)
                if final_ended.any()
                else {}
            )
            copies = np.flatnonzero(done)
            for i in copies:
                self._draw_copy(int(i), None)
            lockstep.start(copies, *self._start_arguments())
            infos["final_obs"], infos["_final_obs"] = final_obs, done
            infos["final_state"] = final_state
            infos["final_info"], infos["_final_info"] = final_info, done.copy()
            ended = ended & ~done
        if ended.any():
            infos.update(_game_infos(values, ended, self._game.intents, self._windowed))
        return obs.copy(), rewards, terminations, truncations, infos

    def step_acting(self, actions: Any) -> ActingStep:
        """Step every copy with its acting seat's ``actions`` (N, 7) (:meth:`scatter`); return the
        step as the acting seats' stream sees it (:class:`ActingStep`).

        The stream of copy ``i`` is its acting seats' turns in order, whoever plays them: each
        transition's reward is what the seat that acted earned at that step (in this game every
        reward of a step goes to both players of its game, the acting seat one of them), and its
        next observation is the next acting seat's. A shared-parameter learner over it computes
        no idle seat.
        """
        seat = self.acting_agent
        obs, rewards, _, truncations, infos = self.step(self.scatter(actions))
        done = truncations[:, 0].copy()
        acting = self.acting(obs)
        next_obs = acting
        if done.any():
            next_obs = np.where(done[:, None], infos["final_obs"][self._rows, seat], acting)
        return ActingStep(acting, rewards[self._rows, seat], done, next_obs, seat, infos)

    def __getstate__(self) -> dict[str, Any]:
        """What pickle and ``copy`` keep: everything but the threads (a copy starts its own)."""
        state = self.__dict__.copy()
        state["_pool"] = None
        return state

    def close(self) -> None:
        """End the threads of ``num_threads > 1`` (a later step starts them again); Gymnasium's
        API."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    # -- helpers ---------------------------------------------------------------------------------

    def _step_copies(self, arguments: tuple) -> None:
        """One step of every copy: the compiled loop over each thread's range of copies."""
        bounds, scratch, held = self._bounds, self._window_scratch, self._held
        if self.num_threads == 1:
            lockstep.step(0, self.num_envs, scratch[0], *(b[0] for b in held), *arguments)
            return
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.num_threads - 1, "imitation-game-vector")
        # Each range's copies and scratch are its own (lockstep.step), so the ranges' order
        # cannot change a value: the results are those of one thread.
        pending = [
            self._pool.submit(
                lockstep.step,
                bounds[k],
                bounds[k + 1],
                scratch[k],
                *(b[k] for b in held),
                *arguments,
            )
            for k in range(1, self.num_threads)
        ]
        lockstep.step(bounds[0], bounds[1], scratch[0], *(b[0] for b in held), *arguments)
        for future in pending:
            future.result()

    def _require_reset(self, what: str) -> None:
        if not self._started:
            raise RuntimeError(f"{what} called before reset(): call reset() first")

    def _seeds(self, seed: Any) -> list[int | None]:
        """Every copy's seed, checked before anything changes."""
        n = self.num_envs
        if seed is None:
            return [None] * n
        if checks.is_integer(seed):
            first = checked_seed(seed)
            assert first is not None
            return [first + i for i in range(n)]
        if isinstance(seed, str | bytes) or not isinstance(seed, Sequence | np.ndarray):
            raise TypeError(
                f"seed must be None, an integer >= 0 or a sequence of {n}, "
                f"got {type(seed).__name__}"
            )
        seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seed: need one seed per copy ({n}), got {len(seeds)}")
        return [checked_seed(s) for s in seeds]

    def _draw_copy(self, i: int, seed: int | None) -> None:
        """Draw copy ``i``'s cameras and body streams from its stream (reseeded by ``seed``)."""
        if seed is not None:
            self._generators[i] = gym_seeding.np_random(seed)[0]
            if self._game.intents:
                seeding.pcg64_state(intent_stream(seed), self._intent_rng[i])
        elif self._started:  # bring the Generator up to the kernels' draws
            seeding.set_pcg64_state(self._generators[i], self._rng[i])
        rng = self._generators[i]
        # The draws of the game's bodies (Game.draw_bodies), and of each what the kernels read
        # (Body.kernel_arguments, Body.view_of), without making the bodies: a reset of every copy
        # at once is Python's work, copy by copy.
        game = self._game
        for a, (rotation, translation, _) in enumerate(game.draw_poses(rng)):
            self._rotation[i, a] = rotation
            self._translation[i, a] = translation
            self._seen_noise[i, a] = observation_noise_vector(
                game.observation_noise, self._set_ups[a].head, rotation, translation
            )
            for p, performer in enumerate(game.placements if game.placed else ()):
                base = performer.base if self._set_ups[p].placed else None
                view = view_of_base(rotation, translation, base)
                self._view_rotation[i, p, a], self._view_translation[i, p, a] = view
        seeding.pcg64_state(rng, self._rng[i])
        if self._window_states.shape[0]:  # every initiator's window empty, as a new game's
            self._window_states[i] = 0
            self._window_lengths[i] = 0

    def _start_arguments(self) -> tuple:
        return (
            self._scalars, self._rng, self._intent_rng, self._intent, self._phase,
            self._initiator, self._imitator,
            self._success, self._last_success, self._games, self._steps, self._has, self._motion,
            self._o1, self._o2, self._rotation, self._translation, self._base_rotation,
            self._base_translation, self._low, self._span, self._active, self._acting, self._obs,
        )  # fmt: skip

    def _checked_actions(self, actions: Any) -> np.ndarray:
        """The actions as a C-contiguous float32 or float64 (N, A, 7) array, or ValueError."""
        shape = (self.num_envs, self.num_agents, ACTION_SIZE + 1)
        if not (isinstance(actions, np.ndarray) and actions.dtype in (np.float32, np.float64)):
            try:
                array = np.asarray(actions)
            except Exception as error:  # ragged lists and the like
                raise ValueError(f"actions: not an array ({error})") from None
            if array.dtype.kind not in "fiu":
                raise ValueError(
                    f"actions: dtype must be numeric (float or int), got {array.dtype}"
                )
            if array.shape != shape:
                raise ValueError(f"actions: shape must be {shape}, got {array.shape}")
            with np.errstate(over="ignore"):  # a longdouble beyond float64 becomes inf: refused
                actions = array.astype(np.float64)
        if actions.shape != shape:
            raise ValueError(f"actions: shape must be {shape}, got {actions.shape}")
        actions = np.ascontiguousarray(actions)
        bad = lockstep.first_not_finite(actions)
        if bad >= 0:
            i, a = divmod(int(bad), self.num_agents)
            phase = Phase(int(self._phase[i])).name if self._acting[i] == a else "IDLE"
            raise ValueError(
                f"action of copy {i}, {self.possible_agents[a]} in phase {phase}: contains NaN "
                f"or infinity: {actions[i, a].tolist()}"
            )
        return actions


def _batched(space: spaces.Box, shape: tuple[int, ...]) -> spaces.Box:
    """``space`` repeated over the leading ``shape``."""
    low = np.broadcast_to(space.low, (*shape, *space.shape))
    high = np.broadcast_to(space.high, (*shape, *space.shape))
    return spaces.Box(low, high, dtype=space.dtype)  # type: ignore[arg-type]


def _game_infos(
    values: tuple[np.ndarray, ...], mask: np.ndarray, intents: int, windowed: bool
) -> dict[str, np.ndarray]:
    """The game-end infos of the copies in ``mask``: each key's array (zeros elsewhere) and mask
    (``"intent"`` with intents only)."""
    infos: dict[str, np.ndarray] = {}
    for key, value in zip(_INFO_KEYS, values, strict=True):
        if (key == "intent" and not intents) or (key in _DISCRIMINATION_KEYS and not windowed):
            continue
        infos[key] = np.where(mask, value, np.zeros((), dtype=value.dtype))
        infos[f"_{key}"] = mask.copy()
    return infos


def vector_env(num_envs: int, num_threads: int = 1, **kwargs: Any) -> ImitationGameVectorEnv:
    """Return ``num_envs`` copies of ``parallel_env(obs_type="flat", action_type="normalized",
    **kwargs)`` stepped together (:class:`ImitationGameVectorEnv`), by ``num_threads`` threads."""
    return ImitationGameVectorEnv(num_envs, num_threads, **kwargs)
