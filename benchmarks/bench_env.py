"""The environment alone: AEC steps per second with random actions, against PettingZoo's rps_v2.

Every environment is stepped by the same loop (``env.last()``, a random action, ``env.step``) in the
same process. The random actions are drawn from each action space before the clock starts (a pool
of 1024 per agent), so that the rate is the environment's, not that of gymnasium's samplers
(sampling a 7-D Box costs more than a whole rps_v2 step). Run by hand::

    python benchmarks/bench_env.py            # every table
    python benchmarks/bench_env.py --quick    # a few seconds

Measured, in rounds: each round steps every environment for the same number of steps, in an order
that rotates from round to round, and times each run with two clocks: wall time
(``time.perf_counter``) and the thread's CPU time (``time.thread_time``: the time this process
actually ran, which other processes on a shared machine do not inflate). The ratio to rps_v2 is
taken within each round (the two runs a few milliseconds apart) and the median over the rounds is
reported; the rates are the medians of the rounds' rates.

Rows: ``imitation_game_v0.env()`` (2 agents with feedback, the paper's section-3 game, and 5 agents
without feedback), the same 2-agent game as ``raw_env()`` (no PettingZoo order-enforcing wrapper),
``rps_v2.env()`` and ``rps_v2.raw_env()``. The two raw rows give each ``env()``'s wrapper share:
the fraction of its step time spent in the wrappers (ours: ``OrderEnforcingWrapper``; rps_v2's:
``OrderEnforcingWrapper`` around ``AssertOutOfBoundsWrapper``).

A second table steps the parallel API in the configuration multi-agent learners use
(``parallel_env(obs_type="flat", action_type="normalized")``, 2 agents with feedback and 5 without;
``FlatSeatsParallel`` over the ``Dict`` game, as the training examples wrap it) against
``rps_v2.parallel_env()``, in the same interleaved rounds: one parallel step is every agent's action
in, every agent's encoded observation out.

A third table prices the discrimination reward: the same parallel configuration with
``reward="discrimination"`` against ``reward="verdict"`` (the default), 2 agents with feedback and
5 without, trajectories of ``num_samples`` T = 10 and 50 points, every pair interleaved in the same
rounds; the ratio is the discrimination env's step rate over the verdict env's, taken within each
round (median and minimum over the rounds).

A last table times making an environment and its first reset (``env()`` then ``reset(seed=0)``)
against rps_v2's, interleaved the same way: what a vectorised trainer or a sweep pays per copy.

rps_v2 needs pygame at import (in the ``bench`` extra: ``pip install -e .[bench]``).
Targets: ours through ``env()`` >= 0.8 x ``rps_v2.env()`` with 2 agents and with 5, and ours
through ``raw_env()`` (2 agents) >= 1.0 x ``rps_v2.env()``; ``reward="discrimination"`` >= 0.7 x
``reward="verdict"`` in every row of the third table.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from _machine import print_end, print_machine  # benchmarks/_machine.py, beside this script

from imitation_env import imitation_game_v0

POOL = 1024
OURS = "imitation_game_v0.env() (2 agents, feedback)"
OURS_RAW = "imitation_game_v0.raw_env() (2 agents, feedback)"
OURS_5 = "imitation_game_v0.env() (5 agents, no feedback)"
OURS_5_RAW = "imitation_game_v0.raw_env() (5 agents, no feedback)"
RPS = "rps_v2.env()"
RPS_RAW = "rps_v2.raw_env()"


def action_pool(env) -> dict:
    """Return ``POOL`` random actions per agent (AEC or parallel), drawn from the action spaces."""
    pool = {}
    for i, agent in enumerate(env.possible_agents):
        space = env.action_space(agent)
        space.seed(i)
        pool[agent] = [space.sample() for _ in range(POOL)]
    return pool


def rotated(names: list[str], r: int) -> list[str]:
    """Return ``names`` in round ``r``'s order: rotated by ``r``, so each leads in turn."""
    return names[r % len(names) :] + names[: r % len(names)]


def timed_steps(env, steps: int, pool: dict) -> tuple[float, float]:
    """Step ``env`` (just reset) ``steps`` times with actions from ``pool``; (wall s, CPU s)."""
    env.reset(seed=0)
    done = 0
    wall0, cpu0 = time.perf_counter(), time.thread_time()
    for agent in env.agent_iter(steps):
        _, _, termination, truncation, _ = env.last()
        env.step(None if termination or truncation else pool[agent][done % POOL])
        done += 1
    cpu, wall = time.thread_time() - cpu0, time.perf_counter() - wall0
    if done != steps:
        raise RuntimeError(f"{env} stopped after {done} of {steps} steps")
    return wall, cpu


