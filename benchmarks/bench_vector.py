"""The vector env: copy-steps per second at N copies, against parallel_env stepped in a Python loop.

A *copy-step* is one step of one copy of the game (one phase of one game): ``vector_env(num_envs=N)``
does N of them per ``step``, ``parallel_env`` one. Contenders, for 2 agents with feedback and 5
without, T = 10 and T = 50, reward ``"verdict"`` (the default) and ``"discrimination"``,
``num_games=10000`` (the paper's episode; resets are as rare as in training):

* ``parallel_env(obs_type="flat", action_type="normalized")`` stepped by a Python loop: the
  baseline, what a trainer without the vector env runs;
* ``vector_env(num_envs=N)`` with the same settings, N = 1, 64 and 1024;
* VMAS's ``simple_spread`` on CPU with as many agents, at the same N, when ``vmas`` is installed,
  in every table (another simulator entirely, vectorised in PyTorch: a yardstick of what
  vectorised multi-agent simulators do per copy-step, not a like-for-like game), and the vector
  env's ratio to it at each N, taken within each round. torch runs on one thread, as the vector
  env's loop does.

Actions are drawn before the clock starts (a pool of random actions per contender, cycled on from
run to run, so that no copy meets an action twice within a window). With the discrimination reward
every contender first plays until its initiators' windows of recent demonstrations are full
(:func:`window_filling_steps` steps of each copy), so that every one is timed at the window's
steady cost. Measured in rounds: each round runs every contender once, in an order that rotates
from round to round, each for about the same number of copy-steps in whole games
(:func:`whole_games`), timed by the thread's CPU time (``time.thread_time``: what this process
ran, which other processes on a shared machine do not inflate). Reported per contender: the median
and the best (the minimum time) over the rounds of the copy-steps per second, and the ratio to the
baseline of the same settings, taken within each round (median, and min-max over the rounds).
The discrimination tables also time ``parallel_env`` with the verdict reward, whose loop the targets
measure the discrimination reward against, and give each contender's ratio to it as well.
Then the resident memory before, during and after a long run at N = 1024 (no growth expected).
Run by hand::

    python benchmarks/bench_vector.py            # every table
    python benchmarks/bench_vector.py --quick    # a few rounds
    python benchmarks/bench_vector.py --memory   # the memory check alone

Target: the vector env at N = 1024, 2 agents, T = 10 >= 10 x parallel_env's copy-steps per second.
"""

from __future__ import annotations

import argparse
import itertools
import resource
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from _machine import print_end, print_machine  # benchmarks/_machine.py, beside this script

from imitation_env import imitation_game_v0

# Distinct steps of actions per contender, cycled on from where the last run stopped (one
# itertools.cycle per contender): a copy meets an action again only after POOL steps, far outside
# any discrimination window, whatever the contender's steps per round (restarting the pool at
# every round would replay the first 10 batches at N = 1024, filling its windows with repeats
# that the loop never sees; the discrimination verdict costs more on repeats,
# docs/PERFORMANCE.md).
POOL = 256
SIZES = (1, 64, 1024)
SETTINGS = {
    "2 agents, feedback, T=10": {"num_agents": 2, "num_samples": 10},
    "2 agents, feedback, T=50": {"num_agents": 2, "num_samples": 50},
    "5 agents, no feedback, T=10": {"num_agents": 5, "feedback": False, "num_samples": 10},
    "5 agents, no feedback, T=50": {"num_agents": 5, "feedback": False, "num_samples": 50},
}
SETTINGS.update(
    {
        f"{title}, discrimination": {**kw, "reward": "discrimination"}
        for title, kw in SETTINGS.items()
    }
)
BASELINE = "parallel_env, Python loop"
# The targets measure the discrimination reward against the verdict reward's loop: its tables
# time that loop too, in the same rounds.
VERDICT_LOOP = "parallel_env, reward='verdict', Python loop"

Runner = Callable[[int], float]  # runs that many steps, returns CPU seconds


def rotated(names: list[str], r: int) -> list[str]:
    """Return ``names`` in round ``r``'s order: rotated by ``r``, so each leads in turn."""
    return names[r % len(names) :] + names[: r % len(names)]


def parallel_runner(settings: dict) -> Runner:
    env = imitation_game_v0.parallel_env(obs_type="flat", action_type="normalized", **settings)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [
        {a: rng.uniform(-1, 1, 7).astype(np.float32) for a in env.possible_agents}
        for _ in range(POOL)
    ]

    actions = itertools.cycle(pool)

    def run(steps: int) -> float:
        cpu0 = time.thread_time()
        for _ in range(steps):
            env.step(next(actions))
            if not env.agents:
                env.reset()
        return time.thread_time() - cpu0

    return run


def vector_runner(settings: dict, num_envs: int) -> Runner:
    venv = imitation_game_v0.vector_env(num_envs=num_envs, **settings)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    shape = (num_envs, venv.num_agents, 7)
    pool = [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(POOL)]

    actions = itertools.cycle(pool)

    def run(steps: int) -> float:
        cpu0 = time.thread_time()
        for _ in range(steps):
            venv.step(next(actions))
        return time.thread_time() - cpu0

    return run


