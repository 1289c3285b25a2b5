"""Train every agent of the population with one shared PPO policy, through SuperSuit.

The parallel game (every agent acts at every step, idle agents' actions are ignored) is wrapped in
:class:`imitation_env.flat.FlatSeatsParallel`: SuperSuit's vector wrappers and Stable-Baselines3's
``MlpPolicy`` need flat Box spaces, and the game's Dict observation (phase, trajectory, verdict) is
flattened there, into [phase one-hot, verdict one-hot, the seat's own demonstration when it judges,
the trajectory in normalised action-frame units]; actions are normalised motions and a verdict. Then
``pettingzoo_env_to_vec_env_v1`` makes one vector-env slot per agent and ``concat_vec_envs_v1``
stacks ``--copies`` games, so a single PPO model (parameter sharing) plays every seat and learns
from all of them. The phase in the observation tells the shared policy its role.

The reward is the similarity reward (both players get minus the ground-truth DTW distance of the
imitation, metres): the verdict reward would teach the judging initiator to always say success.
After training, the shared policy plays every seat of the AEC game on held-out seeds
(:class:`baselines.rl.learned.SB3Policy`, ``role="any"``) next to a population of the paper's
section-3 agents and a random population, on the same seeds.

    python examples/train_shared_ppo_supersuit.py --timesteps 100000 --out results/shared_ppo
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import ClassVar

import numpy as np

from baselines.rl.evaluation import HeldOut, add_arguments, plot_curve, seat_panels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=100_000, help="PPO steps (all slots)")
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument("--copies", type=int, default=4, help="games played side by side")
    parser.add_argument("--games-per-episode", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    add_arguments(
        parser,
        eval_every=10_000,
        eval_every_help="timesteps between evals",
        out="results/shared_ppo",
    )
    args = parser.parse_args()

    import supersuit as ss
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor

    from baselines.rl.evaluation import describe_point, eval_callback, print_tables, write_results
    from baselines.rl.learned import SB3Policy
    from baselines.rl.marl import seeded_vec_env
    from imitation_env import imitation_game_v0
    from imitation_env.flat import FlatSeatsParallel
    from imitation_env.imitation_game_v0 import Phase

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    agents = [f"agent_{i}" for i in range(args.agents)]
    game = dict(num_agents=args.agents, reward="similarity")
    held_out = HeldOut(args.eval_seeds, agents, **game)

    parallel = FlatSeatsParallel(
        imitation_game_v0.parallel_env(num_games=args.games_per_episode, **game)
    )
    vec = ss.pettingzoo_env_to_vec_env_v1(parallel)
    vec = ss.concat_vec_envs_v1(vec, args.copies, num_cpus=0, base_class="stable_baselines3")

    vec = VecMonitor(seeded_vec_env(vec))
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
    model.set_logger(Logger(folder=None, output_formats=[]))  # else SB3 makes a folder in /tmp

    class Recording(SB3Policy):
        """The shared policy, remembering the motions it demonstrates (metres, action frame)."""

        demonstrations: ClassVar[list[np.ndarray]] = []

        def act(self, observation):
            action = super().act(observation)
            if int(observation["phase"]) == Phase.DEMONSTRATE:
                Recording.demonstrations.append(action[:6].copy())
            return action

    def shared(model):
        """The shared policy, for any seat (one model plays them all: ``agent`` is not read)."""
        return lambda agent=None: SB3Policy(model, role="any")

    curve: list[dict] = []

    def curve_point(model, steps: int) -> None:
        point = {
            "timesteps": steps,
            **held_out.point(shared(model), shared(model), args.curve_games),
        }
        curve.append(point)
        print(f"{steps:7d} steps: {describe_point(point)}", flush=True)

    callback = eval_callback(args.eval_every, curve_point)
    start = time.perf_counter()
    model.learn(args.timesteps, callback=callback)
    train_seconds = time.perf_counter() - start - callback.eval_seconds
    model.save(args.out / "model")
    curve_point(model, model.num_timesteps)
    vec.close()

    start = time.perf_counter()
    Recording.demonstrations.clear()
    loaded = PPO.load(args.out / "model.zip", device="cpu")
    final_self_play = held_out.self_play_table(
        "learned (shared PPO)", lambda agent: Recording(loaded, role="any"), args.eval_games
    )
    spread = float(np.std(np.stack(Recording.demonstrations), axis=0).mean())
    final_imitator = held_out.imitator_table(
        "learned (shared PPO)", shared(loaded), args.eval_games
    )
    eval_seconds = time.perf_counter() - start
    results = {
        "command": vars(args) | {"out": str(args.out)},
        "train_seconds": train_seconds,
        "final_eval_seconds": eval_seconds,
        "final_self_play": final_self_play,
        "final_as_imitator": final_imitator,
        "learned_demonstration_spread_m": spread,
        "curve": curve,
        "curve_baselines": held_out.baselines(args.curve_games),
    }
    write_results(args.out / "results.json", results)
    print(f"trained {model.num_timesteps} steps in {train_seconds:.0f} s (without the evaluations)")
    print_tables(
        {
            f"self-play, {args.agents} agents, random pairing": final_self_play,
            "as the imitator against the paper's initiator": final_imitator,
        },
        args.eval_seeds,
        args.eval_games,
    )
    print(f"learned demonstrations (self-play): mean per-coordinate std {spread:.3f} m")
    plot(results, args.out / "learning_curve.png")


def plot(results: dict, path: Path) -> None:
    """Draw the held-out mean distances against timesteps, with the baselines as lines."""
    plot_curve(
        path,
        [point["timesteps"] for point in results["curve"]],
        seat_panels(results, "shared PPO"),
        label="shared PPO",
        xlabel="training steps (all vector-env slots)",
        title="Parameter-shared PPO through SuperSuit",
        sharey=True,
    )


if __name__ == "__main__":
    main()
