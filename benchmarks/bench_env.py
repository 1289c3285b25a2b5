"""The environment alone: AEC steps per second with random actions, against PettingZoo's rps_v2.

Both environments are stepped by the same loop (``env.last()``, a random action, ``env.step``) in
the same process, alternately, and the ratio of their median rates is printed. The random actions
are drawn from each action space before the clock starts (a pool of 1024 per agent), so that the
rate is the environment's, not that of gymnasium's samplers (sampling a 7-D Box costs more than a
whole rps_v2 step). Run by hand:

    python benchmarks/bench_env.py            # about 20 s
    python benchmarks/bench_env.py --quick    # a few seconds

rps_v2 needs pygame at import (``pip install pygame``). Target (issue 4): ours >= 0.5 x rps_v2.
"""

from __future__ import annotations

import argparse
import statistics
import time

from imitation_env import imitation_game_v0

POOL = 1024


def steps_per_second(env, steps: int) -> float:
    """Return AEC steps per second over ``steps`` steps of random actions (after a reset)."""
    env.reset(seed=0)
    pool = {}
    for i, agent in enumerate(env.possible_agents):
        space = env.action_space(agent)
        space.seed(i)
        pool[agent] = [space.sample() for _ in range(POOL)]
    start = time.perf_counter()
    done = 0
    for agent in env.agent_iter(steps):
        _, _, termination, truncation, _ = env.last()
        env.step(None if termination or truncation else pool[agent][done % POOL])
        done += 1
    return done / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    args = parser.parse_args()
    steps, repeats = (4_000, 3) if args.quick else (20_000, 5)
    try:
        from pettingzoo.classic import rps_v2
    except ImportError as error:
        raise SystemExit(f"rps_v2 is not importable ({error}); pip install pygame") from None

    envs = {
        "imitation_game_v0 (2 agents, feedback)": imitation_game_v0.env(num_games=10**6),
        "imitation_game_v0 (5 agents, no feedback)": imitation_game_v0.env(
            num_agents=5, feedback=False, num_games=10**6
        ),
        "rps_v2": rps_v2.env(max_cycles=10**9),
    }
    for env in envs.values():
        steps_per_second(env, 500)  # warm-up: numba kernels, caches
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(repeats):
        for name, env in envs.items():
            rates[name].append(steps_per_second(env, steps))
    baseline = statistics.median(rates["rps_v2"])
    print(f"{'environment':45s} {'steps/s (median)':>17s} {'ratio to rps_v2':>16s}")
    for name, values in rates.items():
        rate = statistics.median(values)
        print(f"{name:45s} {rate:17,.0f} {rate / baseline:16.2f}")
    ours = statistics.median(rates["imitation_game_v0 (2 agents, feedback)"]) / baseline
    verdict = "met" if ours >= 0.5 else f"missed: {ours:.2f} x, {0.5 / ours:.2f} x short"
    print(f"target ours >= 0.5 x rps_v2 (2 agents): {verdict}")


if __name__ == "__main__":
    main()
