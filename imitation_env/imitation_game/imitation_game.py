"""The imitation game (Jansen, De Vylder, de Boer, Belpaeme, 2003) as a PettingZoo environment.

| Import             | ``from imitation_env import imitation_game_v0``          |
|--------------------|----------------------------------------------------------|
| Actions            | Continuous                                               |
| Parallel API       | Yes (``imitation_game_v0.parallel_env``)                 |
| Agents             | ``agents = ["agent_0", ..., "agent_{N-1}"]``             |
| Action shape       | ``(7,)``                                                 |
| Observation        | ``Dict(phase, trajectory, verdict)``; flat ``Box``       |
| State shape        | ``(15 + 2 N + 6 T,)``                                    |

A population of ``num_agents`` simulated robot arms plays imitation games. For every game the
environment draws, with its own seeded random stream, two different agents: the *initiator* and the
*imitator*. A game is a few turns, one *phase* each:

1. ``DEMONSTRATE``: the initiator acts with a motion (gripper start and end points). Its arm executes
   it (execution noise) and the imitator observes the executed trajectory through its own camera
   (observation noise): that is *O1*.
2. ``IMITATE``: the imitator, observing O1, acts with a motion. It is executed and observed by the
   initiator: *O2*.
3. ``JUDGE``: the initiator, observing O2, gives its verdict: success or failure.
4. ``FEEDBACK`` (only when ``feedback=True``, the game of section 3): the imitator observes the
   verdict. Its action is ignored. Without feedback (section 5.2) the game ends at the verdict.

How an agent categorises, shifts, invents and removes its action categories is the business of its
policy (see ``baselines``): the environment is the world and the protocol, nothing more. To build its
categories the way the paper assumes ("given an action, the agent can obtain the associated
observation, simply by executing the action and observing the result"), a policy gets the agent's
:class:`~imitation_env.body.Body` from ``env.unwrapped.body(agent)``; it has its own seeded stream.

Frames and units
----------------
Metres. The *action frame* of every agent is its own robot base frame (x forward, y left, z up, origin
on the table under the base axis); the arms are identical, so the action frames coincide with the
*world frame*. Each agent's camera reports points in its *camera frame*, a rigid transform of the world
drawn from the seed at ``reset``. With ``calibrated=True`` the agent knows that transform
(``Body.to_action_frame``); with ``calibrated=False`` (section 5) it does not.

Observation space (the same object for every agent)
---------------------------------------------------
``obs_type="dict"`` (default): ``Dict`` with

* ``"phase"``: ``Discrete(5)``, this agent's phase now: ``0 IDLE`` (not its turn), ``1 DEMONSTRATE``,
  ``2 IMITATE``, ``3 JUDGE``, ``4 FEEDBACK``.
* ``"trajectory"``: ``Box(-OBSERVATION_BOUND, OBSERVATION_BOUND, (num_samples, 3), float32)``, in the
  agent's camera frame, metres: O1 in ``IMITATE``, O2 in ``JUDGE``, zeros otherwise. Observations are
  clipped to the bound (never reached by a reachable point under the default cameras and noise).
* ``"verdict"``: ``Discrete(3)``: in ``FEEDBACK`` ``1`` failure, ``2`` success; ``0`` otherwise.

``obs_type="flat"`` (for MARL libraries): ``Box(-3, 3, (14 + 3 T,), float32)``, normalised to roughly
unit scale (:mod:`imitation_env.flat`, ``role="any"``): ``[phase one-hot (5), verdict one-hot (3), the
motion this agent commanded as initiator in this game (6, normalised, in JUDGE only), the trajectory
(3 T: O1 in IMITATE, O2 in JUDGE, zeros otherwise)]``. It holds what the agent knows in its phase
and nothing else. ``frame`` chooses the trajectory's frame: ``"action"`` (the agent's own calibration
maps it to its action frame, then normalised; needs ``calibrated=True``) or ``"camera"`` (as the camera
reports it, divided by ``OBSERVATION_BOUND``); default ``None``: ``"action"`` when calibrated, else
``"camera"``. Values are clipped to ``[-3, 3]``. A point ``p`` of the action frame is normalised per
axis as ``2 (p - low) / (high - low) - 1`` with ``low, high`` the motion part of the action box in
metres.

Action space (the same object for every agent)
----------------------------------------------
``Box(low, high, (7,), float32)``: ``[x0, y0, z0, x1, y1, z1, verdict]``. The first six are the
motion: gripper start and end points in the action frame, metres, inside the arm's workspace bounding
box (extended to contain the origin). A point inside the box but outside the reachable set is mapped
onto it as :mod:`imitation_env.robot` documents. The last is the verdict in ``[-1, 1]``: ``> 0`` means
success. ``DEMONSTRATE`` and ``IMITATE`` read the motion, ``JUDGE`` reads the verdict, ``FEEDBACK``
reads nothing; every action must still lie in the space. An action of the wrong shape, a non-numeric
dtype, NaN or infinite, or outside the box raises ``ValueError`` naming the agent, the phase and the
problem, and changes nothing. :class:`imitation_env.wrappers.ClipAction` clips instead.
:func:`make_action` builds an action. This is ``action_type="metres"``, the default.

``action_type="normalized"``: ``Box(-1, 1, (7,), float32)``, the same layout, for policies with
unbounded Gaussian heads. A finite value outside ``[-1, 1]`` is clipped into it (no error); each
motion component is then mapped affinely onto its range of the metres box (``-1`` to ``low``, ``1``
to ``high``); the verdict keeps its value (``> 0``: success). A wrong shape or dtype, NaN or
infinity still raises ``ValueError``. The game, its rewards and its semantics are those of the
metres mode.

Rewards (``reward=``)
---------------------
Both players of a game get the same reward; idle agents get 0.

* ``"verdict"`` (default): at the ``JUDGE`` step, ``1.0`` if the initiator says success, else ``0.0``.
  It is the paper's signal; it is only as honest as the initiator.
* ``"similarity"``: at the ``IMITATE`` step, minus the ground-truth DTW distance
  (:func:`imitation_env.dtw.distance`, metres) between the executed demonstration and the executed
  imitation in the world frame. It does not depend on any agent's judgement.
* ``"discrimination"``: at the ``IMITATE`` step, the game's *bits* of the ground-truth
  discrimination verdict (:mod:`imitation_env.motions`): the environment keeps every agent's last
  ``DISCRIMINATION_WINDOW`` (32) executed demonstrations as initiator (world frame); it clusters
  them with this game's demonstration into distinct motions (DTW within a threshold tied to the
  execution noise, :func:`~imitation_env.motions.same_motion_threshold`: 0.225 m at the default 5%
  physical noise); the imitation succeeds by ground truth when the recent demonstration nearest to
  it is the motion demonstrated; the reward is ``log2(k)`` when it succeeds and the demonstration
  repeats one of the ``k`` motions the initiator has shown at least twice, else 0. It depends on no
  agent's judgement, and neither one repeated motion (``log2(1) = 0``) nor never-repeated motions
  nor an imitation that ignores O1 earns it; a larger repertoire of repeated, imitable motions
  earns more (up to ``log2(16) = 4`` bits with the window of 32). The verdict action is still read,
  observed in ``FEEDBACK`` and reported as ``"success"``, but does not enter this reward.

Infos
-----
At the step that ends a game, every agent's info is ``{"game": k, "initiator": name, "imitator": name,
"success": bool, "distance": float}`` (``k`` counts from 0; ``distance`` as in the similarity reward,
positive); ``{}`` at every other step. With ``reward="discrimination"`` the info also has
``"ground_truth": bool`` (the imitation succeeds by ground truth) and ``"bits": float`` (the reward).

Global state (``state()``, ``state_space``)
-------------------------------------------
For centralised critics (MAPPO, QMIX, MADDPG), on the AEC and the parallel env, whatever the
``obs_type``: ``Box(low, high, (15 + 2 N + 6 T,), float32)`` =

* the game's phase one-hot (5; ``IDLE`` once the episode is over),
* the initiator one-hot (N) and the imitator one-hot (N) of the current game,
* the last verdict given one-hot (3: none, failure, success): the current game's from ``JUDGE`` on,
  else the previous game's,
* the fraction of the episode played (1: games played / ``num_games``, or steps / ``max_cycles``
  when that is larger),
* the motion the initiator commanded in this game (6, normalised; zeros before ``DEMONSTRATE``),
* the executed demonstration and the executed imitation (3 T each), world frame, normalised as the
  flat observation's points; zeros until executed.

One-hots and the fraction lie in ``[0, 1]``, the rest is clipped to ``[-3, 3]``. The state holds the
ground truth (world-frame executions), not any agent's camera view: a critic may see it, a policy
should not.

Episode end
-----------
After ``num_games`` games every agent is truncated (a time limit: nothing in the state is terminal).
There are no terminations. ``max_cycles`` (PettingZoo's name) also truncates every agent after that
many steps, whichever comes first; a *cycle* here is one phase of one game, which is one AEC step and
one parallel step (only one agent acts per phase), so a limit may fall inside a game, whose info is
then never given. (``pettingzoo.test.max_cycles_test`` checks the parallel env, and for the AEC env
assumes that every agent acts in every cycle, which a turn-based game does not.) Every agent is
present at every step of the parallel env until the episode ends, so SuperSuit's ``black_death_v3``
is not needed; its release 3.11 ends an episode only when every agent is terminated *and*
truncated, which a time limit never is, so do not wrap this env in it.

Arguments
---------
``num_agents`` (2 to :data:`MAX_NUM_AGENTS` = 1000, default 2), ``feedback`` (default True:
section 3; False: section 5.2), ``calibrated`` (default True), ``pairing`` (``"random"``,
default: the paper's random pair every game; ``"fixed"``: with two agents only, ``agent_0``
always initiates and ``agent_1`` always imitates, for training one role), ``num_games`` (>= 1,
default 10000, the paper's run), ``num_samples`` (T from 2 to :data:`MAX_NUM_SAMPLES` = 2000,
default 50: enough samples to resolve the curved joint-space path; DTW costs O(T^2)),
``execution_noise`` and ``observation_noise`` (>= 0, default 0.05: the paper's "noise (e.g. 5%)"),
``noise_mode`` (``"physical"``, default, ``"range"`` or ``"relative"``: see
:mod:`imitation_env.noise`), ``reward`` (``"verdict"``, ``"similarity"`` or ``"discrimination"``),
``render_mode`` (``None``, ``"rgb_array"`` or ``"human"``), ``obs_type`` (``"dict"``, default, or
``"flat"``), ``action_type`` (``"metres"``, default, or ``"normalized"``), ``frame`` (``None``,
default, ``"action"`` or ``"camera"``; ``obs_type="flat"`` only), ``max_cycles`` (``None``, default,
or a number of steps >= 1).
Booleans must be ``bool`` (or ``numpy.bool_``), integers any integral type but a bool; a value of
the wrong type raises TypeError, one out of range ValueError, naming the argument
(:func:`checked_arguments`). ``reset(seed=...)`` takes ``None`` or any integer >= 0 (numpy integers
included, bools not) and ``options`` ``None`` or a dict; a refused reset (or step, or constructor)
changes nothing: the env stays in its previous valid state.

Version history
---------------
* v0: initial release. ``reward="discrimination"`` added later (an option; the defaults, spaces and
  every other reward are unchanged).
* v0, later options for MARL libraries: ``obs_type="flat"``, ``action_type="normalized"``,
  ``frame``, ``max_cycles``, ``state()`` and ``state_space``. The defaults (``"dict"``,
  ``"metres"``) are unchanged: same seeds, same observations, same results.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar, get_args

import numba
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from imitation_env import dtw
from imitation_env.body import ACTION_SIZE, Body
from imitation_env.flat import FRAMES, OBSERVATION_LIMIT, RoleCodec
from imitation_env.motions import RecentDemonstrations, same_motion_threshold
from imitation_env.noise import Noise, NoiseMode
from imitation_env.protocol import VERDICT_INDEX, Phase, Verdict, make_action
from imitation_env.robot import Arm
from imitation_env.seeding import child_seed
from imitation_env.vision import OBSERVATION_BOUND, Camera

__all__ = [
    "ACTION_TYPES",
    "FRAMES",
    "MAX_NUM_AGENTS",
    "MAX_NUM_SAMPLES",
    "NOISE_MODES",
    "OBS_TYPES",
    "PAIRINGS",
    "REWARDS",
    "GameRecord",
    "Phase",
    "Verdict",
    "action_bounds",
    "checked_arguments",
    "checked_seed",
    "env",
    "make_action",
    "parallel_env",
    "raw_env",
]


# Module-level aliases of the phases the step path compares against (enum attribute lookups cost
# more than the comparisons themselves); the members are singletons, so ``is`` is exact.
_IDLE, _DEMONSTRATE, _IMITATE, _JUDGE, _FEEDBACK = (
    Phase.IDLE,
    Phase.DEMONSTRATE,
    Phase.IMITATE,
    Phase.JUDGE,
    Phase.FEEDBACK,
)

REWARDS = ("verdict", "similarity", "discrimination")
PAIRINGS = ("random", "fixed")
NOISE_MODES: tuple[str, ...] = get_args(NoiseMode)
OBS_TYPES = ("dict", "flat")
ACTION_TYPES = ("metres", "normalized")
_CAMERA_TRANSLATION = 0.5  # metres: how far a random camera's origin may sit from the world's


@numba.njit(cache=True)
def _inside(action, low, high, out):
    # The action as float64 into out, and whether every component lies in [low, high] (NaN
    # compares False, so this also rejects NaN and infinities): one call instead of numpy's cast,
    # comparisons and reduction, each about a microsecond on 7 values.
    inside = True
    for i in range(action.shape[0]):
        value = np.float64(action[i])
        out[i] = value
        if not (low[i] <= value <= high[i]):
            inside = False
    return inside


def action_bounds(arm: Arm | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Return the action space's ``(low, high)``, float32 (7,): workspace box with the origin, verdict."""
    arm = Arm() if arm is None else arm
    low = np.minimum(arm.workspace_low, 0.0)
    high = np.maximum(arm.workspace_high, 0.0)
    return (
        np.concatenate([low, low, [-1.0]]).astype(np.float32),
        np.concatenate([high, high, [1.0]]).astype(np.float32),
    )


