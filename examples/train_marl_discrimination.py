"""Learned populations on the discrimination task: IPPO / MAPPO, shared or per-agent; held out.

Trains one population per training seed (:mod:`baselines.rl.marl`: TorchRL for IPPO and MAPPO with
shared or per-agent parameters, or Stable-Baselines3 + SuperSuit for shared IPPO), then measures
each on held-out seeds (never used in training) with the ground-truth measures of
:mod:`baselines.reproduction.population` (bits per game, ground-truth success, distinguishable
motions, CV / ECV, distance), deterministic actions, in the AEC loop, as ``examples/task_table.py``
measures the paper's agents and the degenerate populations. The spread is over training seeds.

    python examples/train_marl_discrimination.py --library sb3 --agents 2 --out results/ippo_sb3_2
    python examples/train_marl_discrimination.py --intents 8 --intent-init --frames 204800 ...
    python examples/train_marl_discrimination.py --library torchrl --critic mappo --out results/mappo_2
    python examples/train_marl_discrimination.py --library torchrl --params per-agent --agents 5 ...
    python examples/train_marl_discrimination.py --intents 0 ...      # without intents (ablation)

``--intent-init`` (default off) fits each intent's initial demonstration to a random reachable
motion of its own before training (:func:`baselines.rl.marl.fit_intents`): the learned analogue of
the paper's random category invention. ``--critic mappo`` is centralised on the environment's global
``state()``, ``--critic mappo-obs`` on all agents' observations (TorchRL only). ``--num-envs N``
trains on N copies of the vector game (SB3: its acting seats only; TorchRL: the batched env, every
seat or with ``--seats acting`` the acting seats' stream) instead of the parallel game, stepped by
``--num-threads`` threads (default 1).
``--similarity-end W`` anneals the similarity shaping's weight linearly from
``--similarity`` to ``W`` over the training. ``--initial-motions M`` starts the intents on M
motions (intent k on motion k mod M); ``--invent-every F`` gives every F frames each intent whose
motion merged into another's a fresh random motion (:class:`baselines.rl.invention.Invention`).
``--identity`` (default off) appends each seat's agent index, one-hot, to its observation
(:mod:`baselines.rl.identity`), so that a shared network can act differently per agent.

Writes into ``--out``: ``results.json`` (configuration; per training seed the curve, training time
and held-out measures; their mean and spread over the training seeds), ``learning_curve.png``
(training bits per game, imitation distance and the intents' distinct motions against frames, one
line per training seed), one
model per training seed (TorchRL: ``model_seed{S}.pt``, :func:`baselines.rl.marl.load_population`;
SB3: ``model_seed{S}.zip``, ``PPO.load`` then :func:`baselines.rl.marl.sb3_population`), and
TensorBoard logs under ``tensorboard/``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from baselines.reproduction.population import MEASURES, measure_over
from baselines.rl.evaluation import HELD_OUT_SEEDS
from baselines.rl.marl import MarlConfig, held_out_settings, save
from baselines.rl.training_runs import train_population
from imitation_env import imitation_game_v0
from imitation_env.motions import DISCRIMINATION_WINDOW


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--library", choices=["torchrl", "sb3"], default="sb3")
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument(
        "--critic",
        choices=["ippo", "mappo", "mappo-obs"],
        default="ippo",
        help="mappo: centralised critic on the env's state(); mappo-obs: on all observations",
    )
    parser.add_argument("--params", choices=["shared", "per-agent"], default="shared")
    parser.add_argument("--intents", type=int, default=4)
    parser.add_argument("--frames", type=int, default=100_000, help="environment steps per run")
    parser.add_argument("--num-samples", type=int, default=10, help="T, for training and tests")
    parser.add_argument(
        "--discrimination-window",
        type=int,
        default=DISCRIMINATION_WINDOW,
        help="the reward's window of recent demonstrations, in training and held out (default 32)",
    )
    parser.add_argument("--similarity", type=float, default=1.0, help="training shaping weight")
    parser.add_argument(
        "--similarity-end",
        type=float,
        help="anneal the shaping weight linearly to this value over the training (default: constant)",
    )
    parser.add_argument("--initial-scale", type=float, default=0.05, help="initial action std")
    parser.add_argument(
        "--num-envs",
        type=int,
        default=0,
        help="train on this many copies of the vector game (default 0: the parallel game)",
    )
    parser.add_argument(
        "--num-threads",
        type=int,
        default=1,
        help="with --num-envs: step the copies in this many threads (the same values, faster)",
    )
    parser.add_argument(
        "--seats",
        choices=imitation_game_v0.SEATS,
        default="every",
        help="TorchRL with --num-envs: every seat's view or the acting seats' stream (default every)",
    )
    parser.add_argument(
        "--intent-init",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="start with intent k demonstrating a random reachable motion (default: off)",
    )
    parser.add_argument(
        "--initial-motions",
        type=int,
        help="with --intent-init: the intents start on this many motions (default: one each)",
    )
    parser.add_argument(
        "--invent-every",
        type=int,
        default=0,
        help="every this many frames, give each intent merged into another a fresh motion (0: never)",
    )
    parser.add_argument(
        "--identity",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="append each seat's agent index (one-hot) to its observation (default: off)",
    )
    parser.add_argument("--entropy", type=float, default=1e-3, help="entropy coefficient")
    parser.add_argument("--epochs", type=int, default=8, help="PPO epochs per batch")
    parser.add_argument(
        "--frames-per-batch", type=int, default=2_000, help="TorchRL: environment steps per batch"
    )
    parser.add_argument(
        "--minibatch", type=int, help="transitions per PPO minibatch (default: the library's)"
    )
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--eval-seeds", type=int, nargs="+", default=list(HELD_OUT_SEEDS))
    parser.add_argument("--eval-games", type=int, default=500, help="games per held-out seed")
    parser.add_argument("--eval-last", type=int, default=200, help="final games measured")
    parser.add_argument("--out", type=Path, default=Path("results/marl_discrimination"))
    args = parser.parse_args()
    if set(args.train_seeds) & set(args.eval_seeds):
        parser.error("training and held-out seeds must differ")

    import torch

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = []
    for seed in args.train_seeds:
        try:
            config = MarlConfig(
                library=args.library,
                num_agents=args.agents,
                critic=args.critic,
                shared=args.params == "shared",
                intents=args.intents,
                frames=args.frames,
                num_samples=args.num_samples,
                discrimination_window=args.discrimination_window,
                similarity=args.similarity,
                similarity_end=args.similarity_end,
                initial_scale=args.initial_scale,
                num_envs=args.num_envs,
                num_threads=args.num_threads,
                seats=args.seats,
                intent_init=args.intent_init,
                initial_motions=args.initial_motions,
                invent_every=args.invent_every,
                identity=args.identity,
                entropy=args.entropy,
                epochs=args.epochs,
                frames_per_batch=args.frames_per_batch,
                minibatch=args.minibatch,
                seed=seed,
                log_dir=str(args.out / "tensorboard" / f"seed{seed}"),
            )
        except ValueError as error:  # a combination MarlConfig refuses
            parser.error(str(error))

        def progress(point: dict[str, float], _model: Any, seed: int = seed) -> None:
            motions = (
                f"  intent motions {point['intent_motions']:.0f}"
                if "intent_motions" in point
                else ""
            )
            print(
                f"seed {seed} {point['frames']:7d} frames  bits/game {point['bits_per_game']:.3f}"
                f"  distance {point['distance']:.3f} m{motions}  {point['seconds']:.0f} s",
                flush=True,
            )

        writer = None
        if args.library == "torchrl":
            from torch.utils.tensorboard import SummaryWriter

            writer = SummaryWriter(config.log_dir)  # SB3 writes its own, to config.log_dir
        model, make, stats = train_population(config, progress, writer)
        if writer is None:
            model.save(args.out / f"model_seed{seed}")
        else:
            writer.close()
            save(args.out / f"model_seed{seed}.pt", *model, config)
        start = time.perf_counter()
        held_out = measure_over(
            make,
            args.eval_seeds,
            args.eval_games,
            args.eval_last,
            num_agents=args.agents,
            num_samples=args.num_samples,
            **held_out_settings(config),
        )
        print(f"seed {seed} held out: {held_out['mean']}", flush=True)
        runs.append(
            {
                "seed": seed,
                "config": vars(config),
                **stats,
                "eval_seconds": time.perf_counter() - start,
                "held_out": held_out,
            }
        )
    summary = {}
    for key in MEASURES:
        values = [
            r["held_out"]["mean"][key] for r in runs if r["held_out"]["mean"][key] is not None
        ]
        summary[key] = {
            "mean": float(np.mean(values)) if values else None,
            "std": float(np.std(values)) if values else None,
            "runs": len(values),
        }
    results = {
        "command": vars(args) | {"out": str(args.out)},
        "runs": runs,
        "summary_over_training_seeds": summary,
    }
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    plot(results, args.out / "learning_curve.png")
    for key, value in summary.items():
        print(f"{key:22s} {value}")


def plot(results: dict, path: Path) -> None:
    """Training bits per game and distance against frames, one line per training seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    for run in results["runs"]:
        curve, label = run["curve"], f"seed {run['seed']}"
        frames = [p["frames"] for p in curve]
        axes[0].plot(frames, [p["bits_per_game"] for p in curve], label=label)
        axes[1].plot(frames, [p["distance"] for p in curve], label=label)
        if run.get("intent_motions_start") is not None:
            motions = [run["intent_motions_start"]] + [p["intent_motions"] for p in curve]
            axes[2].step([0, *frames], motions, where="post", label=label)
    axes[0].set_ylabel("bits per game (training, stochastic)")
    axes[1].set_ylabel("imitation distance (m, training)")
    axes[2].set_ylabel("distinct motions of the intents")
    for axis in axes:
        axis.set_xlabel("environment steps (frames)")
        axis.legend()
    c = results["command"]
    name = {"mappo": "MAPPO (state)", "mappo-obs": "MAPPO (observations)"}.get(c["critic"], "IPPO")
    init = ", intent init" if c.get("intent_init") else ""
    init += ", agent identity" if c.get("identity") else ""
    figure.suptitle(
        f"{name} ({c['library']}, {c['params']}), {c['agents']} agents, {c['intents']} intents{init}"
    )
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
