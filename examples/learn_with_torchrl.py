"""The discrimination task learned by TorchRL's own IPPO on the batched game, as a user writes it.

No training code of this project: the environment's arguments make the task learnable
(``intents``, the initiator's random draw; ``similarity``, a dense shaping), the batched TorchRL
env :class:`imitation_env.torchrl.ImitationGameTorchRLEnv` steps ``num_envs`` copies of the game
(one group ``"agent"``, the acting mask ``("agent", "active")``), and TorchRL's pieces train it:
``MultiAgentMLP`` actor and critic (IPPO: each seat's value from its own observation, one set of
parameters for every seat), ``ProbabilisticActor``, ``Collector``, GAE, a replay buffer and
``ClipPPOLoss``. One call of :func:`baselines.rl.warm_start.warm_start` starts every intent at a
motion of its own. Then the trained population is measured on held-out seeds beside the paper's
agents, the lying judge and random play (:func:`baselines.rl.evaluation.evaluate_population`).

    python examples/learn_with_torchrl.py --seed 0 --out results/learn_with_torchrl
    python examples/learn_with_torchrl.py --seed 0 --no-warm-start --out results/learn_with_torchrl_cold

Frames are environment steps: one step is one phase of one copy of the game, every seat together
(TorchRL's count), so ``frames=102_400`` is as much play as SB3's 204,800 seat transitions.

Writes ``OUT/seed{S}.json``: the arguments, the warm start's residual, the training time and
frames, the training curve (bits per game of every batch) and the held-out rows.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import (
    AddStateIndependentNormalScale,
    NormalParamExtractor,
    TensorDictModule,
    set_composite_lp_aggregate,
)
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer, SamplerWithoutReplacement
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import IndependentNormal, MultiAgentMLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from baselines.rl.evaluation import evaluate_population, population_table
from baselines.rl.marl import collector_options
from baselines.rl.warm_start import warm_start
from imitation_env import imitation_game_v0
from imitation_env.torchrl import ImitationGameTorchRLEnv

DISTRIBUTIONS = ("normal", "tanh")


@dataclass
class Arguments:
    """The run's settings: the environment's, PPO's, and the held-out evaluation's."""

    seed: int = 0
    """Seeds torch, the games and the warm start."""
    num_agents: int = 2
    num_samples: int = 10
    """T, the trajectory's samples."""
    intents: int = 8
    similarity: float = 0.5
    """The shaping's weight (1 / m): both players get ``-similarity * distance`` per game."""
    frames: int = 102_400
    """Environment steps PPO learns from (one phase of one copy, every seat together)."""
    num_envs: int = 16
    """Copies of the game in the batched env."""
    frames_per_batch: int = 1_024
    minibatch: int = 128
    """Environment steps per minibatch (each holds every seat's transition)."""
    epochs: int = 8
    learning_rate: float = 1e-3
    gamma: float = 0.9
    lmbda: float = 0.9
    clip: float = 0.2
    entropy: float = 1e-3
    critic_coeff: float = 0.5
    critic_loss: str = "l2"
    max_grad_norm: float = 0.5
    initial_scale: float = 0.3
    """The action's initial standard deviation (normalised units)."""
    cells: int = 128
    distribution: str = "normal"
    """``"normal"``: a Gaussian with a state-independent scale, its samples clipped to ``[-1, 1]``
    by the environment; ``"tanh"``: TorchRL's ``TanhNormal`` with a state-dependent scale."""
    normalize_advantage: bool = True
    mask_idle: bool = False
    """Weight each seat's policy loss by ``("agent", "active")``: only the acting seat's counts."""
    warm_start: bool = True
    eval_games: int = 500
    eval_last: int = 200
    eval_seeds: str = "1000,1001,1002,1003,1004"
    """Comma-separated held-out seeds."""
    references: bool = True
    """Also play the reference rows (the paper's agents, the lying judge, random) on those seeds."""
    out: str = "results/learn_with_torchrl"

    def __post_init__(self) -> None:
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {DISTRIBUTIONS}: {self.distribution!r}")
        if self.frames_per_batch % self.num_envs or self.frames_per_batch % self.minibatch:
            raise ValueError("frames_per_batch must be a multiple of num_envs and of minibatch")