MAX_NUM_AGENTS = 1000
"""The largest population the environment accepts (a reset draws a camera and a stream per agent)."""
MAX_NUM_SAMPLES = 2000
"""The largest ``num_samples`` (T) accepted: a game computes DTW in O(T^2), ~7 ms per game at T=2000."""


def _integer(name: str, value: Any, low: int, high: int | None = None) -> int:
    """Return ``value`` as an int in ``[low, high]``; TypeError/ValueError naming ``name``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    return int(value)


def _boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise TypeError(
            f"{name} must be a bool (True or False), got {type(value).__name__} {value!r}"
        )
    return bool(value)


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def _noise_level(name: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise TypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def checked_arguments(**arguments: Any) -> dict[str, Any]:
    """Return the environment's arguments checked and normalised to plain Python values.

    Every argument of :class:`raw_env` but ``render_mode`` may be given (those not given are not
    checked). Raises TypeError for a value of the wrong type (booleans must be ``bool`` or
    ``numpy.bool_``; integers any integral type but a bool) and ValueError for one out of range,
    both naming the argument. It changes nothing, so a refused constructor leaves nothing behind.
    """
    result = dict(arguments)
    checks = {
        "num_agents": lambda v: _integer("num_agents", v, 2, MAX_NUM_AGENTS),
        "feedback": lambda v: _boolean("feedback", v),
        "calibrated": lambda v: _boolean("calibrated", v),
        "num_games": lambda v: _integer("num_games", v, 1),
        "num_samples": lambda v: _integer("num_samples (T)", v, 2, MAX_NUM_SAMPLES),
        "execution_noise": lambda v: _noise_level("execution_noise", v),
        "observation_noise": lambda v: _noise_level("observation_noise", v),
        "noise_mode": lambda v: _choice("noise_mode", v, NOISE_MODES),
        "reward": lambda v: _choice("reward", v, REWARDS),
        "pairing": lambda v: _choice("pairing", v, PAIRINGS),
        "obs_type": lambda v: _choice("obs_type", v, OBS_TYPES),
        "action_type": lambda v: _choice("action_type", v, ACTION_TYPES),
        "frame": lambda v: None if v is None else _choice("frame", v, FRAMES),
        "max_cycles": lambda v: None if v is None else _integer("max_cycles", v, 1),
    }
    unknown = sorted(set(arguments) - set(checks))
    if unknown:
        raise TypeError(f"unknown argument(s) {unknown}; expected some of {list(checks)}")
    for name, value in arguments.items():
        result[name] = checks[name](value)
    if result.get("pairing") == "fixed" and result.get("num_agents", 2) != 2:
        raise ValueError(f'pairing="fixed" needs num_agents=2, got {result["num_agents"]}')
    if result.get("frame") is not None and result.get("obs_type", "dict") != "flat":
        raise ValueError(f'frame applies to obs_type="flat" only, got frame={result["frame"]!r}')
    if result.get("frame") == "action" and not result.get("calibrated", True):
        raise ValueError(
            'frame="action" needs calibrated=True (an uncalibrated agent cannot map what it '
            'sees to its action frame); use frame="camera"'
        )
    return result


def checked_seed(seed: Any) -> int | None:
    """Return a reset seed as an int (or None); TypeError/ValueError unless an integer >= 0.

    Any integral type is accepted (numpy integers included), a bool is not.
    """
    return None if seed is None else _integer("seed", seed, 0)


def _verdict(success: bool) -> Verdict:
    """Return the verdict observation of a judged game."""
    return Verdict.SUCCESS if success else Verdict.FAILURE


@dataclass
class GameRecord:
    """What happened in one game, world frame unless said otherwise (None: not happened yet).

    ``env.unwrapped.current_game()`` returns a copy of the game being played.
    """

    index: int
    initiator: str
    imitator: str
    motion: np.ndarray | None = None  # commanded by the initiator, (6,) metres, action frame
    demonstration: np.ndarray | None = None  # executed by the initiator, (T, 3) world
    imitation: np.ndarray | None = None  # executed by the imitator, (T, 3) world
    o1: np.ndarray | None = None  # the demonstration in the imitator's camera frame
    o2: np.ndarray | None = None  # the imitation in the initiator's camera frame
    distance: float = float("nan")
    success: bool | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def info(self) -> dict[str, Any]:
        return {
            "game": self.index,
            "initiator": self.initiator,
            "imitator": self.imitator,
            "success": bool(self.success),
            "distance": float(self.distance),
            **self.extra,
        }


def _recorded(value: np.ndarray | None, what: str, phase: Phase) -> np.ndarray:
    """Return ``value``, what an earlier phase of this game recorded; RuntimeError if it did not."""
    if value is None:
        raise RuntimeError(f"phase {phase.name} needs the game's {what}, which was never recorded")
    return value


class _Game:
    """The protocol shared by the AEC and the parallel environment: phases, turns, what is seen."""

    def __init__(
        self,
        num_agents: int,
        feedback: bool,
        calibrated: bool,
        num_games: int,
        num_samples: int,
        execution_noise: float,
        observation_noise: float,
        noise_mode: NoiseMode,
        reward: str,
        pairing: str,
        obs_type: str = "dict",
        action_type: str = "metres",
        frame: str | None = None,
        max_cycles: int | None = None,
    ) -> None:
        arguments = checked_arguments(
            num_agents=num_agents, feedback=feedback, calibrated=calibrated, num_games=num_games,
            num_samples=num_samples, execution_noise=execution_noise,
            observation_noise=observation_noise, noise_mode=noise_mode, reward=reward,
            pairing=pairing, obs_type=obs_type, action_type=action_type, frame=frame,
            max_cycles=max_cycles,
        )  # fmt: skip
        self.num_agents = arguments["num_agents"]
        self.feedback = arguments["feedback"]
        self.calibrated = arguments["calibrated"]
        self.num_games = arguments["num_games"]
        self.num_samples = arguments["num_samples"]
        self.reward = arguments["reward"]
        self.pairing = arguments["pairing"]
        self.execution_noise = Noise(arguments["execution_noise"], arguments["noise_mode"])
        self.observation_noise = Noise(arguments["observation_noise"], arguments["noise_mode"])
        # the discrimination reward's same-motion threshold (m), tied to the execution noise
        self.motion_threshold = (
            same_motion_threshold(self.execution_noise, self.num_samples)
            if reward == "discrimination"
            else None
        )
        self.recent: dict[str, RecentDemonstrations] = {}
        self.agents = [f"agent_{i}" for i in range(self.num_agents)]
        self._agent_names = frozenset(self.agents)
        self.arm = Arm()
        low, high = action_bounds(self.arm)
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        self._action_shape = self.action_space.shape
        self._action_low = low.astype(np.float64)
        self._action_high = high.astype(np.float64)
        self.observation_space: spaces.Dict | spaces.Box = spaces.Dict(
            {
                "phase": spaces.Discrete(len(Phase)),
                "trajectory": spaces.Box(
                    -OBSERVATION_BOUND, OBSERVATION_BOUND, (self.num_samples, 3), dtype=np.float32
                ),
                "verdict": spaces.Discrete(len(Verdict)),
            }
        )
        self._zeros = np.zeros((self.num_samples, 3), dtype=np.float32)
        self.obs_type = arguments["obs_type"]
        self.action_type = arguments["action_type"]
        self.max_cycles = arguments["max_cycles"]
        # A step limit no episode reaches stands for "no max_cycles": one comparison either way.
        self.step_limit = np.iinfo(np.int64).max if self.max_cycles is None else self.max_cycles
        self.steps = 0
        self.metres_space = self.action_space
        frame = arguments["frame"]
        self.frame = frame if frame is not None else ("action" if self.calibrated else "camera")
        # One codec for every agent: the env passes each agent's remembered motion explicitly.
        self.codec = RoleCodec("any", self.num_samples, self.metres_space, self.frame)
        # What an agent observes and how its action is read, bound once for the env's modes so
        # that the default (Dict, metres) path keeps its one method call.
        self.observe: Callable[[str], dict[str, Any] | np.ndarray] = self.observation
        self.game_action: Callable[[str, Any], np.ndarray] = self.check_action
        if self.obs_type == "flat":
            self.observation_space = self.codec.observation_space
            self.observe = self.flat_observation
        if self.action_type == "normalized":
            self.action_space = self.codec.action_space
            self.game_action = self._check_normalized_action
        # Unseeded until a reset with a seed: a reset without one keeps drawing from this stream.
        self.np_random: np.random.Generator = seeding.np_random(None)[0]
        self.bodies: dict[str, Body] = {}
        self.phase = Phase.IDLE
        self.record: GameRecord | None = None
        self.last_record: GameRecord | None = None
        self.games_played = 0
        # The agent whose action the current phase reads (the imitator in FEEDBACK); None when
        # nobody acts (before the first reset, once the episode is over). Kept up to date by
        # reset and advance, the only places that change the phase, the game or the counts: it is
        # read several times a step.
        self.acting_agent: str | None = None

    # -- episode ---------------------------------------------------------------------------------

    def reset(self, seed: int | None, options: Mapping[str, Any] | None = None) -> None:
        """Draw the cameras and the bodies' streams from ``seed`` and start the first game.

        A bad ``seed`` or ``options`` raises before anything changes (see :func:`checked_seed`).
        """
        seed = checked_seed(seed)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict or None, got {type(options).__name__}")
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        rng = self.np_random
        self.bodies = {}
        for agent in self.agents:
            camera = Camera.random(rng, max_translation=_CAMERA_TRANSLATION)
            body_rng = np.random.default_rng(child_seed(rng))
            self.bodies[agent] = Body(
                self.arm,
                camera,
                self.num_samples,
                self.execution_noise,
                self.observation_noise,
                self.calibrated,
                body_rng,
            )
        if self.motion_threshold is not None:
            self.recent = {a: RecentDemonstrations(self.motion_threshold) for a in self.agents}
        self.games_played = 0
        self.steps = 0
        self.record = self.last_record = None
        self._start_game()
        self._update_turn()

    @property
    def over(self) -> bool:
        """Whether the episode is over: ``num_games`` games played or ``max_cycles`` steps taken."""
        return self.games_played >= self.num_games or self.steps >= self.step_limit

    def _start_game(self) -> None:
        if self.pairing == "fixed":
            initiator, imitator = 0, 1
        else:
            # Two uniform doubles scaled to the sizes (an ordered pair of different agents, uniform
            # up to 2**-53): a fraction of the cost of rng.choice(n, 2, replace=False).
            n = self.num_agents
            first, second = self.np_random.random(2).tolist()
            initiator = min(int(first * n), n - 1)
            imitator = min(int(second * (n - 1)), n - 2)
            imitator += imitator >= initiator
        self.record = GameRecord(self.games_played, self.agents[initiator], self.agents[imitator])
        self.phase = Phase.DEMONSTRATE

    # -- turns -----------------------------------------------------------------------------------

    def playing(self) -> GameRecord:
        """Return the record of the game being played; RuntimeError before the first reset."""
        if self.record is None:
            raise RuntimeError("no game is being played: call reset() first")
        return self.record

    def _update_turn(self) -> None:
        record = self.record
        if record is None or self.games_played >= self.num_games or self.steps >= self.step_limit:
            self.acting_agent = None
        elif self.phase is _DEMONSTRATE or self.phase is _JUDGE:
            self.acting_agent = record.initiator
        else:
            self.acting_agent = record.imitator

    @property
    def actor(self) -> str:
        """The acting agent of the game being played; RuntimeError once the episode is over."""
        agent = self.acting_agent
        if agent is None:
            raise RuntimeError(
                "no agent acts now: the episode is over (or the env was never reset)"
            )
        return agent

    def observation(self, agent: str) -> dict[str, Any]:
        """Return what ``agent`` observes now (see the module docstring)."""
        acting = self.acting_agent
        if agent != acting or acting is None:  # None: the episode is over, nobody acts
            if not isinstance(agent, str) or agent not in self._agent_names:
                raise ValueError(f"unknown agent {agent!r}; the agents are {self.agents}")
            return {"phase": 0, "trajectory": self._zeros.copy(), "verdict": 0}  # IDLE
        record = self.playing()
        phase = self.phase
        trajectory = self._zeros
        verdict = 0  # Verdict.NONE
        if phase is _IMITATE:
            trajectory = _recorded(record.o1, "O1", phase)
        elif phase is _JUDGE:
            trajectory = _recorded(record.o2, "O2", phase)
        elif phase is _FEEDBACK:
            verdict = 2 if record.success else 1  # Verdict.SUCCESS, Verdict.FAILURE
        return {"phase": int(phase), "trajectory": trajectory.copy(), "verdict": verdict}

    def flat_observation(self, agent: str) -> np.ndarray:
        """Return ``agent``'s flat observation (``obs_type="flat"``, see the module docstring)."""
        observation = self.observation(agent)
        demonstrated = None
        if observation["phase"] == _JUDGE:
            # the judge's own commanded motion, normalised
            motion = _recorded(self.playing().motion, "motion", _JUDGE)
            demonstrated = self.codec.normalise_points(motion.reshape(2, 3)).ravel()
        return self.codec.encode(observation, self.bodies[agent], demonstrated)

    def state(self) -> np.ndarray:
        """Return the global state (float32, in ``state_space``; see the module docstring)."""
        n, record = self.num_agents, self.record
        state = np.zeros(self.state_space.shape, dtype=np.float64)
        phase = _IDLE if self.over else self.phase
        state[int(phase)] = 1.0
        at = len(Phase)
        if record is not None:
            state[at + self.agents.index(record.initiator)] = 1.0
            state[at + n + self.agents.index(record.imitator)] = 1.0
        at += 2 * n
        judged = record if record is not None and record.success is not None else self.last_record
        verdict = Verdict.NONE if judged is None else _verdict(bool(judged.success))
        state[at + int(verdict)] = 1.0
        at += len(Verdict)
        elapsed = self.games_played / self.num_games
        if self.max_cycles is not None:
            elapsed = max(elapsed, self.steps / self.max_cycles)
        state[at] = elapsed
        at += 1
        normalise = self.codec.normalise_points
        if record is not None and record.motion is not None:
            state[at : at + ACTION_SIZE] = normalise(record.motion.reshape(2, 3)).ravel()
        at += ACTION_SIZE
        size = 3 * self.num_samples
        for trajectory in (
            None if record is None else record.demonstration,
            None if record is None else record.imitation,
        ):
            if trajectory is not None:
                state[at : at + size] = normalise(trajectory).ravel()
            at += size
        return np.clip(state, self.state_space.low, self.state_space.high).astype(np.float32)

    @functools.cached_property
    def state_space(self) -> spaces.Box:
        """The ``Box`` of :meth:`state`: one-hots and progress in [0, 1], the rest in [-L, L].

        Built when first read: gymnasium formats a ``Box``'s bounds when it is made, milliseconds
        for this one (hundreds of values, not all equal), and most environments never read it."""
        flags = len(Phase) + 2 * self.num_agents + len(Verdict) + 1
        size = flags + ACTION_SIZE + 6 * self.num_samples
        low = np.full(size, -OBSERVATION_LIMIT, dtype=np.float32)
        high = np.full(size, OBSERVATION_LIMIT, dtype=np.float32)
        low[:flags], high[:flags] = 0.0, 1.0
        return spaces.Box(low, high, dtype=np.float32)

    def check_action(self, agent: str, action: Any) -> np.ndarray:
        """Return ``action`` as float64 (7,) or raise ValueError naming the agent, phase and problem."""
        if (
            type(action) is np.ndarray
            and action.shape == self._action_shape
            and action.dtype.kind in "fiu"
        ):
            array = np.empty(self._action_shape)
            if _inside(action, self._action_low, self._action_high, array):
                return array
        return self._check_action_slowly(agent, action)

    def _check_normalized_action(self, agent: str, action: Any) -> np.ndarray:
        """Return a normalised ``action`` as the game's float64 (7,) action in metres.

        A finite value outside ``[-1, 1]`` is clipped; a wrong shape or dtype, NaN or infinity
        raises ValueError naming the agent, phase and problem.
        """
        if (
            isinstance(action, np.ndarray)
            and action.shape == self._action_shape
            and action.dtype.kind in "fiu"
        ):
            # the codec's kernel checks finiteness: only a bad action takes the slow path; it
            # reads float32 exactly (as float64), other dtypes are converted first
            if action.dtype != np.float32 or not action.flags.c_contiguous:
                action = np.ascontiguousarray(action, dtype=np.float64)
            game_action = self.codec.denormalise(action, np.empty(self._action_shape))
            if game_action is not None:
                return game_action
        unit = self._check_action_slowly(agent, action, bounded=False)
        game_action = self.codec.denormalise(unit, np.empty(self._action_shape))
        if game_action is None:  # _check_action_slowly has raised for a non-finite action
            raise ValueError(f"action of {agent}: not finite: {unit.tolist()}")
        return game_action

    def _check_action_slowly(self, agent: str, action: Any, bounded: bool = True) -> np.ndarray:
        """Check any array-like ``action`` step by step, to say exactly what is wrong with it.

        ``bounded=False`` (normalised actions, clipped later) skips the bounds check.
        """
        phase = self.phase.name if agent == self.acting_agent else "IDLE"
        where = f"action of {agent} in phase {phase}"
        try:
            array = np.asarray(action)
        except Exception as error:  # ragged lists and the like
            raise ValueError(f"{where}: not an array ({error})") from None
        if array.dtype.kind not in "fiu":
            raise ValueError(f"{where}: dtype must be numeric (float or int), got {array.dtype}")
        if array.shape != self._action_shape:
            raise ValueError(f"{where}: shape must be {self._action_shape}, got {array.shape}")
        array = array.astype(np.float64)
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{where}: contains NaN or infinity: {array.tolist()}")
        if not bounded:
            return array
        low, high = self._action_low, self._action_high
        outside = np.flatnonzero((array < low) | (array > high))
        if outside.size == 0:
            return array  # a valid action given as a list or tuple
        i = int(outside[0])
        raise ValueError(
            f"{where}: component {i} = {array[i]!r} is outside the action space "
            f"[{low[i]}, {high[i]}] (components 0-5: start and end points in metres, "
            "6: verdict); wrap the env in imitation_env.wrappers.ClipAction to clip instead"
        )

    def advance(self, action: np.ndarray) -> tuple[dict[str, float], dict[str, Any] | None]:
        """Apply the acting agent's (checked) action; return the rewards and the finished game's info.

        The info is ``None`` unless this action ended a game.
        """
        record = self.playing()
        rewards = dict.fromkeys(self.agents, 0.0)
        phase = self.phase
        finished = None
        self.steps += 1
        if phase is _DEMONSTRATE:
            record.motion = action[:ACTION_SIZE]
            # One fused call: the initiator's execution (game stream) and the imitator's view.
            record.demonstration, record.o1 = self.bodies[record.initiator].perform(
                action[:ACTION_SIZE], self.bodies[record.imitator], self.np_random
            )
            self.phase = _IMITATE
        elif phase is _IMITATE:
            record.imitation, record.o2 = self.bodies[record.imitator].perform(
                action[:ACTION_SIZE], self.bodies[record.initiator], self.np_random
            )
            demonstration = _recorded(record.demonstration, "demonstration", phase)
            record.distance = dtw.distance(demonstration, record.imitation)
            if self.reward == "similarity":
                rewards[record.initiator] = rewards[record.imitator] = -record.distance
            elif self.reward == "discrimination":
                verdict = self.recent[record.initiator].judge(demonstration, record.imitation)
                record.extra = {"ground_truth": verdict.success, "bits": verdict.bits}
                rewards[record.initiator] = rewards[record.imitator] = verdict.bits
            self.phase = _JUDGE
        elif phase is _JUDGE:
            record.success = bool(action[VERDICT_INDEX] > 0)
            if self.reward == "verdict":
                rewards[record.initiator] = rewards[record.imitator] = float(record.success)
            if self.feedback:
                self.phase = _FEEDBACK
            else:
                finished = self._end_game(record)
        else:  # FEEDBACK: the imitator has observed the verdict; its action is ignored
            finished = self._end_game(record)
        self._update_turn()
        return rewards, finished

    def _end_game(self, record: GameRecord) -> dict[str, Any]:
        info = record.info()
        self.last_record = record
        self.games_played += 1
        if self.over:
            self.phase = _IDLE
        else:
            self._start_game()
        return info

    # -- rendering -------------------------------------------------------------------------------

    def render_frame(self) -> np.ndarray:
        """Return an RGB picture (H, W, 3) uint8 of the arm and of the latest game's trajectories."""
        # Imported here, not at the top: it loads matplotlib, which an env that never renders
        # (every training and reproduction run) does not need.
        from imitation_env.rendering import render_game

        record = self.record
        if record is None or record.demonstration is None:
            record = self.last_record  # between games: show the one just played
        if record is None or record.demonstration is None:
            return render_game(self.arm, None, None, None, title="no game played yet")
        latest = record.imitation if record.imitation is not None else record.demonstration
        verdict = (
            "" if record.success is None else (" (success)" if record.success else " (failure)")
        )
        title = f"game {record.index}: {record.initiator} demonstrates, {record.imitator} imitates"
        joints = self.arm.inverse_kinematics(latest[-1])
        return render_game(
            self.arm, joints, record.demonstration, record.imitation, title=title + verdict
        )


