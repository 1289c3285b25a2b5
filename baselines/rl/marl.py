"""Multi-agent PPO on the discrimination task: IPPO and MAPPO (TorchRL), shared IPPO (SB3 + SuperSuit).

The population plays the game with ``reward="discrimination"`` (:mod:`imitation_env.motions`),
the environment's intents (``intents=``) and its similarity shaping (``similarity=``,
:func:`game_settings`), as one group ``"agent"`` of ``N`` agents (:func:`make_env`):
``num_envs`` copies of the vector game as one batched TorchRL env
(:class:`~imitation_env.torchrl.ImitationGameTorchRLEnv`; ``seats="acting"`` for a group of the
acting seat alone), or, with ``num_envs=0``, the parallel game (:func:`parallel_game`), every seat
through the flat encoding (:class:`~imitation_env.flat.FlatSeatsParallel`), wrapped by TorchRL's
``PettingZooWrapper``. The networks are TorchRL's ``MultiAgentMLP``:

* the actor: per-agent input (its own observation), a ``TanhNormal`` head on the ``[-1, 1]^7``
  flat action; ``shared=True`` one set of parameters for every agent (parameter sharing), else
  one per agent;
* the critic: ``critic="ippo"`` (independent: each agent's value from its own observation, shared
  or not as the actor); ``"mappo"`` (centralised on the environment's global ``state()``, which
  TorchRL's ``PettingZooWrapper(return_state=True)`` puts at the root key ``"state"``: one MLP
  from the state to every agent's value, as BenchMARL's MAPPO does when a task has a state); or
  ``"mappo-obs"`` (centralised on all agents' observations concatenated, TorchRL's
  ``MultiAgentMLP(centralised=True)``, shared or not as the actor).

``intent_init=True`` (both libraries): before training, the actor is fitted so that each intent
demonstrates a random reachable motion of its own (:func:`intent_motions`, :func:`fit_intents`
on observations of the training game, :func:`intent_observations`), and every other turn keeps
its initial action. It supplies what the paper's agents get from random category invention: a
repertoire of distinct motions to start from. What is then learned is imitating them and keeping
them apart. Under shared parameters every agent maps an intent to the same motion (one network,
no agent identity in the observation), so the starting repertoire is shared; with per-agent
parameters each agent draws its own motions.

``identity=True`` appends each seat's identity, a one-hot of its agent index
(:mod:`baselines.rl.identity`), to its observation, in training and in the seats of
:func:`population` and :func:`sb3_population`: a shared network can then act differently per agent.

:func:`train` runs clipped PPO with GAE (TorchRL's ``ClipPPOLoss``), one process, CPU.
:func:`population` turns a trained actor into :class:`~baselines.rl.intent.IntentPolicy` seats of
the AEC game (deterministic: the ``TanhNormal``'s mode), so a learned population is measured and
played next to the paper's agents; :func:`save` and :func:`load_population` store and restore it
(``model.pt``: the actor's and critic's weights and the configuration).

``library="sb3"``: one Stable-Baselines3 PPO model for every seat, IPPO with parameter sharing
(SB3 has no centralised critic or per-agent models), over the acting seats of ``num_envs``
copies of the vector game (:class:`~imitation_env.sb3.ActingSeatsVecEnv`) or, with
``num_envs=0``, over the same game and wrappers through SuperSuit's vector env
(``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1``). ``benchmarks/bench_training.py``
measures both libraries' throughput.
:func:`train_sb3` trains it, :func:`sb3_population` seats it.

torch, tensordict, TorchRL, Stable-Baselines3 and SuperSuit are imported when these functions run
(the ``rl`` extra).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, get_args

import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from baselines.rl.identity import IdentityParallel, with_identity
from baselines.rl.intent import IntentPolicy
from imitation_env import checks, imitation_game_v0
from imitation_env.flat import FlatSeatsParallel
from imitation_env.motions import DISCRIMINATION_WINDOW
from imitation_env.noise import NoiseMode
from imitation_env.seeding import named_stream

__all__ = [
    "MINIBATCH",
    "RENAMED",
    "VECTOR_ROLLOUT",
    "GameTotals",
    "MarlConfig",
    "VectorTotals",
    "acting_advantages",
    "build_modules",
    "collector_options",
    "fit_intents",
    "game_settings",
    "group_size",
    "held_out_settings",
    "intent_motions",
    "intent_observations",
    "load_population",
    "make_env",
    "noise_settings",
    "parallel_game",
    "population",
    "ppo_minibatch",
    "ppo_update",
    "read_checkpoint",
    "save",
    "sb3_model",
    "sb3_population",
    "sb3_ppo",
    "scalar",
    "seeded_vec_env",
    "spec_sizes",
    "train",
    "train_sb3",
]

CRITICS = ("ippo", "mappo", "mappo-obs")
LIBRARIES = ("torchrl", "sb3")


@dataclass
class MarlConfig:
    """One training run. ``frames``: environment steps (one phase of one game each).

    ``minibatch``: transitions per PPO minibatch; None, the library's default
    (:data:`MINIBATCH`: TorchRL 500 environment steps, every seat's transition of each; SB3 256
    of its transitions).

    ``normalize_advantage`` (``library="torchrl"``): ``ClipPPOLoss`` standardises each minibatch's
    advantages, as Stable-Baselines3's PPO always does; ``docs/LEARNED.md`` says which of its
    TorchRL runs trained without.

    ``similarity``: the weight of the training's similarity shaping (the environment's
    ``similarity`` argument), annealed linearly to ``similarity_end`` over the ``frames`` when that
    is set.

    The settings the environment has too carry its names and defaults: ``num_agents``,
    ``num_games`` (games per training episode), ``num_samples`` (T), ``intents``,
    ``discrimination_window``, ``execution_noise``, ``observation_noise`` and ``noise_mode``.

    ``num_envs``: 0 trains on the parallel game (SB3: SuperSuit's vector env, every seat a
    transition, the idle ones too; TorchRL: its ``PettingZooWrapper``); N > 0 on
    ``vector_env(num_envs=N)`` of the same settings (SB3: the acting seats,
    :class:`imitation_env.sb3.ActingSeatsVecEnv`, rollouts of :data:`VECTOR_ROLLOUT` transitions;
    TorchRL: :class:`imitation_env.torchrl.ImitationGameTorchRLEnv`, every seat, the batch of
    ``frames_per_batch`` steps made ``frames_per_batch / N`` steps of every copy).
    ``num_threads`` (with ``num_envs > 0``): the threads the vector env steps its copies with
    (``vector_env(num_threads=...)``; the same values for every number, a shorter step).

    ``acting_seats`` (``library="torchrl"`` with ``num_envs > 0``): the policy loss reads only the
    acting seats' transitions: the idle seats' advantages are set to 0 and the acting seats' are
    standardised over each batch (with ``normalize_advantage``) instead of over each minibatch;
    the value loss and the entropy bonus still read every seat, and every seat's step is still
    computed.

    ``seats`` (``library="torchrl"`` with ``num_envs > 0``): ``"every"``, the group of every seat
    of each copy; ``"acting"``, only the seat that acts (``ImitationGameTorchRLEnv(seats=
    "acting")``, the stream SB3 trains on with ``num_envs > 0``: each step's reward credited to
    the seat that acted, the next observation the next acting seat's), so that the networks
    compute one row per copy per step instead of ``num_agents``; shared parameters only.

    ``initial_motions`` (with ``intent_init``): how many distinct motions the intents start at
    (intent ``k`` at motion ``k mod initial_motions``, :func:`intent_motions`); None, one per
    intent. ``invent_every``: every that many frames (checked after each TorchRL batch, or each
    SB3 chunk of 20,480 transitions), the intents whose motion merged into a lower intent's get a
    fresh random motion (:class:`baselines.rl.invention.Invention`); 0, never.
    """

    library: str = "torchrl"
    num_agents: int = 2
    critic: str = "ippo"
    shared: bool = True
    intents: int = 8
    frames: int = 60_000
    frames_per_batch: int = 2_000
    num_games: int = 50
    epochs: int = 8
    minibatch: int | None = None
    learning_rate: float = 1e-3
    gamma: float = 0.9
    lmbda: float = 0.9
    clip: float = 0.2
    entropy: float = 1e-3
    normalize_advantage: bool = True
    initial_scale: float = 0.3
    cells: int = 128
    similarity: float = 0.5
    similarity_end: float | None = None
    intent_init: bool = False
    initial_motions: int | None = None
    invent_every: int = 0
    acting_seats: bool = False
    seats: str = "every"
    identity: bool = False
    num_samples: int = 50
    discrimination_window: int = DISCRIMINATION_WINDOW
    execution_noise: float = 0.05
    observation_noise: float = 0.05
    noise_mode: NoiseMode = "physical"
    num_envs: int = 0
    num_threads: int = 1
    seed: int = 0
    log_dir: str | None = None

    def __post_init__(self) -> None:
        checks.choice("critic", self.critic, CRITICS)
        checks.choice("library", self.library, LIBRARIES)
        for name in ("shared", "intent_init", "identity", "normalize_advantage", "acting_seats"):
            checks.boolean(name, getattr(self, name))
        if self.library == "sb3" and (self.critic != "ippo" or not self.shared):
            raise ValueError("library='sb3' trains shared-parameter IPPO only")
        checks.integer("num_agents", self.num_agents, 2)
        for name in ("frames", "frames_per_batch", "num_games", "epochs"):
            checks.integer(name, getattr(self, name), 1)
        if self.minibatch is not None:
            checks.integer("minibatch", self.minibatch, 1)
        checks.integer("intents", self.intents, 0)
        checks.number("similarity", self.similarity, 0)
        for name in ("execution_noise", "observation_noise"):
            checks.number(name, getattr(self, name), 0)
        checks.choice("noise_mode", self.noise_mode, get_args(NoiseMode))
        checks.integer(
            "discrimination_window",
            self.discrimination_window,
            1,
            imitation_game_v0.MAX_DISCRIMINATION_WINDOW,
        )
        if self.similarity_end is not None:
            checks.number("similarity_end", self.similarity_end, 0)
        if self.library == "torchrl" and self.frames_per_batch % ppo_minibatch(self):
            raise ValueError("frames_per_batch must be a multiple of minibatch")
        if self.intent_init and self.intents < 2:
            raise ValueError("intent_init needs at least 2 intents")
        if self.initial_motions is not None:
            checks.integer("initial_motions", self.initial_motions, 1, max(self.intents, 1))
            if not self.intent_init:
                raise ValueError("initial_motions sets the intent_init's motions: set intent_init")
        checks.integer("invent_every", self.invent_every, 0)
        if self.invent_every and self.intents < 2:
            raise ValueError("invent_every needs at least 2 intents")
        checks.integer("num_envs", self.num_envs, 0)
        checks.integer("num_threads", self.num_threads, 1)
        if self.num_threads > max(self.num_envs, 1):
            raise ValueError(
                "num_threads applies to num_envs > 0 (the vector env), at most one per copy"
            )
        checks.choice("seats", self.seats, imitation_game_v0.SEATS)
        if self.seats == "acting" and (
            self.library != "torchrl" or not self.num_envs or not self.shared or self.acting_seats
        ):
            raise ValueError(
                "seats='acting' applies to library='torchrl' with num_envs > 0 and shared "
                "parameters, without acting_seats (which masks every seat's view)"
            )
        if self.acting_seats and (self.library != "torchrl" or not self.num_envs):
            raise ValueError(
                "acting_seats applies to library='torchrl' with num_envs > 0 (the vector game's "
                "acting mask); SB3 with num_envs > 0 trains on the acting seats already"
            )
        if self.num_envs and self.identity:
            raise ValueError("num_envs > 0 (the vector env) trains without identity")
        if self.num_envs and self.library == "torchrl" and self.frames_per_batch % self.num_envs:
            raise ValueError(
                "frames_per_batch must be a multiple of num_envs (steps of every copy)"
            )


class GameTotals(BaseParallelWrapper):
    """Counts the games of a parallel game, their bits and their distances (m), from the infos.

    ``totals``: ``{"games", "bits", "distance"}`` summed over every game finished since it was
    made (every reset); the environment's own rewards and observations pass unchanged.
    """

    def __init__(self, env: ParallelEnv) -> None:
        super().__init__(env)
        self.totals = {"games": 0, "bits": 0.0, "distance": 0.0}

    def step(self, actions: dict[str, Any]):
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        info = next((i for i in infos.values() if i), None)
        if info is not None:
            self.totals["games"] += 1
            self.totals["bits"] += info["bits"]
            self.totals["distance"] += info["distance"]
        return observations, rewards, terminations, truncations, infos


MINIBATCH = {"torchrl": 500, "sb3": 256}
"""Each library's PPO minibatch when ``MarlConfig.minibatch`` is None (transitions)."""


def ppo_minibatch(config: MarlConfig) -> int:
    """Return the transitions of one PPO minibatch of ``config``'s training."""
    return MINIBATCH[config.library] if config.minibatch is None else config.minibatch


def game_settings(config: MarlConfig, copies: int = 1) -> dict[str, Any]:
    """Return the environment arguments of the training game: ``reward="discrimination"`` with
    ``config``'s intents, shaping, population, games, samples, noise and window.

    ``copies``: how many copies of it the training steps side by side (each makes
    ``config.frames / copies`` steps, the horizon of an annealed shaping weight).
    """
    return {
        "num_agents": config.num_agents,
        "num_games": config.num_games,
        "num_samples": config.num_samples,
        **noise_settings(config),
        "reward": "discrimination",
        "intents": config.intents,
        "similarity": config.similarity,
        "similarity_end": config.similarity_end,
        "similarity_horizon": max(1, config.frames // copies),
        "discrimination_window": config.discrimination_window,
    }


def parallel_game(config: MarlConfig, copies: int = 1) -> GameTotals:
    """The training game (:func:`game_settings`): parallel, flat seats (and identities), its games
    counted (:class:`GameTotals`)."""
    game = imitation_game_v0.parallel_env(**game_settings(config, copies))
    # The seats' wrapper over the Dict game: the env's obs_type="flat" encodings bit for bit.
    seats: ParallelEnv = FlatSeatsParallel(game)
    if config.identity:
        seats = IdentityParallel(seats)
    return GameTotals(seats)


def noise_settings(config: MarlConfig) -> dict[str, Any]:
    """Return the environment's noise arguments of ``config`` (levels as fractions, the mode)."""
    return {
        "execution_noise": config.execution_noise,
        "observation_noise": config.observation_noise,
        "noise_mode": config.noise_mode,
    }


def held_out_settings(config: MarlConfig) -> dict[str, Any]:
    """Return the environment arguments, besides the population and T, that a held-out measure of
    ``config``'s population plays with: the training game's noise and discrimination window."""
    return {**noise_settings(config), "discrimination_window": config.discrimination_window}


INTENT_MARGIN = 0.9
"""Initial intent motions keep their points inside ``[-0.9, 0.9]^3`` (normalised): a ``TanhNormal``
actor cannot reach the box's faces, and a Gaussian one is clipped there."""


def intent_motions(config: MarlConfig, groups: int = 1) -> np.ndarray:
    """Return ``(groups, intents, 6)`` float32 initial motions (normalised units, action frame).

    The learned analogue of the paper's random category invention (``intent_init``): each motion is
    a start and an end gripper point drawn uniformly from the default arm's reachable volume
    (:func:`reachable_motions`). One set per group (a group: every agent under shared parameters,
    else each agent), from a stream seeded by ``config.seed`` alone. With
    ``config.initial_motions = m`` each group draws ``m`` motions and intent ``k`` starts at motion
    ``k mod m`` (a starting repertoire smaller than the intents).
    """
    checks.integer("groups", groups, 1)
    # named after the training seed, apart from the training game's streams
    rng = named_stream(config.seed, 0x1E7)
    drawn = config.initial_motions or config.intents
    motions = reachable_motions(rng, groups * drawn, training_action_space(config))
    slots = np.arange(config.intents) % drawn
    return motions.reshape(groups, drawn, 6)[:, slots]


def training_action_space(config: MarlConfig) -> Any:
    """Return the training game's action space (every seat's ``Box(7)``, metres)."""
    game = imitation_game_v0.parallel_env(
        num_agents=config.num_agents, num_samples=config.num_samples
    )
    return game.action_space("agent_0")


def reachable_motions(rng: np.random.Generator, count: int, action_space: Any) -> np.ndarray:
    """Return ``(count, 6)`` float32 random motions (normalised units of ``action_space``).

    Each is a start and an end gripper point drawn uniformly from the default arm's reachable
    volume (:meth:`imitation_env.robot.Arm.sample_reachable`, world frame = action frame),
    normalised as the flat actions are (:func:`imitation_env.flat.normalise_points`); points outside
    ``INTENT_MARGIN`` are drawn again.
    """
    from imitation_env.flat import normalise_points
    from imitation_env.robot import Arm

    arm = Arm()
    wanted = count * 2
    points = np.empty((0, 3))
    while len(points) < wanted:
        unit = normalise_points(arm.sample_reachable(rng, wanted), action_space)
        points = np.concatenate([points, unit[np.abs(unit).max(axis=1) <= INTENT_MARGIN]])
    return points[:wanted].reshape(count, 6).astype(np.float32)


def intent_observations(config: MarlConfig, episodes: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(observations (n, D) float32, intents (n,) int64)`` of the training game.

    Every agent's flat observation (with its intent) at every step of ``episodes`` episodes played
    with uniform random actions, seeded by ``config.seed``, and of as many more as it takes for
    every intent to be drawn at least once (so that each intent has observations to be fitted
    and read at); ``intents`` is the intent drawn in ``DEMONSTRATE``, -1 at the other turns.
    """
    from imitation_env.imitation_game_v0 import Phase
    from imitation_env.seeding import child_seed

    checks.integer("episodes", episodes, 1)
    env = parallel_game(config)
    rng = named_stream(config.seed, 0x0B5)
    observations: list[np.ndarray] = []
    intents: list[int] = []
    played = 0
    while played < episodes or len(set(intents)) < config.intents + 1:
        played += 1
        obs, _ = env.reset(seed=child_seed(rng))
        while env.agents:
            for agent in env.agents:
                observations.append(obs[agent])
                demonstrating = int(np.argmax(obs[agent][: len(Phase)])) == Phase.DEMONSTRATE
                # the intent's components come last, or before the identity's
                end = len(obs[agent]) - (config.num_agents if config.identity else 0)
                intent = obs[agent][end - config.intents : end]
                intents.append(int(np.argmax(intent)) if demonstrating and config.intents else -1)
            actions = {a: rng.uniform(-1, 1, 7).astype(np.float32) for a in env.agents}
            obs, *_ = env.step(actions)
    return np.asarray(observations, np.float32), np.asarray(intents, np.int64)


def fit_intents(
    mean: Callable[[Any], Any],
    parameters: Any,
    observations: np.ndarray,
    intents: np.ndarray,
    targets: np.ndarray,
    steps: int = 400,
    learning_rate: float = 3e-3,
) -> float:
    """Initialise a policy so that intent k demonstrates ``targets[:, k]``; return the residual.

    ``mean(observations)`` is the policy's deterministic action ``(n, groups, 7)`` (torch, with
    gradients to ``parameters``); ``targets`` ``(groups, intents, 6)`` (:func:`intent_motions`).
    Adam on the mean squared error: at ``DEMONSTRATE`` observations (``intents >= 0``) the motion
    part towards the intent's target, at every other observation the whole action towards its
    value before the fit (so the other turns start where they would have). Returns the root mean
    square error (normalised units) of the motions left at the end.
    """
    import torch

    obs = torch.as_tensor(observations)
    index = torch.as_tensor(intents)
    demo = index >= 0
    goal_motions = torch.as_tensor(targets).permute(1, 0, 2)[index[demo]]  # (d, groups, 6)
    with torch.no_grad():
        goal = mean(obs).clone()
        goal[demo, :, :6] = goal_motions
    optimiser = torch.optim.Adam(parameters, learning_rate)
    for _ in range(steps):
        optimiser.zero_grad()
        loss = ((mean(obs) - goal) ** 2).mean()
        loss.backward()
        optimiser.step()
    with torch.no_grad():
        residual = mean(obs)[demo, :, :6] - goal_motions
    return float(residual.pow(2).mean().sqrt())


class VectorTotals:
    """A vector env that counts the games its copies finish, their bits and their distances (m).

    ``totals`` as :class:`GameTotals`', from the game-end infos of every step (a game that ends an
    episode reports in ``final_info``); everything else is the vector env's.
    """

    def __init__(self, env: Any) -> None:
        self.env = env
        self.totals = {"games": 0, "bits": 0.0, "distance": 0.0}

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def step(self, actions: Any) -> tuple[Any, ...]:
        """Step the vector env and count the games that ended; return its step's results."""
        result = self.env.step(actions)
        infos = result[4]
        for source in (infos, infos.get("final_info", {})):
            if "bits" in source:
                ended = source["_bits"]
                self.totals["games"] += int(ended.sum())
                self.totals["bits"] += float(source["bits"][ended].sum())
                self.totals["distance"] += float(source["distance"][ended].sum())
        return result


def make_env(config: MarlConfig, seed: int):
    """Return ``(env, game)``: the TorchRL env of the training game and the game, whose
    ``totals`` count the games played, their bits and distances: :func:`parallel_game` through
    TorchRL's ``PettingZooWrapper`` (``config.num_envs == 0``), else ``config.num_envs`` copies of
    the vector game (:class:`VectorTotals`) as one batched env."""
    if config.num_envs:
        from imitation_env.torchrl import ImitationGameTorchRLEnv

        vector = VectorTotals(
            imitation_game_v0.vector_env(
                config.num_envs, config.num_threads, **game_settings(config, config.num_envs)
            )
        )
        # the state only for the critic that reads it, as PettingZooWrapper below
        batched = ImitationGameTorchRLEnv(
            env=vector, seats=config.seats, return_state=config.critic == "mappo"
        )
        batched.set_seed(seed)
        return batched, vector
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    game = parallel_game(config)
    env = PettingZooWrapper(
        env=game,
        categorical_actions=False,
        use_mask=False,
        return_state=config.critic == "mappo",
        seed=seed,
    )
    return env, game


def spec_sizes(env: Any) -> tuple[int, int | None]:
    """Return ``(observation size, state size or None)`` of a :func:`make_env` TorchRL env."""
    observation = int(env.observation_spec["agent", "observation"].shape[-1])
    state = env.observation_spec.get("state", None)
    return observation, None if state is None else int(state.shape[-1])


def group_size(config: MarlConfig) -> int:
    """Return the seats of the TorchRL group ``"agent"`` of ``config``'s training env: 1 with
    ``seats="acting"``, else ``num_agents``."""
    return 1 if config.seats == "acting" else config.num_agents


def build_modules(
    config: MarlConfig,
    observation_size: int,
    action_size: int = 7,
    state_size: int | None = None,
):
    """Return ``(actor, critic)`` TensorDict modules over the group ``"agent"`` (of
    :func:`group_size` seats).

    ``state_size``: the length of the environment's ``state()``, needed by ``critic="mappo"``
    (whose critic reads the root key ``"state"`` and writes ``("agent", "state_value")``).
    """
    import torch
    from tensordict.nn import TensorDictModule
    from tensordict.nn.distributions import NormalParamExtractor
    from torchrl.data import Bounded
    from torchrl.modules import MLP, MultiAgentMLP, ProbabilisticActor, TanhNormal

    seats = group_size(config)
    actor_net = torch.nn.Sequential(
        MultiAgentMLP(
            n_agent_inputs=observation_size,
            n_agent_outputs=2 * action_size,
            n_agents=seats,
            centralised=False,
            share_params=config.shared,
            depth=2,
            num_cells=config.cells,
            activation_class=torch.nn.Tanh,
        ),
        NormalParamExtractor(scale_mapping=f"biased_softplus_{config.initial_scale}"),
    )
    spec = Bounded(-1.0, 1.0, (seats, action_size))
    actor = ProbabilisticActor(
        TensorDictModule(
            actor_net,
            in_keys=[("agent", "observation")],
            out_keys=[("agent", "loc"), ("agent", "scale")],
        ),
        spec=spec,
        in_keys=[("agent", "loc"), ("agent", "scale")],
        out_keys=[("agent", "action")],
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True,
        log_prob_key=("agent", "sample_log_prob"),
    )
    if config.critic == "mappo":
        if state_size is None:
            raise ValueError("critic='mappo' needs the state's size, got None")
        checks.integer("state_size", state_size, 1)
        net = torch.nn.Sequential(
            MLP(
                in_features=state_size,
                out_features=seats,
                depth=2,
                num_cells=config.cells,
                activation_class=torch.nn.Tanh,
            ),
            torch.nn.Unflatten(-1, (seats, 1)),  # (..., N) -> (..., N, 1), per seat
        )
        critic = TensorDictModule(net, in_keys=["state"], out_keys=[("agent", "state_value")])
        return actor, critic
    critic = TensorDictModule(
        MultiAgentMLP(
            n_agent_inputs=observation_size,
            n_agent_outputs=1,
            n_agents=seats,
            centralised=config.critic == "mappo-obs",
            share_params=config.shared,
            depth=2,
            num_cells=config.cells,
            activation_class=torch.nn.Tanh,
        ),
        in_keys=[("agent", "observation")],
        out_keys=[("agent", "state_value")],
    )
    return actor, critic


def train(
    config: MarlConfig,
    on_batch: Callable[[dict[str, float], Any], None] | None = None,
    logger: Any = None,
) -> tuple[Any, Any, dict[str, Any]]:
    """Train ``config``; return ``(actor, critic, stats)``.

    ``on_batch(point, actor)`` is called after every batch with ``{"frames", "bits_per_game",
    "seconds"}`` (training bits per game on that batch, stochastic actions) and, with intents,
    ``"intent_motions"`` (the distinct motions the actor's intents demonstrate after the batch,
    :class:`~baselines.rl.invention.Invention`); ``logger``: a
    ``torch.utils.tensorboard.SummaryWriter`` or ``None``. ``stats``: ``"frames"``,
    ``"train_seconds"`` (wall clock of sampling, updates and inventions), ``"curve"`` (the
    points), ``"intent_fit_residual"``, ``"skipped_minibatches"`` (minibatches left out because
    their gradient was not finite), ``"intent_motions_start"`` and ``"intent_motions_end"``
    (the intents' distinct motions before and after training; None without intents) and
    ``"redrawn"`` (intents given a fresh motion by ``invent_every``).

    The steps, in this order (the seed's random streams are drawn in it): the environment and
    the networks, the intents' initial fit (``intent_init``), the collector and its buffer
    (:func:`_collector`), the loss (:func:`_ppo_loss`); then per batch one PPO update
    (:func:`ppo_update`) and the batch's training statistics (:func:`_batch_point`).
    """
    import torch
    from tensordict.nn import set_composite_lp_aggregate

    set_composite_lp_aggregate(False).set()
    torch.manual_seed(config.seed)
    env, game = make_env(config, config.seed)
    seen = dict(game.totals)
    observation_size, state_size = spec_sizes(env)
    actor, critic = build_modules(config, observation_size, state_size=state_size)
    mean, parameters = _torchrl_mean(config, actor)
    residual = _fit_initial_intents(config, mean, parameters) if config.intent_init else None
    invention = _invention(config, mean, parameters)
    collector, buffer = _collector(config, env, actor)
    loss = _ppo_loss(config, actor, critic)
    optimiser = torch.optim.Adam(loss.parameters(), config.learning_rate)
    curve: list[dict[str, float]] = []
    frames = 0
    skipped = [0]  # minibatches whose gradient was not finite (ppo_update)
    start = time.perf_counter()
    excluded = 0.0  # time spent in on_batch (evaluations), left out of the training time
    for batch in collector:
        terms = ppo_update(config, loss, optimiser, buffer, batch, skipped)
        frames += batch.numel()
        repertoire = _grow(invention, frames)
        collector.update_policy_weights_()
        totals = dict(game.totals)
        point = _batch_point(totals, seen, frames, time.perf_counter() - start - excluded)
        point.update(repertoire)
        seen = totals
        curve.append(point)
        if logger is not None:
            logger.add_scalar("train/bits_per_game", point["bits_per_game"], frames)
            logger.add_scalar("train/distance", point["distance"], frames)
            logger.add_scalar("train/loss_critic", scalar(terms["loss_critic"]), frames)
            logger.add_scalar("train/entropy", scalar(terms["entropy"]), frames)
        if on_batch is not None:
            began = time.perf_counter()
            on_batch(point, actor)
            excluded += time.perf_counter() - began
    collector.shutdown()
    stats = {
        "frames": frames,
        "train_seconds": time.perf_counter() - start - excluded,
        "curve": curve,
        "intent_fit_residual": residual,
        "skipped_minibatches": skipped[0],
        **_repertoire_stats(invention),
    }
    return actor, critic, stats


def _torchrl_mean(config: MarlConfig, actor: Any) -> tuple[Callable[[Any], Any], Any]:
    """Return ``(mean, parameters)``: the TorchRL actor's deterministic action ``(n, groups, 7)``
    of flat observations ``(n, D)`` (one group under shared parameters, else one per agent)."""
    import torch

    net = actor.module[0].module  # the MultiAgentMLP and the normal parameter extractor
    groups = 1 if config.shared else config.num_agents

    def mean(observations: Any) -> Any:
        seats = observations.unsqueeze(1).expand(-1, group_size(config), -1)
        action = torch.tanh(net(seats)[0])  # TanhNormal's deterministic action, low -1, high 1
        return action[:, :groups]  # a shared network acts alike in every seat

    return mean, list(net.parameters())


def _fit_initial_intents(config: MarlConfig, mean: Callable[[Any], Any], parameters: Any) -> float:
    """Fit the actor's intents to motions of their own (:func:`fit_intents`); return the residual."""
    groups = 1 if config.shared else config.num_agents
    return fit_intents(
        mean, parameters, *intent_observations(config), intent_motions(config, groups)
    )


def _invention(config: MarlConfig, mean: Callable[[Any], Any], parameters: Any) -> Any:
    """Return the training's :class:`~baselines.rl.invention.Invention` (None without intents)."""
    if config.intents < 1:
        return None
    from baselines.rl.invention import Invention  # it builds on this module

    return Invention(config, mean, parameters)


def _grow(invention: Any, frames: int) -> dict[str, float]:
    """After a batch: regrow the intents if due (``invent_every``); return the point's
    ``{"intent_motions"}`` (distinct motions of the intents now), or ``{}`` without intents."""
    if invention is None:
        return {}
    return {"intent_motions": float(invention.update(frames))}


def _repertoire_stats(invention: Any) -> dict[str, int | None]:
    """Return a training's ``{"intent_motions_start", "intent_motions_end", "redrawn"}``."""
    if invention is None:
        return {"intent_motions_start": None, "intent_motions_end": None, "redrawn": None}
    return {
        "intent_motions_start": invention.start,
        "intent_motions_end": invention.current,
        "redrawn": invention.redrawn,
    }


def collector_options() -> dict[str, Any]:
    """Return the keyword arguments that keep TorchRL's ``Collector`` from adding transforms to
    the env for the policy: ``{"auto_register_policy_transforms": False}`` where ``Collector``
    takes it (TorchRL >= 0.15), else ``{}``.

    From TorchRL 0.16 a collector appends an ``InitTracker`` to the env of any module policy
    unless told not to (0.15 warns that it will). The actors here are feed-forward and need no
    transform, so the batches keep the same keys on every TorchRL version."""
    import inspect

    from torchrl.collectors import Collector

    name = "auto_register_policy_transforms"
    return {name: False} if name in inspect.signature(Collector).parameters else {}


def _collector(config: MarlConfig, env: Any, actor: Any) -> tuple[Any, Any]:
    """Return ``(collector, buffer)``: batches of ``frames_per_batch`` steps of ``actor`` in
    ``env`` up to ``frames``, and the buffer that serves one batch as shuffled minibatches."""
    from torchrl.collectors import Collector
    from torchrl.data.replay_buffers import ReplayBuffer
    from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
    from torchrl.data.replay_buffers.storages import LazyTensorStorage

    collector = Collector(
        env,
        actor,
        frames_per_batch=config.frames_per_batch,
        total_frames=config.frames,
        device="cpu",
        **collector_options(),
    )
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(config.frames_per_batch),
        sampler=SamplerWithoutReplacement(),
        batch_size=ppo_minibatch(config),
    )
    return collector, buffer


