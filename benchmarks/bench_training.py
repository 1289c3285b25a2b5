"""Training throughput: the project's trainer on the vector game against it on the parallel game.

An *acting transition* is one step of one seat that acts: one phase of one game, that is, one
environment step of one copy (the game is turn-based, exactly one seat acts per step). The training
game is that of ``baselines.rl.marl``: ``MarlConfig(num_agents=A, intents=8, num_samples=10,
similarity=1.0, num_games=50)``, ``reward="discrimination"`` with the similarity shaping at weight
1.0 (not annealed), for A = 2 and 5 agents. Seven contenders per A, each with its library's
settings from ``MarlConfig``'s defaults except where said:

* ``SB3 parallel``: :func:`baselines.rl.marl.sb3_model` with ``num_envs=0``, SuperSuit's vector env
  over 4 copies of the parallel game (one SB3 env per seat, ``n_steps=256``): every parallel step is
  A SB3 transitions of which exactly 1 acts, so its acting transitions are ``num_timesteps / A``;
* ``SB3 vector N=64``: the same with ``num_envs=64``, :class:`imitation_env.sb3.ActingSeatsVecEnv`
  (``n_steps=32``, rollouts of 2,048 acting transitions); each SB3 transition acts;
* ``SB3 vector N=256, 2 epochs, minibatch 1024``: ``num_envs=256`` (``n_steps=8``, the same
  rollouts of 2,048), ``epochs=2``, ``minibatch=1024`` (4 gradient steps per rollout instead of
  64): ``sweeps/training/sb3_epochs.toml`` measures its held-out bits (``docs/LEARNED.md``);
* ``TorchRL parallel``: :func:`baselines.rl.marl.train` (shared IPPO) with ``num_envs=0``, TorchRL's
  ``PettingZooWrapper`` over the parallel game; every step is one acting transition (the loss sees
  every seat);
* ``TorchRL vector N=64``: the same with ``num_envs=64``, the batched vector env, every seat in the
  group (each seat's own stream, A rows per step through the networks);
* ``TorchRL vector N=64, acting seats``: the same with ``seats="acting"``, the acting seats' stream (one
  row per copy per step, each step's reward credited to the seat that acted, as SB3's vector
  contenders train): ``sweeps/training/acting_stream.toml`` measures its held-out bits;
* ``TorchRL vector N=256, acting seats, 2 epochs, minibatch 1024``: the same on 256 copies with
  ``epochs=2`` and ``minibatch=1024`` (4 gradient steps per batch instead of 32):
  ``sweeps/training/torchrl_epochs.toml``;
* each library's N=256 contender again with ``num_threads=2``: the vector game stepped by two
  threads (the same values; while the networks and the update still run on one). Its CPU time
  sums both threads, so its wall-clock rate is the one that says what the threads gain.

SB3's PPO: ``gamma=0.9``, ``gae_lambda=0.9``, ``batch_size=256``, ``n_epochs=8``,
``learning_rate=1e-3``, ``clip_range=0.2``, ``ent_coef=1e-3``, ``log_std_init=log 0.3``,
``net_arch=[128, 128]``. TorchRL's IPPO: the same discount, GAE, epochs, learning rate, clip,
entropy and cells, ``frames_per_batch=2048`` and ``minibatch=512`` unless said (a multiple of
the copies). CPU, seed 0, torch on one thread.

Measured in rounds after a warm-up of each: each round trains every contender for about
``--transitions`` acting transitions, in an order that rotates from round to round (SB3: one more
``model.learn`` of the same model; TorchRL: one ``train`` call of that many frames and one more
batch, timed from the end of its first batch to the end of its last, so that its set-up is left
out as SB3's is), timed by the process's CPU time (``time.process_time``: torch on one thread, so
this is the run's work, which other processes on a shared machine do not inflate; with two env
threads, both threads' work) and by the wall clock.
Reported per contender: the median over the rounds of acting transitions per second, and the ratio
of each vector contender to its library's parallel one taken within each round (median, min-max).
Run by hand::

    python benchmarks/bench_training.py                  # 5 rounds of 20,000, 2 and 5 agents
    python benchmarks/bench_training.py --quick          # 2 rounds of 6,000
    python benchmarks/bench_training.py --agents 2 --libraries sb3
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from _machine import print_end, print_machine  # benchmarks/_machine.py, beside this script

from baselines.rl.marl import MarlConfig, sb3_model, train

N = 64
COPIES = 4  # train_sb3's default
GAME = {"intents": 8, "similarity": 1.0, "num_games": 50, "num_samples": 10}
TORCHRL = {"frames_per_batch": 2_048, "minibatch": 512}

Step = Callable[[int], tuple[float, float, float]]  # acting transitions -> (done, CPU s, wall s)


def sb3_contender(agents: int, num_envs: int, **settings: Any) -> Step:
    """Return one round of SB3 training: ``model.learn`` for about that many acting transitions
    (``settings``: further :class:`MarlConfig` fields)."""
    config = MarlConfig(library="sb3", num_agents=agents, num_envs=num_envs, **GAME, **settings)
    model = sb3_model(config, COPIES)[0]
    per_timestep = 1.0 if num_envs else 1.0 / agents

    def step(acting: int) -> tuple[float, float, float]:
        before = model.num_timesteps
        wall0, cpu0 = time.perf_counter(), time.process_time()
        model.learn(int(acting / per_timestep), reset_num_timesteps=False)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        return (model.num_timesteps - before) * per_timestep, cpu, wall

    return step


def torchrl_contender(agents: int, num_envs: int, **settings: Any) -> Step:
    """Return one round of TorchRL training: one ``train`` call of that many frames after a first
    batch, timed from the end of its first batch to the end of its last (its set-up left out);
    ``settings``: further :class:`MarlConfig` fields."""
    config = MarlConfig(
        library="torchrl", num_agents=agents, num_envs=num_envs, **{**GAME, **TORCHRL, **settings}
    )

    def step(acting: int) -> tuple[float, float, float]:
        batch = TORCHRL["frames_per_batch"]
        frames = batch + max(batch, acting // batch * batch)
        marks: list[tuple[float, float, float]] = []  # (frames, CPU s, wall s) after each batch

        def on_batch(point: dict[str, float], actor: Any) -> None:
            marks.append((point["frames"], time.process_time(), time.perf_counter()))

        train(dataclasses.replace(config, frames=frames), on_batch=on_batch)
        (frames0, cpu0, wall0), (frames1, cpu1, wall1) = marks[0], marks[-1]
        return frames1 - frames0, cpu1 - cpu0, wall1 - wall0

    return step


MAKERS = {"sb3": sb3_contender, "torchrl": torchrl_contender}
SIDES: dict[str, list[tuple[str, dict[str, Any]]]] = {
    "sb3": [
        ("parallel", {"num_envs": 0}),
        (f"vector N={N}", {"num_envs": N}),
        (
            "vector N=256, 2 epochs, minibatch 1024",
            {"num_envs": 256, "epochs": 2, "minibatch": 1_024},
        ),
        (
            "vector N=256, 2 epochs, minibatch 1024, 2 env threads",
            {"num_envs": 256, "epochs": 2, "minibatch": 1_024, "num_threads": 2},
        ),
    ],
    "torchrl": [
        ("parallel", {"num_envs": 0}),
        (f"vector N={N}", {"num_envs": N}),
        (f"vector N={N}, acting seats", {"num_envs": N, "seats": "acting"}),
        (
            "vector N=256, acting seats, 2 epochs, minibatch 1024",
            {"num_envs": 256, "seats": "acting", "epochs": 2, "minibatch": 1_024},
        ),
        (
            "vector N=256, acting seats, 2 epochs, minibatch 1024, 2 env threads",
            {
                "num_envs": 256,
                "seats": "acting",
                "epochs": 2,
                "minibatch": 1_024,
                "num_threads": 2,
            },
        ),
    ],
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer, shorter rounds")
    parser.add_argument("--transitions", type=int, default=None, help="acting ones per run")
    parser.add_argument("--rounds", type=int, default=None)
    parser.add_argument("--agents", type=int, nargs="+", default=[2, 5], choices=[2, 5])
    parser.add_argument("--libraries", nargs="+", default=list(MAKERS), choices=list(MAKERS))
    args = parser.parse_args()
    acting, rounds = (6_000, 2) if args.quick else (20_000, 5)
    acting = args.transitions or acting
    rounds = args.rounds or rounds

    import gymnasium
    import pettingzoo
    import stable_baselines3
    import torch
    import torchrl

    torch.set_num_threads(1)
    steps: dict[tuple[str, int, str], Step] = {}
    for agents in args.agents:
        for library in args.libraries:
            for side, settings in SIDES[library]:
                step = MAKERS[library](agents, **settings)
                step(2_048)  # warm-up: kernels, the first rollout or batch
                steps[library, agents, side] = step
    print_machine(np, pettingzoo, gymnasium, stable_baselines3, torch, torchrl)
    names = list(steps)
    cpu: dict[tuple[str, int, str], list[float]] = {name: [] for name in names}
    wall: dict[tuple[str, int, str], list[float]] = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            done, c, w = steps[name](acting)
            cpu[name].append(done / c)
            wall[name].append(done / w)

    def ratios(rates: dict[tuple[str, int, str], list[float]], name: Any) -> list[float]:
        base = (name[0], name[1], "parallel")
        return sorted(a / b for a, b in zip(rates[name], rates[base], strict=True))

    print(f"## acting transitions per second ({rounds} rounds of about {acting:,} each, T = 10)\n")
    print("| library | agents | game | CPU time | wall | ratio to parallel, CPU (min-max) | wall |")
    print("|---|---|---|---|---|---|---|")
    for name in names:
        spread = ratios(cpu, name)
        library, agents, side = name
        game = side
        print(
            f"| {library} | {agents} | {game} | {statistics.median(cpu[name]):,.0f} "
            f"| {statistics.median(wall[name]):,.0f} | {statistics.median(spread):.2f} "
            f"({spread[0]:.2f}-{spread[-1]:.2f}) | {statistics.median(ratios(wall, name)):.2f} |"
        )
    print_end()


if __name__ == "__main__":
    main()
