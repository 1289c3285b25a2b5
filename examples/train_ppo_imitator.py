"""Train PPO (Stable-Baselines3) as the imitator against the paper's initiator, then compare.

The learned seat is ``agent_1`` of a two-agent game with ``pairing="fixed"`` (``agent_0`` always
demonstrates and judges, with the paper's section-3 learner), seen through
:class:`baselines.rl.role_env.RoleEnv`: O1 in normalised action-frame units in, a normalised motion
out, the similarity reward (minus the ground-truth DTW distance, metres) by default. Every
``--eval-every`` timesteps, and at the end, the deterministic policy plays ``--eval-games`` games on
each held-out seed in the AEC game (:func:`baselines.agents.rollout.evaluate`); the paper's imitator, the
random policy and a category-free reference (O1's end points through the calibration: the noise
floor) play the same seeds against the same initiator. Writes to ``--out``: the model
(``model.zip``), the measurements (``results.json``) and the learning curve (``learning_curve.png``).

    python examples/train_ppo_imitator.py --timesteps 50000 --out results/ppo_imitator
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from baselines.agents.policy import Policy
from baselines.rl.evaluation import HeldOut, Panel, add_arguments, plot_curve
from imitation_env.imitation_game_v0 import Phase, make_action


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=50_000, help="PPO steps (one per game)")
    parser.add_argument("--seed", type=int, default=0, help="training seed (PPO and the games)")
    parser.add_argument("--games-per-episode", type=int, default=20)
    parser.add_argument("--reward", choices=("similarity", "verdict"), default="similarity")
    add_arguments(
        parser,
        eval_every=5_000,
        eval_every_help="timesteps between evals",
        out="results/ppo_imitator",
    )
    args = parser.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.monitor import Monitor

    from baselines.rl.evaluation import eval_callback, print_tables, write_results
    from baselines.rl.learned import SB3Policy
    from baselines.rl.role_env import RoleEnv

    torch.set_num_threads(
        1
    )  # the machines are small and shared; a tiny MLP gains nothing from more
    args.out.mkdir(parents=True, exist_ok=True)
    held_out = HeldOut(args.eval_seeds)

    env = Monitor(RoleEnv(num_games=args.games_per_episode, reward=args.reward))
    # gamma = 0: each game is one decision of the imitator, and its reward (the similarity of
    # this imitation) does not depend on later ones. A good imitation is precise (the noise floor
    # is below a tenth of a metre of DTW distance): a smaller initial exploration (log std -1) and
    # a learning rate decaying to 0 cut the final distance from 0.61 m to 0.16 m in our runs
    # (docs/LEARNED.md).
    model = PPO(
        "MlpPolicy",
        env,
        gamma=0.0,
        n_steps=256,
        batch_size=64,
        learning_rate=linear_decay,
        policy_kwargs=dict(log_std_init=-1.0),
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    model.set_logger(Logger(folder=None, output_formats=[]))  # else SB3 makes a folder in /tmp

    curve: list[dict] = []

    def curve_point(model, steps: int) -> None:
        result = held_out.as_imitator(lambda: SB3Policy(model), args.curve_games)
        curve.append({"timesteps": steps, **result})
        print(
            f"{steps:7d} steps: distance {result['mean_distance']:.3f} m, "
            f"success {result['success_ratio']:.3f}",
            flush=True,
        )

    callback = eval_callback(args.eval_every, curve_point)
    start = time.perf_counter()
    model.learn(args.timesteps, callback=callback)
    wall = time.perf_counter() - start
    train_seconds = wall - callback.eval_seconds
    model.save(args.out / "model")
    curve.append(
        {
            "timesteps": model.num_timesteps,
            **held_out.as_imitator(lambda: SB3Policy(model), args.curve_games),
        }
    )

    start = time.perf_counter()
    final = held_out.imitator_table(
        "learned (PPO)",
        lambda: SB3Policy.load(args.out / "model.zip"),
        args.eval_games,
        more={"copy O1's end points": CopyEndPoints},
    )
    eval_seconds = time.perf_counter() - start
    results = {
        "command": vars(args) | {"out": str(args.out)},
        "train_seconds": train_seconds,
        "final_eval_seconds": eval_seconds,
        "final": final,
        "curve": curve,
        "curve_baselines": held_out.imitator_baselines(args.curve_games),
        "episode_rewards": [float(r) for r in env.get_episode_rewards()],
    }
    write_results(args.out / "results.json", results)
    print(f"trained {model.num_timesteps} steps in {train_seconds:.0f} s (without the evaluations)")
    print_tables(
        {"as the imitator against the paper's initiator": final},
        args.eval_seeds,
        args.eval_games,
    )
    plot(results, args.out / "learning_curve.png")


class CopyEndPoints(Policy):
    """A reference imitator without categories: O1's first and last points, calibrated.

    It executes the action the paper's imitator recovers from O1 for a new category; its distance
    is the floor that the noise sets for any imitator.
    """

    def act(self, observation):
        """Return O1's end points mapped to the action frame (IMITATE), else a neutral action."""
        if int(observation["phase"]) != Phase.IMITATE:
            return make_action()
        ends = np.asarray(observation["trajectory"], dtype=np.float64)[[0, -1]]
        motion = self.body.to_action_frame(ends).reshape(-1)
        return np.clip(make_action(motion), self.action_space.low, self.action_space.high)


def linear_decay(remaining: float) -> float:
    """Return PPO's learning rate when ``remaining`` (1 -> 0) of the training is left."""
    return 1e-3 * remaining


def plot(results: dict, path: Path) -> None:
    """Draw held-out distance and success against timesteps, with the baselines as lines."""
    curve, baselines = results["curve"], results["curve_baselines"]
    plot_curve(
        path,
        [point["timesteps"] for point in curve],
        [
            Panel.of(
                curve,
                baselines,
                "mean_distance",
                ylabel="mean DTW distance (m), held-out seeds",
                legend=None,
            ),
            Panel.of(
                curve,
                baselines,
                "success_ratio",
                ylabel="imitative success, held-out seeds",
                log=False,
                legend="lower right",
            ),
        ],
        label="PPO imitator",
        xlabel="training steps (games)",
        title="PPO as the imitator against the paper's initiator (pairing fixed)",
    )


if __name__ == "__main__":
    main()
