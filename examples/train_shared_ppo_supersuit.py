"""Train every agent of the population with one shared PPO policy, through SuperSuit.

The parallel game (every agent acts at every step, idle agents' actions are ignored) is wrapped in
:class:`baselines.role_env.FlatSeatsParallel`: SuperSuit's vector wrappers and Stable-Baselines3's
``MlpPolicy`` need flat Box spaces, and the game's Dict observation (phase, trajectory, verdict) is
flattened there, into [phase one-hot, verdict one-hot, the seat's own demonstration when it judges,
the trajectory in normalised action-frame units]; actions are normalised motions and a verdict. Then
``pettingzoo_env_to_vec_env_v1`` makes one vector-env slot per agent and ``concat_vec_envs_v1``
stacks ``--copies`` games, so a single PPO model (parameter sharing) plays every seat and learns
from all of them. The phase in the observation tells the shared policy its role.

The reward is the similarity reward (both players get minus the ground-truth DTW distance of the
imitation, metres): the verdict reward would teach the judging initiator to always say success.
After training, the shared policy plays every seat of the AEC game on held-out seeds
(:class:`baselines.learned.SB3Policy`, ``role="any"``) next to a population of the paper's
section-3 agents and a random population, on the same seeds.

    python examples/train_shared_ppo_supersuit.py --timesteps 100000 --out results/shared_ppo
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=100_000, help="PPO steps (all slots)")
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument("--copies", type=int, default=4, help="games played side by side")
    parser.add_argument("--games-per-episode", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-seeds", type=int, nargs="+", default=[1000, 1001, 1002, 1003, 1004])
    parser.add_argument("--eval-games", type=int, default=500, help="games per held-out seed")
    parser.add_argument("--eval-every", type=int, default=10_000, help="timesteps between evals")
    parser.add_argument("--curve-games", type=int, default=100, help="games per seed for the curve")
    parser.add_argument("--out", type=Path, default=Path("results/shared_ppo"))
    args = parser.parse_args()

    import supersuit as ss
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

    from baselines.learned import SB3Policy
    from baselines.random_policy import RandomPolicy
    from baselines.role_env import FlatSeatsParallel, paper_agent
    from baselines.rollout import evaluate
    from imitation_env import imitation_game_v0
    from imitation_env.imitation_game_v0 import Phase

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    agents = [f"agent_{i}" for i in range(args.agents)]
    game = dict(num_agents=args.agents, reward="similarity")

    parallel = FlatSeatsParallel(
        imitation_game_v0.parallel_env(num_games=args.games_per_episode, **game)
    )
    vec = ss.pettingzoo_env_to_vec_env_v1(parallel)
    vec = ss.concat_vec_envs_v1(vec, args.copies, num_cpus=0, base_class="stable_baselines3")

    class Seeded(VecEnvWrapper):
        """Seeding for SuperSuit's SB3 wrapper, whose seed() (which PPO calls) reaches a
        ConcatVecEnv that has none: the games are seeded at the next reset (copy i with seed + i),
        and every later reset continues their seeded streams."""

        def __init__(self, venv) -> None:
            super().__init__(venv)
            self.pending_seed: int | None = None

        def seed(self, seed: int | None = None) -> list[None]:
            self.pending_seed = seed
            return [None] * self.num_envs

        def reset(self) -> np.ndarray:
            if self.pending_seed is not None:
                self.venv.venv.reset(seed=self.pending_seed)
                self.pending_seed = None
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

    vec = VecMonitor(Seeded(vec))
    # gamma = 0.5: in the parallel game the initiator's demonstration is rewarded one step later
    # (at the imitation), so a little discounting is needed to credit it; nothing lasts longer.
    model = PPO(
        "MlpPolicy",
        vec,
        gamma=0.5,
        n_steps=256,
        batch_size=256,
        learning_rate=1e-3,
        seed=args.seed,
        device="cpu",
        verbose=0,
    )

    class Recording(SB3Policy):
        """The shared policy, remembering the motions it demonstrates (metres, action frame)."""

        demonstrations: list[np.ndarray] = []

        def act(self, observation):
            action = super().act(observation)
            if int(observation["phase"]) == Phase.DEMONSTRATE:
                Recording.demonstrations.append(action[:6].copy())
            return action

    def population(make):
        return lambda: {agent: make() for agent in agents}

    def self_play(make, games):
        """Every seat of the population played by ``make()``."""
        return evaluate(population(make), args.eval_seeds, games, **game)

    def as_imitator(make, games):
        """``make()`` as the imitator against the paper's initiator (two agents, fixed pairing)."""
        return evaluate(
            lambda: {"agent_0": paper_agent(feedback=True), "agent_1": make()},
            args.eval_seeds,
            games,
            pairing="fixed",
        )

    def shared(model):
        return lambda: SB3Policy(model, role="any")

    curve: list[dict] = []

    def curve_point(model, steps):
        point = {
            "timesteps": steps,
            "self_play": self_play(shared(model), args.curve_games),
            "as_imitator": as_imitator(shared(model), args.curve_games),
        }
        curve.append(point)
        print(
            f"{steps:7d} steps: self-play distance {point['self_play']['mean_distance']:.3f} m, "
            f"as imitator {point['as_imitator']['mean_distance']:.3f} m",
            flush=True,
        )

    class Curve(BaseCallback):
        """Held-out evaluation every ``--eval-every`` steps (its time is not training time)."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = 0
            self.eval_seconds = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                start = time.perf_counter()
                curve_point(self.model, self.num_timesteps)
                self.eval_seconds += time.perf_counter() - start
                self.next_eval += args.eval_every
            return True

    callback = Curve()
    start = time.perf_counter()
    model.learn(args.timesteps, callback=callback)
    train_seconds = time.perf_counter() - start - callback.eval_seconds
    model.save(args.out / "model")
    curve_point(model, model.num_timesteps)
    vec.close()

    start = time.perf_counter()
    Recording.demonstrations.clear()
    loaded = PPO.load(args.out / "model.zip", device="cpu")
    final_self_play = {
        "learned (shared PPO)": self_play(lambda: Recording(loaded, role="any"), args.eval_games),
        "paper's agents": self_play(lambda: paper_agent(feedback=True), args.eval_games),
        "random": self_play(RandomPolicy, args.eval_games),
    }
    spread = float(np.std(np.stack(Recording.demonstrations), axis=0).mean())
    final_imitator = {
        "learned (shared PPO)": as_imitator(shared(loaded), args.eval_games),
        "paper's imitator": as_imitator(lambda: paper_agent(feedback=True), args.eval_games),
        "random": as_imitator(RandomPolicy, args.eval_games),
    }
    eval_seconds = time.perf_counter() - start
    baselines = {
        "self_play": {
            "paper's agents": self_play(lambda: paper_agent(True), args.curve_games),
            "random": self_play(RandomPolicy, args.curve_games),
        },
        "as_imitator": {
            "paper's imitator": as_imitator(lambda: paper_agent(True), args.curve_games),
            "random": as_imitator(RandomPolicy, args.curve_games),
        },
    }
    results = {
        "command": vars(args) | {"out": str(args.out)},
        "train_seconds": train_seconds,
        "final_eval_seconds": eval_seconds,
        "final_self_play": final_self_play,
        "final_as_imitator": final_imitator,
        "learned_demonstration_spread_m": spread,
        "curve": curve,
        "curve_baselines": baselines,
    }
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    print(f"trained {model.num_timesteps} steps in {train_seconds:.0f} s (without the evaluations)")
    games = f"({len(args.eval_seeds)} seeds x {args.eval_games} games)"
    for title, table in (
        (f"self-play, {args.agents} agents, random pairing", final_self_play),
        ("as the imitator against the paper's initiator", final_imitator),
    ):
        print(title, games)
        for name, result in table.items():
            print(
                f"  {name:22s} distance {result['mean_distance']:.3f} m  "
                f"success {result['success_ratio']:.3f}"
            )
    print(f"learned demonstrations (self-play): mean per-coordinate std {spread:.3f} m")
    plot(results, args.out / "learning_curve.png")


def plot(results: dict, path: Path) -> None:
    """Draw the held-out mean distances against timesteps, with the baselines as lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = results["curve"]
    steps = [point["timesteps"] for point in curve]
    figure, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
    for axis, key, title in (
        (axes[0], "self_play", "self-play (every seat shared PPO)"),
        (axes[1], "as_imitator", "as the imitator vs the paper's initiator"),
    ):
        distances = [point[key]["mean_distance"] for point in curve]
        axis.plot(steps, distances, "o-", label="shared PPO")
        baselines = results["curve_baselines"][key].items()
        for (name, result), style in zip(baselines, ("--", ":"), strict=True):
            axis.axhline(result["mean_distance"], linestyle=style, color="grey", label=name)
        axis.set_yscale("log")
        axis.set_xlabel("training steps (all vector-env slots)")
        axis.set_title(title)
        axis.legend()
    axes[0].set_ylabel("mean DTW distance (m), held-out seeds")
    figure.suptitle("Parameter-shared PPO through SuperSuit")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
