"""The imitation game (Jansen, De Vylder, de Boer, Belpaeme, 2003) as a PettingZoo environment.

| Import             | ``from imitation_env import imitation_game_v0``          |
|--------------------|----------------------------------------------------------|
| Actions            | Continuous                                               |
| Parallel API       | Yes (``imitation_game_v0.parallel_env``)                 |
| Vector API         | Yes (``imitation_game_v0.vector_env``, flat modes)       |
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

``intents=M > 0`` (default 0: none of this, the spaces above unchanged): every game draws, when it
starts, an *intent* uniformly in ``[0, M)`` from a stream of its own
(:func:`~imitation_env.seeding.named_stream` of the ``reset`` seed, named
:data:`INTENT_STREAM`; a reset without a seed continues it, as
the game's stream). The initiator observes it in ``DEMONSTRATE``: the paper's initiator "selects a
random action category" from its own stream, which a deterministic learned policy does not have,
and without it demonstrates one motion. The Dict observation has one more key, ``"intent"``:
``Box(0, 1, (M,), float32)`` (a Box, as the flat encoding, rather than ``MultiBinary``: it is a
one-hot to feed a network), the one-hot of the game's intent for the initiator in ``DEMONSTRATE``,
zeros at every other turn and for every other agent. The flat observation appends the same ``M``
components at its end, each in ``[0, 1]``: ``Box(low, high, (14 + 3 T + M,), float32)``.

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
  ``discrimination_window`` (W, default 32) executed demonstrations as initiator (world frame); it
  clusters them with this game's demonstration into distinct motions (DTW within a threshold tied
  to the execution noise, :func:`~imitation_env.motions.same_motion_threshold`: 0.225 m at the
  default 5% physical noise); the imitation succeeds by ground truth when the recent demonstration
  nearest to it is the motion demonstrated; the reward is ``log2(k)`` when it succeeds and the
  demonstration repeats one of the ``k`` motions the initiator has shown at least twice, else 0. It
  depends on no agent's judgement, and neither one repeated motion (``log2(1) = 0``) nor
  never-repeated motions nor an imitation that ignores O1 earns it; a larger repertoire of
  repeated, imitable motions earns more (up to ``log2((W + 1) // 2)`` bits: 4 with the window of
  32, 5 with 64). The verdict action is still read, observed in ``FEEDBACK`` and reported as
  ``"success"``, but does not enter this reward.

*Similarity shaping* (``reward="discrimination"`` only; default off): with ``similarity=w > 0``
both players' reward at the step that ends a game also gets ``-w_t * distance`` (the game's DTW
distance, metres, as in the info). The bits are zero until imitators copy and initiators repeat
distinct motions, so a learner starting at random sees no gradient; this dense term teaches copying
first (alone it rewards a single motion, which the bits do not). ``w_t``, the weight of the
environment's step ``t`` counted from 0 over its whole life (every reset, not per episode; a refused
step is not counted), is ``w + (similarity_end - w) * min(1, t / similarity_horizon)``:
``similarity_end`` (default None: ``w`` throughout) anneals it linearly, so that the shaping can
leave the motions to the bits later. ``env.unwrapped.similarity_weight`` is the next step's.

Infos
-----
At the step that ends a game, every agent's info is ``{"game": k, "initiator": name, "imitator": name,
"success": bool, "distance": float}`` (``k`` counts from 0; ``distance`` as in the similarity reward,
positive); ``{}`` at every other step. With ``reward="discrimination"`` the info also has
``"ground_truth": bool`` (the imitation succeeds by ground truth) and ``"bits": float`` (the reward,
without the similarity shaping). With ``intents > 0`` it also has ``"intent": int``, the game's
intent.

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
The keyword arguments of ``env``, ``raw_env`` and ``parallel_env`` are the fields of
:class:`GameConfig`, with its defaults, and ``render_mode`` (``None``, ``"rgb_array"`` or
``"human"``); ``make(config)`` builds any of the three from a :class:`GameConfig`. In short:
``num_agents`` (2 to :data:`MAX_NUM_AGENTS`, default 2), ``feedback`` (default True: section 3;
False: section 5.2), ``calibrated`` (default True), ``num_games`` (default 10000, the paper's
run), ``num_samples`` (T, default 50), ``execution_noise`` and ``observation_noise`` (default 0.05,
the paper's "noise (e.g. 5%)"), ``noise_mode`` (``"physical"``, default, ``"range"``,
``"relative"`` or ``"stereo"``: see :mod:`imitation_env.noise`), ``layout`` (``"shared"``, default:
every arm and head at one place; ``"facing"``: the robots around a table, each head above its own
base, see :mod:`imitation_env.vision`), ``reward``,
``pairing``, ``obs_type``, ``action_type``, ``frame``, ``max_cycles``, ``intents`` (default 0, at most
:data:`MAX_INTENTS`), ``similarity`` (default 0.0), ``similarity_end`` (default None) and
``similarity_horizon`` (default 1), ``discrimination_window`` (default 32): :class:`GameConfig`
documents each. A shaping weight or a window with a reward other than ``"discrimination"`` raises
ValueError.
Booleans must be ``bool`` (or ``numpy.bool_``), integers any integral type but a bool; a value of
the wrong type raises TypeError, one out of range ValueError, naming the argument; an unknown
argument raises TypeError listing the valid ones. ``reset(seed=...)`` takes ``None`` or any
integer >= 0 (numpy integers included, bools not) and ``options`` ``None`` or a dict; a refused
reset (or step, or constructor) changes nothing: the env stays in its previous valid state.

Version history
---------------
* v0: initial release. ``reward="discrimination"`` added later (an option; the defaults, spaces and
  every other reward are unchanged).
* v0, later options for MARL libraries: ``obs_type="flat"``, ``action_type="normalized"``,
  ``frame``, ``max_cycles``, ``state()`` and ``state_space``. The defaults (``"dict"``,
  ``"metres"``) are unchanged: same seeds, same observations, same results.
* v0, later: :class:`GameConfig` and ``make(config)``; every real action dtype is accepted
  (float16 and longdouble are read as float64). Same seeds, same results.
* v0, later options for the learned-population task: ``intents`` (the initiator's intent in its
  ``DEMONSTRATE`` observation, the ``"intent"`` info) and the similarity shaping (``similarity``,
  ``similarity_end``, ``similarity_horizon``). The defaults (0, 0.0, None, 1) are unchanged: same
  spaces, same seeds, same results.
* v0, later: ``vector_env(num_envs, **kwargs)`` (:class:`ImitationGameVectorEnv`), N copies of
  the flat, normalised parallel env stepped together by compiled kernels, each copy bit for bit
  its ``parallel_env``. Same seeds, same results.
* v0, later options for the physical set-up: ``layout="facing"`` (each agent's base and stereo head
  at its own place; the ``"trajectory"`` it observes of its partner is the partner's gripper seen
  across the table; ``GameRecord`` trajectories in the world frame) and ``noise_mode="stereo"``
  (a pinhole stereo pair with the SVS heads' baseline, image and disparity step). The defaults
  (``"shared"``, ``"physical"``) are unchanged: same spaces, same seeds, same results.
* v0, later: ``vector_env(num_envs, num_threads=k)`` steps the copies in k threads (default 1).
  Same seeds, same results, for every k.
"""

