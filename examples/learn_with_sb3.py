"""The discrimination task learned by Stable-Baselines3's own PPO over SuperSuit, as a user writes it.

No training code of this project: the environment's arguments make the task learnable
(``intents``, the initiator's random draw; ``similarity``, a dense shaping), SuperSuit turns the
parallel game into SB3's vector env (one shared policy for every seat), and one call of
:func:`baselines.rl.warm_start.warm_start` starts every intent at a motion of its own. Then the
trained population is measured on held-out seeds beside the paper's agents, the lying judge and
random play (:func:`baselines.rl.evaluation.evaluate_population`).

    python examples/learn_with_sb3.py --seed 0 --out results/learn_with_sb3
    python examples/learn_with_sb3.py --seed 0 --no-warm-start --out results/learn_with_sb3_cold

Writes ``OUT/seed{S}.json``: the arguments, the training time, the training curve (bits per game
of each rollout, stochastic actions) and the held-out rows.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import supersuit as ss
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger

from baselines.rl.evaluation import evaluate_population, population_table
from baselines.rl.marl import seeded_vec_env
from baselines.rl.warm_start import warm_start
from imitation_env import imitation_game_v0


@dataclass
class Arguments:
    """The run's settings: the environment's, PPO's, and the held-out evaluation's."""

    seed: int = 0
    """Seeds torch, PPO, the games and the warm start."""
    num_agents: int = 2
    num_samples: int = 10
    """T, the trajectory's samples."""
    intents: int = 8
    similarity: float = 0.5
    """The shaping's weight (1 / m): both players get ``-similarity * distance`` per game."""
    frames: int = 204_800
    """Transitions PPO learns from, every seat's counted."""
    copies: int = 4
    """SuperSuit copies of the game stepped side by side."""
    initial_scale: float = 0.3
    """The Gaussian's initial standard deviation, in normalised action units."""
    warm_start: bool = True
    eval_games: int = 500
    eval_last: int = 200
    out: str = "results/learn_with_sb3"


class Curve(BaseCallback):
    """The training bits per game of each rollout: every game's info reaches each seat's slot."""

    def __init__(self, num_agents: int) -> None:
        super().__init__()
        self.num_agents = num_agents
        self.points: list[dict[str, float]] = []
        self.games = self.bits = 0.0

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "bits" in info:
                self.games += 1.0 / self.num_agents
                self.bits += info["bits"] / self.num_agents
        return True

    def _on_rollout_end(self) -> None:
        per_game = self.bits / self.games if self.games else 0.0
        self.points.append({"frames": self.num_timesteps, "bits_per_game": per_game})
        self.games = self.bits = 0.0


def main(args: Arguments) -> dict:
    """Train, measure on held-out seeds, write and return the results."""
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)  # small networks: more threads contend more than they compute
    game = imitation_game_v0.parallel_env(
        obs_type="flat", action_type="normalized", reward="discrimination", num_games=50,
        num_agents=args.num_agents, num_samples=args.num_samples, intents=args.intents,
        similarity=args.similarity,
    )  # fmt: skip
    vec = ss.pettingzoo_env_to_vec_env_v1(game)
    vec = ss.concat_vec_envs_v1(vec, args.copies, num_cpus=0, base_class="stable_baselines3")
    vec = seeded_vec_env(vec)  # SuperSuit's SB3 vector env has no seed(); this seeds its games
    model = PPO(
        "MlpPolicy", vec, gamma=0.9, gae_lambda=0.9, n_steps=256, batch_size=256, n_epochs=8,
        learning_rate=1e-3, ent_coef=1e-3, seed=args.seed, device="cpu",
        policy_kwargs={"log_std_init": float(np.log(args.initial_scale)), "net_arch": [128, 128]},
    )  # fmt: skip
    model.set_logger(Logger(folder=None, output_formats=[]))  # else SB3 makes a folder in /tmp
    residual = None
    if args.warm_start:
        residual = warm_start(
            lambda obs: model.policy.get_distribution(obs).distribution.mean,
            model.policy.parameters(),
            num_agents=args.num_agents, intents=args.intents, num_samples=args.num_samples,
            seed=args.seed,
        )  # fmt: skip
    curve = Curve(args.num_agents)
    started = time.perf_counter()
    model.learn(args.frames, callback=curve)
    seconds = time.perf_counter() - started

    def actor(observation: np.ndarray) -> np.ndarray:
        return model.predict(observation, deterministic=True)[0]

    table = evaluate_population(
        lambda agent: actor, num_agents=args.num_agents, intents=args.intents,
        num_games=args.eval_games, last=args.eval_last, num_samples=args.num_samples,
    )  # fmt: skip
    print(population_table(table, name="SB3 PPO" + (", warm start" if args.warm_start else "")))
    results = {
        "arguments": dataclasses.asdict(args),
        "warm_start_residual": residual,
        "train_seconds": seconds,
        "curve": curve.points,
        "held_out": table,
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"seed{args.seed}.json").write_text(json.dumps(results, indent=1, default=str))
    return results


def parse(argv: list[str] | None = None) -> Arguments:
    """Return the :class:`Arguments` of the command line (``--name value``, ``--no-warm-start``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for field in dataclasses.fields(Arguments):
        if field.name == "warm_start":
            parser.add_argument("--no-warm-start", dest="warm_start", action="store_false")
        else:
            flag = "--" + field.name.replace("_", "-")
            parser.add_argument(flag, type=type(field.default), default=field.default)
    return Arguments(**vars(parser.parse_args(argv)))


if __name__ == "__main__":
    main(parse())