def _show(frame: np.ndarray, state: dict[str, Any]) -> None:
    """Show ``frame`` in a matplotlib window (render_mode="human"); a no-op on a headless backend."""
    import matplotlib.pyplot as plt

    if "image" not in state:
        figure = plt.figure("imitation_game_v0")
        state["image"] = figure.add_subplot().imshow(frame)
        figure.axes[0].set_axis_off()
    else:
        state["image"].set_data(frame)
    plt.pause(0.001)


_GAME_ARGUMENTS = (
    "num_agents",
    "feedback",
    "calibrated",
    "num_games",
    "num_samples",
    "execution_noise",
    "observation_noise",
    "noise_mode",
    "reward",
    "pairing",
    "obs_type",
    "action_type",
    "frame",
    "max_cycles",
)


class _Readouts:
    """Read-only views of the game, shared by the AEC and the parallel environment."""

    game: _Game

    @property
    def arm(self) -> Arm:
        """The arm every agent has (the bodies differ in their cameras and streams, not their arms)."""
        return self.game.arm

    @property
    def feedback(self) -> bool:
        """Whether the imitator observes the verdict (the game of section 3) or not (section 5.2)."""
        return self.game.feedback

    @property
    def calibrated(self) -> bool:
        """Whether every agent knows its camera's transform (``Body.to_action_frame``)."""
        return self.game.calibrated

    @property
    def num_samples(self) -> int:
        """T, the number of samples of every trajectory and observation."""
        return self.game.num_samples

    @property
    def num_games(self) -> int:
        """The number of games of an episode."""
        return self.game.num_games

    # Not named ``max_cycles``: PettingZoo's ``parallel_api_test`` assigns ``env.max_cycles =
    # num_cycles`` before it runs, which a read-only property refuses (AttributeError), and a
    # writable one would let that assignment change the limit of a running episode.
    @property
    def cycle_limit(self) -> int | None:
        """The constructor's ``max_cycles``: the steps after which every agent is truncated, or None."""
        return self.game.max_cycles

    @property
    def games_played(self) -> int:
        """The number of games finished in this episode."""
        return self.game.games_played

    @property
    def phase(self) -> Phase:
        """The phase of the game being played (``IDLE`` once the episode is over)."""
        return self.game.phase

    @property
    def np_random(self) -> np.random.Generator:
        """The game's own random stream (pairs, noise draws), as Gymnasium envs expose theirs."""
        return self.game.np_random

    @property
    def execution_noise(self) -> Noise:
        """The execution noise of every agent's arm."""
        return self.game.execution_noise

    @property
    def observation_noise(self) -> Noise:
        """The observation noise of every agent's camera."""
        return self.game.observation_noise

    def current_game(self) -> GameRecord:
        """Return a copy of the record of the game being played; RuntimeError before a reset."""
        return replace(self.game.playing())

    @property
    def state_space(self) -> spaces.Box:
        """The ``Box`` of :meth:`state` (see the module docstring)."""
        return self.game.state_space

    def state(self) -> np.ndarray:
        """Return the global state for centralised critics (float32, see the module docstring)."""
        return self.game.state()