class CountedGames:
    """The vector game, summing the bits and ground truth of the games it ends (from its infos,
    which the TorchRL env does not pass on); every other attribute is the vector game's."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.games, self.bits, self.ground_truth = 0, 0.0, 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def step(self, actions: np.ndarray) -> tuple:
        out = self.env.step(actions)
        infos = out[4]
        # a copy that ended its episode at this step has its last game's infos in final_info
        for info in (infos, infos.get("final_info")):
            if info and "_bits" in info:
                ended = info["_bits"]
                self.games += int(ended.sum())
                self.bits += float(info["bits"][ended].sum())
                self.ground_truth += int(info["ground_truth"][ended].sum())
        return out


def make_actor(args: Arguments, observation_size: int) -> ProbabilisticActor:
    """Return the shared-parameter actor over the group ``"agent"``: flat observations to actions."""
    gaussian = args.distribution == "normal"
    net = MultiAgentMLP(
        n_agent_inputs=observation_size, n_agent_outputs=7 if gaussian else 14,
        n_agents=args.num_agents, centralised=False, share_params=True, depth=2,
        num_cells=args.cells, activation_class=torch.nn.Tanh,
    )  # fmt: skip
    if gaussian:  # SB3's head: a learned log standard deviation per action component
        scale: torch.nn.Module = AddStateIndependentNormalScale(
            7, scale_mapping="exp", init_value=math.log(args.initial_scale)
        )
    else:
        scale = NormalParamExtractor(scale_mapping=f"biased_softplus_{args.initial_scale}")
    module = TensorDictModule(
        torch.nn.Sequential(net, scale),
        in_keys=[("agent", "observation")],
        out_keys=[("agent", "loc"), ("agent", "scale")],
    )
    return ProbabilisticActor(
        module,
        in_keys=[("agent", "loc"), ("agent", "scale")],
        out_keys=[("agent", "action")],
        distribution_class=IndependentNormal if gaussian else TanhNormal,
        distribution_kwargs={} if gaussian else {"low": -1.0, "high": 1.0},
        return_log_prob=True,
        log_prob_key=("agent", "sample_log_prob"),
    )


def make_critic(args: Arguments, observation_size: int) -> TensorDictModule:
    """Return IPPO's critic: each seat's value from its own observation, parameters shared."""
    net = MultiAgentMLP(
        n_agent_inputs=observation_size, n_agent_outputs=1, n_agents=args.num_agents,
        centralised=False, share_params=True, depth=2, num_cells=args.cells,
        activation_class=torch.nn.Tanh,
    )  # fmt: skip
    return TensorDictModule(
        net, in_keys=[("agent", "observation")], out_keys=[("agent", "state_value")]
    )


def deterministic(actor: ProbabilisticActor, args: Arguments):
    """Return the trained actor as a callable from one flat observation to its flat action (the
    Gaussian's mean, clipped to the action box, or the TanhNormal's ``tanh(loc)``)."""

    def act(observation: np.ndarray) -> np.ndarray:
        seats = torch.as_tensor(observation).expand(args.num_agents, -1)  # every seat sees it
        td = TensorDict({"agent": TensorDict({"observation": seats}, [args.num_agents])}, [])
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            action = actor(td)["agent", "action"][0]
        return action.clamp(-1.0, 1.0).numpy()

    return act


def main(args: Arguments) -> dict:
    """Train, measure on held-out seeds, write and return the results."""
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)  # small networks: more threads contend more than they compute
    set_composite_lp_aggregate(False).set()  # the group's log-probabilities stay per seat
    game = CountedGames(
        imitation_game_v0.vector_env(
            args.num_envs, num_agents=args.num_agents, num_samples=args.num_samples,
            reward="discrimination", intents=args.intents, similarity=args.similarity,
            num_games=50,
        )
    )  # fmt: skip
    env = ImitationGameTorchRLEnv(env=game, return_state=False)  # no critic reads the state
    env.set_seed(args.seed)
    observation_size = int(env.observation_spec["agent", "observation"].shape[-1])
    actor, critic = make_actor(args, observation_size), make_critic(args, observation_size)

    residual = None
    if args.warm_start:
        net = actor.module[0].module  # observations -> (loc, scale)

        def mean(observations: torch.Tensor) -> torch.Tensor:
            loc = net(observations.unsqueeze(1).expand(-1, args.num_agents, -1))[0]
            return loc if args.distribution == "normal" else torch.tanh(loc)

        residual = warm_start(
            mean, net.parameters(), num_agents=args.num_agents, intents=args.intents,
            num_samples=args.num_samples, seed=args.seed,
        )  # fmt: skip

    collector = Collector(
        env, actor, frames_per_batch=args.frames_per_batch, total_frames=args.frames,
        device="cpu", **collector_options(),  # the env as it is, on every TorchRL version
    )  # fmt: skip
    buffer = ReplayBuffer(
        storage=LazyTensorStorage(args.frames_per_batch),
        sampler=SamplerWithoutReplacement(),
        batch_size=args.minibatch,
    )
    loss = ClipPPOLoss(
        actor_network=actor, critic_network=critic, clip_epsilon=args.clip,
        entropy_coeff=args.entropy, critic_coeff=args.critic_coeff,
        loss_critic_type=args.critic_loss, normalize_advantage=args.normalize_advantage,
        reduction="none" if args.mask_idle else "mean",
    )  # fmt: skip
    loss.set_keys(
        reward=("agent", "reward"), action=("agent", "action"),
        sample_log_prob=("agent", "sample_log_prob"), value=("agent", "state_value"),
        done=("agent", "done"), terminated=("agent", "terminated"),
    )  # fmt: skip
    loss.make_value_estimator(ValueEstimators.GAE, gamma=args.gamma, lmbda=args.lmbda)
    optimiser = torch.optim.Adam(loss.parameters(), args.learning_rate)

    curve = []
    frames = 0
    started = time.perf_counter()
    for batch in collector:
        with torch.no_grad():
            loss.value_estimator(
                batch,
                params=loss.critic_network_params,
                target_params=loss.target_critic_network_params,
            )
        buffer.extend(batch.reshape(-1))
        for _ in range(args.epochs):
            for _ in range(args.frames_per_batch // args.minibatch):
                sample = buffer.sample()
                terms = loss(sample)
                if args.mask_idle:  # the acting seat's policy terms; every seat's value
                    active = sample["agent", "active"].squeeze(-1).float()
                    weight = active / active.sum()
                    total = (weight * (terms["loss_objective"] + terms["loss_entropy"])).sum()
                    total = total + terms["loss_critic"].mean()
                else:
                    total = terms["loss_objective"] + terms["loss_critic"] + terms["loss_entropy"]
                optimiser.zero_grad()
                total.backward()
                torch.nn.utils.clip_grad_norm_(loss.parameters(), args.max_grad_norm)
                optimiser.step()
        collector.update_policy_weights_()
        frames += batch.numel()
        games = max(game.games, 1)
        curve.append({"frames": frames, "bits_per_game": game.bits / games,
                      "ground_truth": game.ground_truth / games})  # fmt: skip
        game.games, game.bits, game.ground_truth = 0, 0.0, 0
    seconds = time.perf_counter() - started
    collector.shutdown()

    act = deterministic(actor, args)
    table = evaluate_population(
        lambda agent: act, num_agents=args.num_agents, intents=args.intents,
        seeds=[int(s) for s in args.eval_seeds.split(",")], num_games=args.eval_games,
        last=args.eval_last, num_samples=args.num_samples, references=args.references,
    )  # fmt: skip
    name = "TorchRL IPPO" + (", warm start" if args.warm_start else "")
    print(population_table(table, name=name))
    results = {
        "arguments": dataclasses.asdict(args),
        "warm_start_residual": residual,
        "train_seconds": seconds,
        "frames": frames,
        "curve": curve,
        "held_out": table,
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"seed{args.seed}.json").write_text(json.dumps(results, indent=1, default=str))
    return results


def parse(argv: list[str] | None = None) -> Arguments:
    """Return the :class:`Arguments` of the command line (``--name value``, ``--no-warm-start``,
    booleans as ``--name true|false``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for field in dataclasses.fields(Arguments):
        flag = "--" + field.name.replace("_", "-")
        if field.name == "warm_start":
            parser.add_argument("--no-warm-start", dest="warm_start", action="store_false")
        elif isinstance(field.default, bool):
            parser.add_argument(flag, type=lambda s: s.lower() in ("1", "true", "yes"),
                                default=field.default)  # fmt: skip
        else:
            parser.add_argument(flag, type=type(field.default), default=field.default)
    return Arguments(**vars(parser.parse_args(argv)))


if __name__ == "__main__":
    main(parse())