from __future__ import annotations

from typing import Literal

from pettingzoo import AECEnv

from imitation_env.body import ACTION_SIZE
from imitation_env.imitation_game.actions import action_bounds
from imitation_env.imitation_game.aec import env, raw_env
from imitation_env.imitation_game.config import (
    ACTION_TYPES,
    FRAMES,
    LAYOUTS,
    MAX_DISCRIMINATION_WINDOW,
    MAX_INTENTS,
    MAX_NUM_AGENTS,
    MAX_NUM_SAMPLES,
    NOISE_MODES,
    OBS_TYPES,
    PAIRINGS,
    REWARDS,
    GameConfig,
    checked_arguments,
    checked_seed,
)
from imitation_env.imitation_game.core import INTENT_STREAM, GameRecord
from imitation_env.imitation_game.order import OrderEnforcing
from imitation_env.imitation_game.parallel import parallel_env
from imitation_env.imitation_game.vector import (
    SEATS,
    ActingStep,
    ImitationGameVectorEnv,
    vector_env,
)
from imitation_env.protocol import VERDICT_INDEX, Phase, Verdict, make_action

__all__ = [
    "ACTION_SIZE",
    "ACTION_TYPES",
    "APIS",
    "FRAMES",
    "INTENT_STREAM",
    "LAYOUTS",
    "MAX_DISCRIMINATION_WINDOW",
    "MAX_INTENTS",
    "MAX_NUM_AGENTS",
    "MAX_NUM_SAMPLES",
    "NOISE_MODES",
    "OBS_TYPES",
    "PAIRINGS",
    "REWARDS",
    "SEATS",
    "VERDICT_INDEX",
    "ActingStep",
    "GameConfig",
    "GameRecord",
    "ImitationGameVectorEnv",
    "Phase",
    "Verdict",
    "action_bounds",
    "checked_arguments",
    "checked_seed",
    "env",
    "make",
    "make_action",
    "parallel_env",
    "raw_env",
    "vector_env",
]

APIS = ("aec", "raw", "parallel")
"""What :func:`make` builds: ``env()``, ``raw_env`` (no order checks) or ``parallel_env``."""


def make(
    config: GameConfig,
    api: Literal["aec", "raw", "parallel"] = "aec",
    render_mode: str | None = None,
) -> AECEnv | raw_env | parallel_env:
    """Return the environment of ``config``: ``api="aec"`` as :func:`env` (order-checked),
    ``"raw"`` as :class:`raw_env`, ``"parallel"`` as :class:`parallel_env`."""
    if api not in APIS:
        raise ValueError(f"api must be one of {APIS}, got {api!r}")
    if api == "parallel":
        return parallel_env.from_config(config, render_mode)
    raw = raw_env.from_config(config, render_mode)
    return raw if api == "raw" else OrderEnforcing(raw)