class raw_env(_Readouts, AECEnv):
    """The imitation game, AEC API: one phase of one game per step (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {
        "name": "imitation_game_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 2,
    }

    def __init__(
        self,
        num_agents: int = 2,
        feedback: bool = True,
        calibrated: bool = True,
        num_games: int = 10000,
        num_samples: int = 50,
        execution_noise: float = 0.05,
        observation_noise: float = 0.05,
        noise_mode: NoiseMode = "physical",
        reward: str = "verdict",
        pairing: str = "random",
        render_mode: str | None = None,
        obs_type: str = "dict",
        action_type: str = "metres",
        frame: str | None = None,
        max_cycles: int | None = None,
    ) -> None:
        super().__init__()
        if render_mode is not None and (
            not isinstance(render_mode, str) or render_mode not in self.metadata["render_modes"]
        ):
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.game = _Game(
            num_agents, feedback, calibrated, num_games, num_samples,
            execution_noise, observation_noise, noise_mode, reward, pairing,
            obs_type, action_type, frame, max_cycles,
        )  # fmt: skip
        self.render_mode = render_mode
        self.possible_agents = list(self.game.agents)
        self._human: dict[str, Any] = {}

    def observation_space(self, agent: str) -> spaces.Dict | spaces.Box:
        return self.game.observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self.game.action_space

    def body(self, agent: str) -> Body:
        """Return ``agent``'s body (arm, camera, noise, own stream); valid until the next reset."""
        if agent not in self.game.bodies:
            raise ValueError(
                f"unknown agent {agent!r} (or the env was not reset): {self.possible_agents}"
            )
        return self.game.bodies[agent]

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        self.game.reset(seed, options)
        self.agents = list(self.possible_agents)
        self.rewards = dict.fromkeys(self.agents, 0.0)
        self._cumulative_rewards = dict.fromkeys(self.agents, 0.0)
        self.terminations = dict.fromkeys(self.agents, False)
        self.truncations = dict.fromkeys(self.agents, False)
        self.infos: dict[str, dict[str, Any]] = {agent: {} for agent in self.agents}
        self._infos_empty = True
        self.agent_selection = self.game.actor

    def observe(self, agent: str) -> dict[str, Any] | np.ndarray:
        return self.game.observe(agent)

    @property
    def cumulative_rewards(self) -> dict[str, float]:
        """A copy of each agent's reward summed since it last acted (what ``last()`` reports for the
        acting agent); AttributeError before the first reset, like ``agents``."""
        if "_cumulative_rewards" not in self.__dict__:
            raise AttributeError("cumulative_rewards cannot be read before reset")
        return dict(self._cumulative_rewards)

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        game = self.game
        checked = game.game_action(agent, action)
        cumulative = self._cumulative_rewards
        cumulative[agent] = 0.0
        rewards, finished = game.advance(checked)
        self.rewards = rewards
        if finished is not None:
            self.infos = {a: dict(finished) for a in self.agents}
            self._infos_empty = False
        elif not self._infos_empty:  # the empty infos of the step before are kept, not remade
            self.infos = {a: {} for a in self.agents}
            self._infos_empty = True
        if game.games_played >= game.num_games or game.steps >= game.step_limit:  # game.over
            self.truncations = dict.fromkeys(self.agents, True)
            # dead steps visit every agent once, in order
            self.agent_selection = self.agents[0]
        else:
            self.agent_selection = game.actor
        for a, reward in rewards.items():  # AECEnv._accumulate_rewards, inlined
            cumulative[a] += reward
        if self.render_mode == "human":
            self.render()

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            return None
        frame = self.game.render_frame()
        if self.render_mode == "rgb_array":
            return frame
        _show(frame, self._human)
        return None

    def close(self) -> None:
        if self._human:
            import matplotlib.pyplot as plt

            plt.close("imitation_game_v0")
            self._human.clear()