def _ppo_loss(config: MarlConfig, actor: Any, critic: Any) -> Any:
    """Return TorchRL's ``ClipPPOLoss`` over the group ``"agent"``, with its GAE estimator."""
    from torchrl.objectives import ClipPPOLoss, ValueEstimators

    loss = ClipPPOLoss(
        actor_network=actor,
        critic_network=critic,
        clip_epsilon=config.clip,
        entropy_coeff=config.entropy,
        # with acting_seats the advantages are standardised over the acting seats (ppo_update)
        normalize_advantage=config.normalize_advantage and not config.acting_seats,
    )
    loss.set_keys(
        reward=("agent", "reward"),
        action=("agent", "action"),
        sample_log_prob=("agent", "sample_log_prob"),
        value=("agent", "state_value"),
        done=("agent", "done"),
        terminated=("agent", "terminated"),
    )
    loss.make_value_estimator(ValueEstimators.GAE, gamma=config.gamma, lmbda=config.lmbda)
    return loss


def ppo_update(
    config: MarlConfig, loss: Any, optimiser: Any, buffer: Any, batch: Any, skipped: list[int]
) -> Any:
    """One PPO update on ``batch`` (a collected TorchRL tensordict of ``config.frames_per_batch``
    steps): its advantages (GAE, the value estimator of ``loss``, TorchRL's ``ClipPPOLoss``; with
    ``config.acting_seats`` the acting seats' only, :func:`acting_advantages`), then
    ``config.epochs`` passes over it in minibatches from ``buffer``, gradients clipped to norm 1,
    steps of ``optimiser``. Returns the last minibatch's loss terms. A minibatch whose gradient is
    not finite (nor, then, its loss) takes no step and is counted in ``skipped[0]``."""
    import torch

    with torch.no_grad():
        loss.value_estimator(
            batch,
            params=loss.critic_network_params,
            target_params=loss.target_critic_network_params,
        )
        if config.acting_seats:
            acting_advantages(batch, config.normalize_advantage)
    buffer.extend(batch.reshape(-1))
    for _ in range(config.epochs):
        for _ in range(config.frames_per_batch // ppo_minibatch(config)):
            sample = buffer.sample()
            terms = loss(sample)
            total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
            optimiser.zero_grad()
            total.backward()
            norm = torch.nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
            if not torch.isfinite(norm):
                # A TanhNormal action sampled at the edge of [-1, 1] can have a log-probability of
                # minus several thousand: its ratio overflows, or its gradient does, and one such
                # step would make every parameter NaN. The minibatch is left out and counted.
                skipped[0] += 1
                continue
            optimiser.step()
    return terms


def acting_advantages(batch: Any, normalize: bool) -> None:
    """Keep only the acting seats' advantages of ``batch`` (``("agent", "active")``), standardised
    over them when ``normalize``; the idle seats' become 0, so they add nothing to the policy loss.

    ``batch``: a TorchRL tensordict with ``"advantage"`` and ``("agent", "active")`` of one shape
    (``(..., agents, 1)``); the advantage is replaced in place. Returns None."""
    advantage = batch.get("advantage")
    active = batch.get(("agent", "active")).to(advantage.dtype)
    if normalize:
        count = active.sum().clamp(min=1.0)
        mean = (advantage * active).sum() / count
        std = (((advantage - mean) * active).pow(2).sum() / count).sqrt()
        advantage = (advantage - mean) / std.clamp(min=1e-6)
    batch.set("advantage", advantage * active)


def _batch_point(
    totals: Mapping[str, float], seen: Mapping[str, float], frames: int, seconds: float
) -> dict[str, float]:
    """Return a batch's training statistics: ``frames`` so far, the bits per game and distance
    (m) per game of the games finished since ``seen`` (the game's totals before it), ``seconds``."""
    games = max(totals["games"] - seen["games"], 1)
    return {
        "frames": frames,
        "bits_per_game": (totals["bits"] - seen["bits"]) / games,
        "distance": (totals["distance"] - seen["distance"]) / games,
        "seconds": seconds,
    }


def population(actor: Any, config: MarlConfig) -> dict[str, IntentPolicy]:
    """Return one deterministic :class:`IntentPolicy` per agent of a trained ``actor``."""
    import torch
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    size = actor.module[0].module[0].n_agent_inputs
    seats = group_size(config)

    def seat(index: int) -> Callable[[np.ndarray], np.ndarray]:
        slot = index if seats == config.num_agents else 0  # the acting seat's network: shared

        def act(observation: np.ndarray) -> np.ndarray:
            if config.identity:
                observation = with_identity(observation, index, config.num_agents)
            batch = torch.zeros((seats, size))
            batch[slot] = torch.as_tensor(observation)
            td = TensorDict({"agent": TensorDict({"observation": batch}, [seats])}, [])
            with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
                out = actor(td)
            return out["agent", "action"][slot].numpy()

        return act

    return {f"agent_{i}": IntentPolicy(seat(i), config.intents) for i in range(config.num_agents)}


def scalar(tensor: Any) -> float:
    """Return a one-element tensor's value as a float, detached from its graph (a loss, for a log:
    ``float()`` of a tensor that requires grad warns)."""
    return float(tensor.detach().item())


def save(path: Path, actor: Any, critic: Any, config: MarlConfig) -> Path:
    """Write the actor's and critic's weights and ``config`` to ``path``; return ``path``.

    ``torch.save`` of plain data only (state dicts of tensors, the config as a dict of numbers,
    strings and None), so that :func:`load_population` reads it with ``weights_only=True``.
    """
    import torch

    torch.save(
        {"actor": actor.state_dict(), "critic": critic.state_dict(), "config": asdict(config)}, path
    )
    return path


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """Return the data :func:`save` wrote to ``path``: ``actor``, ``critic`` and ``config``.

    Read with ``torch.load(weights_only=True)``: tensors and plain containers only, never code
    (a crafted pickle is refused, not run). Raises ValueError naming ``path`` for a file that is
    not such a checkpoint, OSError if it cannot be read.
    """
    import pickle

    import torch

    try:
        saved = torch.load(path, weights_only=True, map_location="cpu")
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, AttributeError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(
            f"{path}: not a population checkpoint of baselines.rl.marl.save ({first})"
        ) from None
    fields = {"actor", "critic", "config"}
    if not isinstance(saved, dict) or not fields <= set(saved):
        raise ValueError(f"{path}: not a population checkpoint (no actor, critic and config)")
    if not all(isinstance(saved[name], Mapping) for name in fields):
        raise ValueError(f"{path}: not a population checkpoint (actor, critic, config not dicts)")
    return saved


RENAMED = {"agents": "num_agents", "games_per_episode": "num_games"}
""":class:`MarlConfig` fields' earlier names -> today's (the environment's), for checkpoints and
training sweeps stored under them."""


def load_population(path: str | Path) -> tuple[dict[str, IntentPolicy], MarlConfig]:
    """Return the population (one :class:`IntentPolicy` per agent) saved at ``path``, and its config.

    The file is read by :func:`read_checkpoint` (no code in it is ever run); a config saved under
    the fields' earlier names (:data:`RENAMED`) is read under today's. ValueError for a file that
    is not a checkpoint or whose config :class:`MarlConfig` refuses.
    """
    saved = read_checkpoint(path)
    values = {RENAMED.get(name, name): value for name, value in saved["config"].items()}
    try:
        config = MarlConfig(**values)
    except TypeError as error:
        raise ValueError(f"{path}: not a population checkpoint's config ({error})") from None
    observation_size, state_size = spec_sizes(make_env(config, 0)[0])
    actor, _ = build_modules(config, observation_size, state_size=state_size)
    actor.load_state_dict(saved["actor"])
    return population(actor, config), config


def seeded_vec_env(venv: Any) -> Any:
    """Wrap SuperSuit's SB3 vector env so that PPO's ``seed(s)`` seeds its games.

    SuperSuit's wrapper forwards ``seed()`` to a ``ConcatVecEnv`` that has none: the games are
    seeded at the next reset instead (copy i with seed + i), and every later reset continues
    their seeded streams.
    """
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class Seeded(VecEnvWrapper):
        def __init__(self, venv: Any) -> None:
            super().__init__(venv)
            self.pending_seed: int | None = None

        def seed(self, seed: int | None = None) -> list[None]:
            self.pending_seed = seed
            return [None] * self.num_envs

        def reset(self) -> Any:
            if self.pending_seed is not None:
                self.venv.venv.reset(seed=self.pending_seed)  # type: ignore[attr-defined]
                self.pending_seed = None
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

    return Seeded(venv)


def sb3_ppo(config: MarlConfig, venv: Any, n_steps: int = 256) -> Any:
    """Return an untrained SB3 ``PPO`` with ``config``'s hyperparameters over the vector env ``venv``.

    One shared ``MlpPolicy`` (two hidden layers of ``config.cells``), ``n_steps`` steps of every
    env of ``venv`` per rollout, minibatches of :func:`ppo_minibatch`, seeded by ``config.seed``,
    on the CPU.
    """
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger

    model = PPO(
        "MlpPolicy",
        venv,
        gamma=config.gamma,
        gae_lambda=config.lmbda,
        n_steps=n_steps,
        batch_size=ppo_minibatch(config),
        n_epochs=config.epochs,
        learning_rate=config.learning_rate,
        clip_range=config.clip,
        ent_coef=config.entropy,
        policy_kwargs={
            "log_std_init": float(np.log(config.initial_scale)),
            "net_arch": [config.cells] * 2,
        },
        seed=config.seed,
        device="cpu",
        tensorboard_log=config.log_dir,
        verbose=0,
    )
    if config.log_dir is None:
        # Without a logger of its own, SB3 makes an empty folder in the system's temporary
        # directory at every learn(): a write to a place nobody named.
        model.set_logger(Logger(folder=None, output_formats=[]))
    return model


VECTOR_ROLLOUT = 2_048
"""SB3 transitions per rollout over the vector env's acting seats (``n_steps = 2048 / num_envs``)."""


def sb3_model(config: MarlConfig, copies: int = 4) -> tuple[Any, float | None]:
    """Return ``(model, residual)``: the untrained SB3 PPO model that :func:`train_sb3` trains.

    One shared ``MlpPolicy``, seeded by ``config.seed``, over ``copies`` SuperSuit copies of the
    training game (``config.num_envs == 0``) or over the acting seats of ``config.num_envs``
    copies of the vector game of the same settings; with ``config.intent_init`` it is first
    fitted by :func:`fit_intents`, whose residual (normalised units) is returned, else ``None``.
    """
    import torch
    from stable_baselines3.common.vec_env import VecMonitor

    torch.manual_seed(config.seed)
    if config.num_envs:
        from imitation_env.sb3 import ActingSeatsVecEnv

        acting = ActingSeatsVecEnv(
            num_envs=config.num_envs,
            num_threads=config.num_threads,
            **game_settings(config, config.num_envs),
        )
        n_steps = max(1, VECTOR_ROLLOUT // config.num_envs)
        model = sb3_ppo(config, VecMonitor(acting), n_steps)
    else:
        import supersuit as ss

        vec = ss.pettingzoo_env_to_vec_env_v1(parallel_game(config, copies))
        vec = ss.concat_vec_envs_v1(vec, copies, num_cpus=0, base_class="stable_baselines3")
        model = sb3_ppo(config, VecMonitor(seeded_vec_env(vec)))
    if not config.intent_init:
        return model, None
    residual = fit_intents(*_sb3_mean(model), *intent_observations(config), intent_motions(config))
    return model, residual


def _sb3_mean(model: Any) -> tuple[Callable[[Any], Any], Any]:
    """Return ``(mean, parameters)``: the SB3 policy's deterministic action ``(n, 1, 7)`` of flat
    observations ``(n, D)`` (the Gaussian's mean: what ``predict(deterministic=True)`` returns,
    before clipping)."""
    policy = model.policy

    def mean(observations: Any) -> Any:
        distribution: Any = policy.get_distribution(observations)
        return distribution.distribution.mean.unsqueeze(1)

    return mean, list(policy.parameters())


def train_sb3(
    config: MarlConfig,
    on_batch: Callable[[dict[str, float], Any], None] | None = None,
    copies: int = 4,
    chunk: int = 20_480,
) -> tuple[Any, dict[str, Any]]:
    """Train shared-parameter IPPO with SB3 (:func:`sb3_model`); return ``(model, stats)``.

    TensorBoard logs go to ``config.log_dir`` when it is set (SB3 writes them itself).
    ``config.frames`` counts environment steps either way: SuperSuit's SB3 transitions are seats
    (``num_agents`` per step), the vector env's acting seats (one per step of a copy).
    ``on_batch(point, model)`` after every ``chunk`` steps (all vector slots) with ``{"frames"``
    (environment steps, one phase of one game each, summed over the copies), ``"bits_per_game"``,
    ``"distance"`` (m), ``"seconds"``, ``"action_std"`` (the policy's Gaussian standard deviation,
    mean over the 7 components, normalised units)``}`` and, with intents, ``"intent_motions"``;
    ``stats`` as :func:`train`'s.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    model, residual = sb3_model(config, copies)
    invention = _invention(config, *_sb3_mean(model))
    vec = model.get_env()
    totals = {"games": 0.0, "bits": 0.0, "distance": 0.0}
    # SuperSuit gives a game's info to every agent's slot; the acting seats give it once
    per_step = 1 if config.num_envs else config.num_agents

    class Count(BaseCallback):
        """Counts each game once: each of the ``per_step`` slots that see it counts its share."""

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "bits" in info:
                    totals["games"] += 1.0 / per_step
                    totals["bits"] += info["bits"] / per_step
                    totals["distance"] += info["distance"] / per_step
            return True

    curve: list[dict[str, float]] = []
    start = time.perf_counter()
    excluded = 0.0
    seen = dict(totals)
    while model.num_timesteps < config.frames * per_step:
        model.learn(chunk, reset_num_timesteps=False, callback=Count(), tb_log_name="ippo_sb3")
        point = _batch_point(
            totals, seen, model.num_timesteps // per_step, time.perf_counter() - start - excluded
        )
        seen = dict(totals)
        point.update(_grow(invention, model.num_timesteps // per_step))
        # the Gaussian's standard deviation (normalised units), the policy's exploration
        point["action_std"] = float(model.policy.log_std.detach().exp().mean())
        curve.append(point)
        if on_batch is not None:
            began = time.perf_counter()
            on_batch(point, model)
            excluded += time.perf_counter() - began
    vec.close()
    stats = {
        "frames": model.num_timesteps // per_step,
        "train_seconds": time.perf_counter() - start - excluded,
        "curve": curve,
        "intent_fit_residual": residual,
        **_repertoire_stats(invention),
    }
    return model, stats


def sb3_population(model: Any, config: MarlConfig) -> dict[str, IntentPolicy]:
    """Return one deterministic :class:`IntentPolicy` per agent, all played by the shared model."""

    def seat(index: int) -> Callable[[np.ndarray], np.ndarray]:
        def act(observation: np.ndarray) -> np.ndarray:
            if config.identity:
                observation = with_identity(observation, index, config.num_agents)
            return np.asarray(model.predict(observation, deterministic=True)[0])

        return act

    return {f"agent_{i}": IntentPolicy(seat(i), config.intents) for i in range(config.num_agents)}
