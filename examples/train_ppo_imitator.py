"""Train PPO (Stable-Baselines3) as the imitator against the paper's initiator, then compare.

The learned seat is ``agent_1`` of a two-agent game with ``pairing="fixed"`` (``agent_0`` always
demonstrates and judges, with the paper's section-3 learner), seen through
:class:`baselines.role_env.RoleEnv`: O1 in normalised action-frame units in, a normalised motion
out, the similarity reward (minus the ground-truth DTW distance, metres) by default. Every
``--eval-every`` timesteps, and at the end, the deterministic policy plays ``--eval-games`` games on
each held-out seed in the AEC game (:func:`baselines.rollout.evaluate`); the paper's imitator, the
random policy and a category-free reference (O1's end points through the calibration: the noise
floor) play the same seeds against the same initiator. Writes to ``--out``: the model
(``model.zip``), the measurements (``results.json``) and the learning curve (``learning_curve.png``).

    python examples/train_ppo_imitator.py --timesteps 50000 --out results/ppo_imitator
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from baselines.policy import Policy
from imitation_env.imitation_game_v0 import Phase, make_action


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=50_000, help="PPO steps (one per game)")
    parser.add_argument("--seed", type=int, default=0, help="training seed (PPO and the games)")
    parser.add_argument("--games-per-episode", type=int, default=20)
    parser.add_argument("--reward", choices=("similarity", "verdict"), default="similarity")
    parser.add_argument("--eval-seeds", type=int, nargs="+", default=[1000, 1001, 1002, 1003, 1004])
    parser.add_argument("--eval-games", type=int, default=500, help="games per held-out seed")
    parser.add_argument("--eval-every", type=int, default=5_000, help="timesteps between evals")
    parser.add_argument("--curve-games", type=int, default=100, help="games per seed for the curve")
    parser.add_argument("--out", type=Path, default=Path("results/ppo_imitator"))
    args = parser.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    from baselines.learned import SB3Policy
    from baselines.random_policy import RandomPolicy
    from baselines.role_env import RoleEnv, paper_agent
    from baselines.rollout import evaluate

    torch.set_num_threads(
        1
    )  # the machines are small and shared; a tiny MLP gains nothing from more
    args.out.mkdir(parents=True, exist_ok=True)

    def against_paper_initiator(imitator):
        return lambda: {"agent_0": paper_agent(feedback=True), "agent_1": imitator()}

    def measure(imitator, games):
        return evaluate(against_paper_initiator(imitator), args.eval_seeds, games, pairing="fixed")

    env = Monitor(RoleEnv(num_games=args.games_per_episode, reward=args.reward))
    # gamma = 0: each game is one decision of the imitator, and its reward (the similarity of
    # this imitation) does not depend on later ones. A good imitation is precise (the noise floor
    # is a few tenths of a metre of DTW distance): a smaller initial exploration (log std -1) and
    # a learning rate decaying to 0 halved the final distance in our runs (docs/LEARNED.md).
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

    curve: list[dict] = []

    class Curve(BaseCallback):
        """Held-out evaluation every ``--eval-every`` steps (its time is not training time)."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = 0
            self.eval_seconds = 0.0

        def _on_step(self) -> bool:
            if self.num_timesteps >= self.next_eval:
                start = time.perf_counter()
                result = measure(lambda: SB3Policy(self.model), args.curve_games)
                self.eval_seconds += time.perf_counter() - start
                curve.append({"timesteps": self.num_timesteps, **result})
                print(
                    f"{self.num_timesteps:7d} steps: distance {result['mean_distance']:.3f} m, "
                    f"success {result['success_ratio']:.3f}",
                    flush=True,
                )
                self.next_eval += args.eval_every
            return True

    callback = Curve()
    start = time.perf_counter()
    model.learn(args.timesteps, callback=callback)
    wall = time.perf_counter() - start
    train_seconds = wall - callback.eval_seconds
    model.save(args.out / "model")
    curve.append(
        {"timesteps": model.num_timesteps, **measure(lambda: SB3Policy(model), args.curve_games)}
    )

    start = time.perf_counter()
    final = {
        "learned (PPO)": measure(lambda: SB3Policy.load(args.out / "model.zip"), args.eval_games),
        "paper's imitator": measure(lambda: paper_agent(feedback=True), args.eval_games),
        "random": measure(RandomPolicy, args.eval_games),
        "copy O1's end points": measure(CopyEndPoints, args.eval_games),
    }
    eval_seconds = time.perf_counter() - start
    curve_baselines = {
        name: measure(make, args.curve_games)
        for name, make in (
            ("paper's imitator", lambda: paper_agent(True)),
            ("random", RandomPolicy),
        )
    }
    results = {
        "command": vars(args) | {"out": str(args.out)},
        "train_seconds": train_seconds,
        "final_eval_seconds": eval_seconds,
        "final": final,
        "curve": curve,
        "curve_baselines": curve_baselines,
        "episode_rewards": [float(r) for r in env.get_episode_rewards()],
    }
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    print(f"trained {model.num_timesteps} steps in {train_seconds:.0f} s (without the evaluations)")
    for name, result in final.items():
        print(
            f"{name:22s} distance {result['mean_distance']:.3f} m  "
            f"success {result['success_ratio']:.3f}  ({len(args.eval_seeds)} seeds x "
            f"{args.eval_games} games)"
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = results["curve"]
    steps = np.array([point["timesteps"] for point in curve])
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 3.8))
    for axis, key, label in (
        (left, "mean_distance", "mean DTW distance (m), held-out seeds"),
        (right, "success_ratio", "imitative success, held-out seeds"),
    ):
        axis.plot(steps, [point[key] for point in curve], "o-", label="PPO imitator")
        for (name, result), style in zip(
            results["curve_baselines"].items(), ("--", ":"), strict=True
        ):
            axis.axhline(result[key], linestyle=style, color="grey", label=name)
        axis.set_xlabel("training steps (games)")
        axis.set_ylabel(label)
    left.set_yscale("log")
    right.legend(loc="lower right")
    figure.suptitle("PPO as the imitator against the paper's initiator (pairing fixed)")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