class parallel_env(_Readouts, ParallelEnv):
    """The imitation game, parallel API: every agent acts at every step; one phase per step.

    Only the acting agent's action is read (all actions must still lie in the action space); every
    agent is present at every step, with the same spaces, as SuperSuit's vector wrappers require.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "imitation_game_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 2,
    }

    def __init__(self, *args: Any, render_mode: str | None = None, **kwargs: Any) -> None:
        if args:  # parallel_env(2) must not make 2 the render mode
            raise TypeError(
                f"parallel_env takes keyword arguments only (e.g. num_agents=2), got {args!r}"
            )
        unknown = set(kwargs) - set(_GAME_ARGUMENTS)
        if unknown:
            raise TypeError(
                f"unknown argument(s) {sorted(unknown)}; expected some of {list(_GAME_ARGUMENTS)}"
            )
        self._aec = raw_env(render_mode=render_mode, **kwargs)
        self.game = self._aec.game
        self.render_mode = render_mode
        self.possible_agents = list(self.game.agents)
        self.agents: list[str] = []

    def observation_space(self, agent: str) -> spaces.Dict | spaces.Box:
        return self.game.observation_space

    def action_space(self, agent: str) -> spaces.Box:
        return self.game.action_space

    def body(self, agent: str) -> Body:
        """Return ``agent``'s body (arm, camera, noise, own stream); valid until the next reset."""
        return self._aec.body(agent)

    def reset(self, seed: int | None = None, options: dict | None = None):
        self.game.reset(seed, options)
        self.agents = list(self.possible_agents)
        observations = {agent: self.game.observe(agent) for agent in self.agents}
        return observations, {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, Any]):
        if not isinstance(actions, Mapping):
            raise TypeError(
                f"actions must be a dict of agent name -> action, got {type(actions).__name__}"
            )
        if not self.agents:
            raise RuntimeError("step() called on a finished episode: call reset() first")
        missing = [agent for agent in self.agents if agent not in actions]
        if missing:
            raise ValueError(f"actions missing for {missing} (every agent acts at every step)")
        unknown = [agent for agent in actions if agent not in self.agents]
        if unknown:
            raise ValueError(f"actions given for unknown agent(s) {unknown}")
        checked = {agent: self.game.game_action(agent, actions[agent]) for agent in self.agents}
        rewards, finished = self.game.advance(checked[self.game.actor])
        infos = {agent: ({} if finished is None else dict(finished)) for agent in self.agents}
        done = self.game.over
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        observations = {agent: self.game.observe(agent) for agent in self.agents}
        if done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        return self._aec.render()

    def close(self) -> None:
        self._aec.close()