def whole_games(steps: int, settings: dict) -> int:
    """Return ``steps`` rounded up to whole games (4 steps with feedback, 3 without).

    Every copy of a vector env is at the same phase of its game (all start together, and a game
    always takes the same steps), and its phases cost very differently: the two that execute a
    motion are most of the time, the judging one most with the discrimination reward. A round
    of 10 steps at N = 1024 would alternate between holding three of the costly steps and two,
    and the median over the rounds would report one kind; a round of whole games times every
    phase equally often, as training does."""
    per_game = 4 if settings.get("feedback", True) else 3
    return -(-steps // per_game) * per_game


def window_filling_steps(settings: dict) -> int:
    """Return the steps of each copy after which every initiator's discrimination window is full,
    about (0 for the other rewards): each agent initiates one game in A, a window holds W
    demonstrations, a game is at most 4 steps; twice that, for the draw of who initiates."""
    if settings.get("reward") != "discrimination":
        return 0
    return 2 * settings["num_agents"] * imitation_game_v0.GameConfig.discrimination_window * 4


def vmas_runner(num_agents: int, num_envs: int) -> Runner | None:
    try:
        import torch
        import vmas
    except ImportError:
        return None
    torch.set_num_threads(1)
    env = vmas.make_env(
        "simple_spread",
        num_envs=num_envs,
        device="cpu",
        continuous_actions=True,
        n_agents=num_agents,
        seed=0,
    )
    env.reset()
    generator = torch.Generator().manual_seed(0)
    pool = [
        [torch.rand((num_envs, 2), generator=generator) * 2 - 1 for _ in range(num_agents)]
        for _ in range(POOL)
    ]

    actions = itertools.cycle(pool)

    def run(steps: int) -> float:
        cpu0 = time.thread_time()
        with torch.no_grad():
            for _ in range(steps):
                env.step(next(actions))
        return time.thread_time() - cpu0

    return run


def rss_mib() -> float:
    """The process's resident memory now, MiB (Linux's /proc/self/statm; else the peak so far)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    return pages * resource.getpagesize() / 2**20


def machine() -> None:
    import gymnasium
    import numba
    import pettingzoo

    modules = [np, numba, pettingzoo, gymnasium]
    try:
        import torch
        import vmas

        modules += [torch, vmas]
    except ImportError:
        pass
    print_machine(*modules)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer copy-steps and rounds")
    parser.add_argument("--memory", action="store_true", help="only the memory check")
    args = parser.parse_args()
    budget, rounds = (2_000, 3) if args.quick else (4_000, 7)

    machine()
    no_vmas = False
    for title, settings in {} if args.memory else SETTINGS.items():
        runners: dict[str, tuple[Runner, int]] = {BASELINE: (parallel_runner(settings), 1)}
        discrimination = settings.get("reward") == "discrimination"
        if discrimination:
            verdict = {k: v for k, v in settings.items() if k != "reward"}
            runners[VERDICT_LOOP] = (parallel_runner(verdict), 1)
        for n in SIZES:
            runners[f"vector_env, N={n}"] = (vector_runner(settings, n), n)
        for n in SIZES:
            runner = vmas_runner(settings["num_agents"], n)
            if runner is None:
                no_vmas = True
                break
            runners[f"VMAS simple_spread (CPU), N={n}"] = (runner, n)
        steps = {
            name: whole_games(max(10, budget // n), settings) for name, (_, n) in runners.items()
        }
        # Warm-up: numba kernels (from the cache), caches; with the discrimination reward every
        # contender plays until its windows are full, as in training (the verdict's cost grows
        # with the window: measured on fresh windows, the vector env at N = 1024 would be timed
        # over its first few games only).
        for name, (run, _) in runners.items():
            run(max(2, steps[name] // 10, window_filling_steps(settings)))
        rates: dict[str, list[float]] = {name: [] for name in runners}
        for r in range(rounds):
            for name in rotated(list(runners), r):
                run, n = runners[name]
                rates[name].append(steps[name] * n / run(steps[name]))
        print(f"\n## {title}: copy-steps per second, CPU time ({rounds} rounds)\n")
        extra = " ratio to the verdict loop (median) | min-max |" if discrimination else ""
        print(
            "| contender | copy-steps/s (median) | best | us per copy-step | "
            "ratio to parallel_env (median) | min-max |" + extra
        )
        print("|---|---|---|---|---|---|" + ("---|---|" if discrimination else ""))
        for name, values in rates.items():
            median = statistics.median(values)
            row = f"| {name} | {median:,.0f} | {max(values):,.0f} | {1e6 / median:.2f} |"
            for baseline in (BASELINE, VERDICT_LOOP) if discrimination else (BASELINE,):
                ratios = sorted(a / b for a, b in zip(values, rates[baseline], strict=True))
                row += f" {statistics.median(ratios):.1f} | {ratios[0]:.1f}-{ratios[-1]:.1f} |"
            print(row)
        for n in SIZES:  # the anchor, at the same N, in the same rounds
            ours, theirs = f"vector_env, N={n}", f"VMAS simple_spread (CPU), N={n}"
            if theirs in rates:
                ratios = sorted(a / b for a, b in zip(rates[ours], rates[theirs], strict=True))
                print(
                    f"\n{ours} / VMAS at N={n}: {statistics.median(ratios):.2f}x (median over "
                    f"the rounds; {ratios[0]:.2f}-{ratios[-1]:.2f})",
                    end="",
                )
        print()
    if no_vmas:
        print("\n(vmas is not installed: no VMAS rows)")

    print("\n## memory: vector_env, N=1024, T=10, num_games=20 (many resets)\n")
    long_steps = 1_000 if args.quick else 10_000  # 10,240,000 copy-steps: over 10^7
    for reward in ("verdict", "discrimination"):
        run = vector_runner({"num_samples": 10, "num_games": 20, "reward": reward}, 1024)
        run(200)
        before = rss_mib()
        run(long_steps // 2)
        middle = rss_mib()
        run(long_steps // 2)
        print(f"- reward={reward!r}: resident {before:.0f} MiB after warm-up, {middle:.0f} MiB "
              f"after {long_steps // 2:,} more steps, {rss_mib():.0f} MiB after {long_steps:,} "
              f"({long_steps * 1024:,} copy-steps)")  # fmt: skip
    print_end()


if __name__ == "__main__":
    main()