def timed_parallel_steps(env, steps: int, pool: dict) -> float:
    """Step parallel ``env`` ``steps`` times (reset when the episode ends); CPU s."""
    env.reset(seed=0)
    cpu0 = time.thread_time()
    for done in range(steps):
        env.step({agent: pool[agent][done % POOL] for agent in env.agents})
        if not env.agents:
            env.reset(seed=done)
    return time.thread_time() - cpu0


def timed_construction(make, count: int) -> float:
    """Make ``count`` environments with ``make()`` and reset each once; CPU s per environment."""
    cpu0 = time.thread_time()
    for _ in range(count):
        make().reset(seed=0)
    return (time.thread_time() - cpu0) / count


def machine() -> None:
    import gymnasium
    import pettingzoo

    print_machine(np, pettingzoo, gymnasium)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps and rounds")
    args = parser.parse_args()
    steps, rounds = (2_000, 5) if args.quick else (4_000, 25)
    try:
        from pettingzoo.classic import rps_v2
    except ImportError as error:
        raise SystemExit(f"rps_v2 is not importable ({error}); pip install -e '.[bench]'") from None

    envs = {
        OURS: imitation_game_v0.env(num_games=10**6),
        OURS_RAW: imitation_game_v0.raw_env(num_games=10**6),
        OURS_5: imitation_game_v0.env(num_agents=5, feedback=False, num_games=10**6),
        OURS_5_RAW: imitation_game_v0.raw_env(num_agents=5, feedback=False, num_games=10**6),
        RPS: rps_v2.env(max_cycles=10**9),
        RPS_RAW: rps_v2.raw_env(max_cycles=10**9),
    }
    pools = {}
    for name, env in envs.items():
        env.reset(seed=0)
        pools[name] = action_pool(env)
        timed_steps(env, 500, pools[name])  # warm-up: numba kernels (from the cache), caches

    machine()
    names = list(envs)
    wall: dict[str, list[float]] = {name: [] for name in names}
    cpu: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        order = rotated(names, r)
        for name in order:
            w, c = timed_steps(envs[name], steps, pools[name])
            wall[name].append(steps / w)
            cpu[name].append(steps / c)

    def ratio(rates: dict[str, list[float]], name: str, base: str = RPS) -> float:
        return statistics.median(a / b for a, b in zip(rates[name], rates[base], strict=True))

    print(f"## AEC steps per second, random actions ({rounds} rounds of {steps:,} steps)\n")
    print(
        "| environment | steps/s, CPU time | steps/s, wall | us/step, CPU | "
        "ratio to rps_v2.env(), CPU | ratio, wall |"
    )
    print("|---|---|---|---|---|---|")
    for name in names:
        c, w = statistics.median(cpu[name]), statistics.median(wall[name])
        print(
            f"| {name} | {c:,.0f} | {w:,.0f} | {1e6 / c:.1f} | {ratio(cpu, name):.2f} "
            f"| {ratio(wall, name):.2f} |"
        )

    print("\n## wrapper share of env()'s step time (CPU time, medians over the rounds)\n")
    for wrapped, raw, label in (
        (OURS, OURS_RAW, "ours: OrderEnforcingWrapper"),
        (OURS_5, OURS_5_RAW, "ours, 5 agents: OrderEnforcingWrapper"),
        (RPS, RPS_RAW, "rps_v2: OrderEnforcingWrapper(AssertOutOfBoundsWrapper)"),
    ):
        t_wrapped = statistics.median(1e6 / x for x in cpu[wrapped])
        t_raw = statistics.median(1e6 / x for x in cpu[raw])
        print(
            f"- {label}: {t_wrapped - t_raw:.1f} us of {t_wrapped:.1f} us per step "
            f"({(t_wrapped - t_raw) / t_wrapped:.0%})"
        )

    print("\n## targets: ratios to rps_v2.env() (medians over the rounds)\n")
    print("| environment | target | CPU time (min-max over rounds) | wall clock | verdict (CPU) |")
    print("|---|---|---|---|---|")
    for name, target in ((OURS, 0.8), (OURS_5, 0.8), (OURS_RAW, 1.0)):
        spread = sorted(a / b for a, b in zip(cpu[name], cpu[RPS], strict=True))
        value = ratio(cpu, name)
        verdict = "met" if value >= target else f"MISSED by {target / value:.2f}x"
        print(
            f"| {name} | >= {target} | {value:.2f} ({spread[0]:.2f}-{spread[-1]:.2f}) "
            f"| {ratio(wall, name):.2f} | {verdict} |"
        )

    from imitation_env.flat import FlatSeatsParallel

    marl = "obs_type='flat', action_type='normalized'"
    parallel = {
        f"parallel_env({marl}) (2 agents, feedback)": imitation_game_v0.parallel_env(
            obs_type="flat", action_type="normalized", num_games=10**6
        ),
        f"parallel_env({marl}) (5 agents, no feedback)": imitation_game_v0.parallel_env(
            obs_type="flat", action_type="normalized", num_agents=5, feedback=False,
            num_games=10**6,
        ),
        "FlatSeatsParallel(parallel_env()) (2 agents, feedback)": FlatSeatsParallel(
            imitation_game_v0.parallel_env(num_games=10**6)
        ),
        "rps_v2.parallel_env()": rps_v2.parallel_env(max_cycles=10**9),
    }  # fmt: skip
    parallel_pools = {}
    for name, env in parallel.items():
        env.reset(seed=0)
        parallel_pools[name] = action_pool(env)
        timed_parallel_steps(env, 500, parallel_pools[name])  # warm-up
    pcpu: dict[str, list[float]] = {name: [] for name in parallel}
    for r in range(rounds):
        order = rotated(list(parallel), r)
        for name in order:
            pcpu[name].append(
                steps / timed_parallel_steps(parallel[name], steps, parallel_pools[name])
            )
    print(f"\n## parallel steps per second, flat encodings ({rounds} rounds of {steps:,} steps)\n")
    print(
        "| environment | steps/s, CPU time | us/step, CPU | ratio to rps_v2.parallel_env() (min-max) |"
    )
    print("|---|---|---|---|")
    for name, rates in pcpu.items():
        spread = sorted(a / b for a, b in zip(rates, pcpu["rps_v2.parallel_env()"], strict=True))
        c = statistics.median(rates)
        print(
            f"| {name} | {c:,.0f} | {1e6 / c:.1f} | {statistics.median(spread):.2f} "
            f"({spread[0]:.2f}-{spread[-1]:.2f}) |"
        )

    rewards = {}
    for num_agents in (2, 5):
        for num_samples in (10, 50):
            for reward in ("verdict", "discrimination"):
                rewards[num_agents, num_samples, reward] = imitation_game_v0.parallel_env(
                    obs_type="flat", action_type="normalized", reward=reward,
                    num_agents=num_agents, feedback=num_agents == 2, num_samples=num_samples,
                    num_games=10**6,
                )  # fmt: skip
    reward_pools = {}
    for key, env in rewards.items():
        env.reset(seed=0)
        reward_pools[key] = action_pool(env)
        timed_parallel_steps(env, 500, reward_pools[key])  # warm-up: kernels, threshold cache
    reward_steps = steps // 2
    rcpu: dict[tuple, list[float]] = {key: [] for key in rewards}
    for r in range(rounds):
        for key in rotated(list(rewards), r):
            rcpu[key].append(
                reward_steps / timed_parallel_steps(rewards[key], reward_steps, reward_pools[key])
            )
    print(
        f"\n## reward='discrimination' against reward='verdict', parallel_env({marl}) "
        f"({rounds} rounds of {reward_steps:,} steps)\n"
    )
    print(
        "| agents | T | verdict us/step, CPU | discrimination us/step, CPU "
        "| ratio discrimination/verdict, median (min) | target >= 0.7 |"
    )
    print("|---|---|---|---|---|---|")
    for num_agents in (2, 5):
        for num_samples in (10, 50):
            verdict_rates = rcpu[num_agents, num_samples, "verdict"]
            discrimination_rates = rcpu[num_agents, num_samples, "discrimination"]
            ratios = [a / b for a, b in zip(discrimination_rates, verdict_rates, strict=True)]
            value = statistics.median(ratios)
            verdict = "met" if value >= 0.7 else f"MISSED by {0.7 / value:.2f}x"
            print(
                f"| {num_agents}{' (feedback)' if num_agents == 2 else ''} | {num_samples} "
                f"| {1e6 / statistics.median(verdict_rates):.1f} "
                f"| {1e6 / statistics.median(discrimination_rates):.1f} "
                f"| {value:.2f} ({min(ratios):.2f}) | {verdict} |"
            )

    makers = {
        "imitation_game_v0.env() (2 agents, feedback)": imitation_game_v0.env,
        "imitation_game_v0.env(num_agents=5, feedback=False)": lambda: imitation_game_v0.env(
            num_agents=5, feedback=False
        ),
        RPS: rps_v2.env,
    }
    count = 20 if args.quick else 50
    made: dict[str, list[float]] = {name: [] for name in makers}
    for make in makers.values():
        timed_construction(make, 2)  # warm-up
    for r in range(rounds):
        order = rotated(list(makers), r)
        for name in order:
            made[name].append(timed_construction(makers[name], count))
    print(f"\n## making an environment and its first reset ({rounds} rounds of {count})\n")
    print("| environment | ms, CPU (median) | ratio to rps_v2.env(), CPU |")
    print("|---|---|---|")
    for name, times in made.items():
        ratios = statistics.median(a / b for a, b in zip(times, made[RPS], strict=True))
        print(f"| {name} | {1e3 * statistics.median(times):.2f} | {ratios:.2f} |")
    print_end()


if __name__ == "__main__":
    main()