def env(**kwargs: Any) -> AECEnv:
    """Return the AEC environment with PettingZoo's order-enforcing wrapper (see module docstring)."""
    return _OrderEnforcing(raw_env(**kwargs))


def _checked_read(name: str) -> property:
    """A read of the wrapped env's ``name`` with the order check of PettingZoo's ``__getattr__``."""

    def read(self: _OrderEnforcing) -> Any:
        if not self._has_reset:
            raise AttributeError(f"{name} cannot be accessed before reset")
        return getattr(self.env, name)

    read.__name__ = name
    read.__doc__ = f"The wrapped env's ``{name}``; AttributeError before the first reset."
    return property(read)


class _OrderEnforcing(OrderEnforcingWrapper):
    """PettingZoo's order-enforcing wrapper, with the same checks, at a fraction of its cost.

    * A refused ``reset`` leaves it as it was: PettingZoo's marks the env as reset before resetting
      it, so after a refused reset (a bad seed) the next ``step`` would reach an env never reset.
    * The data the AEC loop reads at every step (``agents``, ``agent_selection``, the agents'
      dicts) are properties, and ``last`` asks the wrapped env once: PettingZoo's wrapper reaches
      each of them through two ``__getattr__`` calls (its order check, then the base wrapper's
      forward), which cost 40 % of a step of this env. The checks and errors are its own.
    """

    _has_reset: bool
    _has_updated: bool

    agents = _checked_read("agents")
    agent_selection = _checked_read("agent_selection")
    rewards = _checked_read("rewards")
    terminations = _checked_read("terminations")
    truncations = _checked_read("truncations")
    infos = _checked_read("infos")

    def last(
        self, observe: bool = True
    ) -> tuple[dict[str, Any] | np.ndarray | None, float, bool, bool, dict[str, Any]]:
        """Return the acting agent's observation, cumulative reward, termination, truncation and
        info, as PettingZoo's ``last``; AttributeError before the first reset."""
        if not self._has_reset:
            raise AttributeError("agent_selection cannot be accessed before reset")
        return self.env.last(observe)

    @property
    def has_reset(self) -> bool:
        """Whether the env has been reset (successfully) at least once: before, PettingZoo's
        order checks refuse ``step``, ``observe``, ``render``, ``state`` and the agents' data."""
        return self._has_reset

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        has_reset, has_updated = self._has_reset, self._has_updated
        try:
            super().reset(seed=seed, options=options)
        except BaseException:
            self._has_reset, self._has_updated = has_reset, has_updated
            raise
