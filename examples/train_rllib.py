"""Train multi-agent PPO with RLlib on the imitation game, on a local Ray instance or a cluster.

The AEC game goes through RLlib's PettingZoo wrapper (``ray.rllib.env.wrappers.pettingzoo_env.
PettingZooEnv``: turn-based, one agent observes and acts per step; an agent's reward is what it
collected since its previous turn). RLlib's new API stack (RLModule, Learner, EnvRunner: the
default of Ray 2.61) is used. It cannot build a model for the game's Dict observation by itself
("No default encoder config for obs space=Dict"); its ``FlattenObservations`` connector makes it
work but flattens the camera-frame trajectory as it is. The old API stack fails on the Dict
observation in Ray 2.61 (a flattened-size mismatch between its preprocessor and its model). So the
game is wrapped in :class:`imitation_env.flat.FlatSeats` first: flat Box observations with the
trajectory in normalised action-frame units and [-1, 1] actions, the same encoding
:class:`baselines.rl.learned.RLlibPolicy` applies when the trained modules play the AEC game.

``--policies per-agent`` (default) trains one module per agent (``agent_0``, ``agent_1``, ...);
``--policies shared`` one module ``shared`` for all (parameter sharing). The similarity reward is
used (the verdict reward would teach a judging initiator to always say success). After training,
the modules restored from the checkpoint play every seat of the AEC game on held-out seeds, and
``agent_1``'s (or the shared) module plays the imitator against the paper's initiator; the paper's
agents and random play the same seeds.

Local (starts Ray on this machine with ``--num-cpus`` CPUs)::

    python examples/train_rllib.py --iterations 20 --out results/rllib

On an existing Ray cluster, pass its address (``ray start --head`` prints it; ``auto`` finds a
cluster started on this machine). The packages ``imitation_env`` and ``baselines`` are shipped to
the cluster with the job (``runtime_env`` ``py_modules``); the nodes need the dependencies
(``pip install "imitation-env[ray]"`` or the same packages), and ``--env-runners`` spreads sampling
over the cluster::

    python examples/train_rllib.py --address auto --env-runners 8 --iterations 200
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from baselines.rl.evaluation import HeldOut, add_arguments, plot_curve, seat_panels


def _pin_hash_seed() -> None:
    """Restart this script with PYTHONHASHSEED=0 unless it is already pinned.

    RLlib's results depend on Python's string hashing (measured: the same --seed under hash seeds 0
    and 1 gave different models), so the same --seed gives the same results only with a fixed hash
    seed; Ray's worker processes inherit it from the environment.
    """
    if os.environ.get("PYTHONHASHSEED") != "0":
        os.environ["PYTHONHASHSEED"] = "0"
        os.execv(sys.executable, [sys.executable, *sys.argv])


def main() -> None:
    _pin_hash_seed()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--address", default=None, help="an existing Ray cluster (default: local)")
    parser.add_argument("--num-cpus", type=int, default=2, help="CPUs of the local Ray instance")
    parser.add_argument("--env-runners", type=int, default=0, help="0: sample in the driver")
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--batch", type=int, default=2000, help="env steps per iteration")
    parser.add_argument("--policies", choices=("per-agent", "shared"), default="per-agent")
    parser.add_argument("--agents", type=int, default=2)
    parser.add_argument("--games-per-episode", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    add_arguments(
        parser, eval_every=2, eval_every_help="iterations between evals", out="results/rllib"
    )
    args = parser.parse_args()

    import ray
    import torch
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.env.wrappers.pettingzoo_env import PettingZooEnv
    from ray.tune.registry import register_env

    import baselines
    import imitation_env
    from baselines.rl.evaluation import describe_point, print_tables, write_results
    from baselines.rl.learned import RLlibPolicy
    from imitation_env import imitation_game_v0
    from imitation_env.flat import FlatSeats

    torch.set_num_threads(1)
    args.out = args.out.resolve()
    args.out.mkdir(parents=True, exist_ok=True)
    agents = [f"agent_{i}" for i in range(args.agents)]
    game = dict(num_agents=args.agents, reward="similarity")
    held_out = HeldOut(args.eval_seeds, agents, **game)

    def make_env(config: dict) -> PettingZooEnv:
        aec = imitation_game_v0.env(num_games=config["games_per_episode"], **config["game"])
        return PettingZooEnv(FlatSeats(aec))

    register_env("imitation_game_flat", make_env)
    if args.address is None:
        ray.init(num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=args.address, runtime_env={"py_modules": [imitation_env, baselines]})

    if args.policies == "shared":
        modules, mapping = ["shared"], (lambda agent, *_, **__: "shared")
    else:
        # a list, not a set: module order must not depend on PYTHONHASHSEED
        modules, mapping = list(agents), (lambda agent, *_, **__: agent)
    config = (
        PPOConfig()
        .environment(
            "imitation_game_flat",
            env_config={"games_per_episode": args.games_per_episode, "game": game},
        )
        .env_runners(num_env_runners=args.env_runners)
        .multi_agent(policies=modules, policy_mapping_fn=mapping)
        # gamma = 0: with the turn-based wrapper an action's reward (the similarity of the
        # imitation it led to) arrives with the agent's next observation; nothing lasts longer.
        .training(
            gamma=0.0,
            lr=1e-3,
            train_batch_size=args.batch,
            minibatch_size=min(250, args.batch),
            num_epochs=10,
        )
        .debugging(seed=args.seed)
    )
    algorithm = config.build_algo()

    def module_of(agent: str) -> str:
        return "shared" if args.policies == "shared" else agent

    curve: list[dict] = []
    train_seconds = 0.0
    steps = 0
    for iteration in range(1, args.iterations + 1):
        start = time.perf_counter()
        result = algorithm.train()
        train_seconds += time.perf_counter() - start
        steps = int(result["env_runners"]["num_env_steps_sampled_lifetime"])
        if iteration % args.eval_every == 0 or iteration == args.iterations:

            def current(agent: str) -> RLlibPolicy:
                return RLlibPolicy(algorithm.get_module(module_of(agent)))

            point = {
                "iteration": iteration,
                "env_steps": steps,
                **held_out.point(current, lambda: current("agent_1"), args.curve_games),
            }
            curve.append(point)
            print(
                f"iteration {iteration:3d} ({steps} env steps): {describe_point(point)}",
                flush=True,
            )
    checkpoint = algorithm.save(str(args.out / "checkpoint")).checkpoint.path
    algorithm.stop()
    ray.shutdown()

    def restored(agent: str) -> RLlibPolicy:
        return RLlibPolicy.from_checkpoint(checkpoint, module_id=module_of(agent))

    start = time.perf_counter()
    final_self_play = held_out.self_play_table("learned (RLlib PPO)", restored, args.eval_games)
    final_imitator = held_out.imitator_table(
        "learned (RLlib PPO)", lambda: restored("agent_1"), args.eval_games
    )
    eval_seconds = time.perf_counter() - start
    results = {
        "command": vars(args) | {"out": str(args.out)},
        "checkpoint": str(checkpoint),
        "train_seconds": train_seconds,
        "env_steps": steps,
        "final_eval_seconds": eval_seconds,
        "final_self_play": final_self_play,
        "final_as_imitator": final_imitator,
        "curve": curve,
        "curve_baselines": held_out.baselines(args.curve_games),
    }
    write_results(args.out / "results.json", results)
    print(f"trained {steps} env steps in {train_seconds:.0f} s (without the evaluations)")
    print_tables(
        {
            f"self-play, {args.agents} agents, random pairing": final_self_play,
            "as the imitator against the paper's initiator": final_imitator,
        },
        args.eval_seeds,
        args.eval_games,
    )
    plot(results, args.out / "learning_curve.png")


def plot(results: dict, path: Path) -> None:
    """Draw the held-out mean distances against environment steps, with the baselines."""
    plot_curve(
        path,
        [point["env_steps"] for point in results["curve"]],
        seat_panels(results, "RLlib PPO"),
        label="RLlib PPO",
        xlabel="environment steps (turns)",
        title="Multi-agent PPO with RLlib (new API stack)",
        sharey=True,
    )


if __name__ == "__main__":
    main()
