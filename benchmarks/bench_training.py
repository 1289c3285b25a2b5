"""Training throughput: SB3 shared-parameter PPO on the acting seats against the SuperSuit path.

An *acting transition* is one step of one seat that acts (one phase of one game). Contenders, the
training game of ``baselines.rl.marl`` for ``MarlConfig(library="sb3", num_agents=2, intents=8,
num_samples=10, similarity=1.0, num_games=50)``: 2 agents with feedback, T = 10,
``intents=8``, ``num_games=50``, ``reward="discrimination"`` with the similarity shaping at
weight 1.0 (not annealed):

* ``train_sb3``: the model :func:`baselines.rl.marl.sb3_model` builds for
  ``baselines.rl.marl.train_sb3`` (SuperSuit's vector env over 4 copies of the training game,
  ``FlatSeatsParallel`` over ``parallel_env``: 8 SB3 envs, one per seat, ``n_steps=256``); every
  parallel step is 2 SB3 transitions of which exactly 1 acts, so its acting transitions are its
  ``num_timesteps / 2``;
* ``ActingSeatsVecEnv``: :class:`imitation_env.sb3.ActingSeatsVecEnv` over
  ``vector_env(num_envs=64)`` of the same settings, ``n_steps=32``; each SB3 transition acts.

Both models have :func:`~baselines.rl.marl.sb3_model`'s PPO hyperparameters (``MarlConfig``'s
defaults): ``gamma=0.9``, ``gae_lambda=0.9``, ``batch_size=256``, ``n_epochs=8``,
``learning_rate=1e-3``, ``clip_range=0.2``, ``ent_coef=1e-3``, ``log_std_init=log 0.3``,
``net_arch=[128, 128]``, CPU, seed 0, and the same 2,048 SB3 transitions per rollout (8 x 256,
64 x 32), so each SB3 transition gets the same gradient work; ``train_sb3``'s path spends half of
it on idle seats. torch runs on one thread.

Measured in rounds after a warm-up ``learn`` each: each round calls ``model.learn`` on every
contender for about ``--transitions`` acting transitions, in an order that rotates from round to
round, timed by the process's CPU time (``time.process_time``: torch on one thread, so this is the
run's work, which other processes on a shared machine do not inflate) and by the wall clock.
Reported per contender: the median over the rounds of acting transitions per second, and the ratio
to ``train_sb3`` taken within each round (median, min-max). Run by hand::

    python benchmarks/bench_training.py            # 5 rounds of 20,000 acting transitions
    python benchmarks/bench_training.py --quick    # 2 rounds of 6,000
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from _machine import print_end, print_machine  # benchmarks/_machine.py, beside this script

from baselines.rl.marl import MarlConfig, sb3_model, sb3_ppo

N = 64
COPIES = 4  # train_sb3's default
ROLLOUT = 2_048  # SB3 transitions per rollout, every contender
GAME = {"num_agents": 2, "num_games": 50, "num_samples": 10, "intents": 8}
CONFIG = MarlConfig(
    library="sb3", num_agents=2, intents=8, similarity=1.0, num_games=50, num_samples=10
)
OLD = "train_sb3 (SuperSuit, discrimination)"
NEW = f"ActingSeatsVecEnv N={N} (discrimination)"


def ppo(venv: Any, n_steps: int) -> Any:
    """PPO with :func:`baselines.rl.marl.sb3_model`'s hyperparameters over ``venv``."""
    return sb3_ppo(CONFIG, venv, n_steps)


def acting_seats() -> Any:
    from stable_baselines3.common.vec_env import VecMonitor

    from imitation_env.sb3 import ActingSeatsVecEnv

    venv = ActingSeatsVecEnv(
        num_envs=N, reward="discrimination", similarity=CONFIG.similarity, **GAME
    )
    venv.seed(0)
    return ppo(VecMonitor(venv), ROLLOUT // N)


def timed_learn(model: Any, acting: int, per_timestep: float) -> tuple[float, float, float]:
    """``model.learn`` for about ``acting`` acting transitions; (acting done, CPU s, wall s)."""
    before = model.num_timesteps
    wall0, cpu0 = time.perf_counter(), time.process_time()
    model.learn(int(acting / per_timestep), reset_num_timesteps=False)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    return (model.num_timesteps - before) * per_timestep, cpu, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer, shorter rounds")
    parser.add_argument("--transitions", type=int, default=None, help="acting ones per run")
    parser.add_argument("--rounds", type=int, default=None)
    args = parser.parse_args()
    acting, rounds = (6_000, 2) if args.quick else (20_000, 5)
    acting = args.transitions or acting
    rounds = args.rounds or rounds

    import gymnasium
    import pettingzoo
    import stable_baselines3
    import torch

    torch.set_num_threads(1)
    makers: dict[str, tuple[Callable[[], Any], float]] = {
        OLD: (lambda: sb3_model(CONFIG, COPIES)[0], 0.5),  # 2 SB3 transitions per acting one
        NEW: (acting_seats, 1.0),
    }
    models = {}
    for name, (make, per_timestep) in makers.items():
        models[name] = make()
        timed_learn(models[name], ROLLOUT, per_timestep)  # warm-up: kernels, first rollout
    print_machine(np, pettingzoo, gymnasium, stable_baselines3, torch)
    names = list(makers)
    cpu: dict[str, list[float]] = {name: [] for name in names}
    wall: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            done, c, w = timed_learn(models[name], acting, makers[name][1])
            cpu[name].append(done / c)
            wall[name].append(done / w)

    def ratios(rates: dict[str, list[float]], name: str) -> list[float]:
        return sorted(a / b for a, b in zip(rates[name], rates[OLD], strict=True))

    print(
        f"## SB3 PPO, acting transitions per second ({rounds} rounds of about {acting:,} each, "
        "2 agents, T = 10)\n"
    )
    print("| contender | CPU time | wall | ratio to train_sb3, CPU (min-max) | ratio, wall |")
    print("|---|---|---|---|---|")
    for name in names:
        spread = ratios(cpu, name)
        print(
            f"| {name} | {statistics.median(cpu[name]):,.0f} | {statistics.median(wall[name]):,.0f}"
            f" | {statistics.median(spread):.2f} ({spread[0]:.2f}-{spread[-1]:.2f}) "
            f"| {statistics.median(ratios(wall, name)):.2f} |"
        )
    print_end()


if __name__ == "__main__":
    main()
