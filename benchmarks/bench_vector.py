"""The vector env: copy-steps per second at N copies, against parallel_env stepped in a Python loop.

A *copy-step* is one step of one copy of the game (one phase of one game): ``vector_env(num_envs=N)``
does N of them per ``step``, ``parallel_env`` one. Contenders, for 2 agents with feedback and 5
without, T = 10 and T = 50, reward ``"verdict"`` (the default) and ``"discrimination"``,
``num_games=10000`` (the paper's episode: resets are rare; ``--resets`` times the trainers'
50-game episodes):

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

``--threads`` times instead ``vector_env(num_envs=N, num_threads=k)`` for N = 64, 256 and 1024
and k = 1 and the machine's core count, 2 agents, T = 10 and 50, both rewards, against the verdict
reward's loop and VMAS (N = 1024) with torch on as many threads, in the same rotated rounds.
These tables are timed by the wall clock (``time.perf_counter``), for every contender: a thread's
CPU time does not see the other threads' work, and the process's sums it, so neither measures how
much sooner a step ends. They also give each contender's process CPU time per copy-step (what
the threads cost). On a shared machine the wall clock also counts other processes' load: read the
ratios, taken within each round. torch's OpenMP threads wait passively (``OMP_WAIT_POLICY=PASSIVE``,
unless set otherwise), so that they do not spin on the core the next contender runs on; each
vector env is compared with its one-thread self at the same N, and at N = 1024 with VMAS at
whichever of its thread counts was faster in the round.

``--resets`` times instead what a training's episodes cost: 2 agents, T = 10, both rewards, with
``num_games=50`` (``MarlConfig``'s and the BenchMARL task's episode: every copy resets every 200
steps, all at the same step, and a reset is Python's work, copy by copy) against
``num_games=10000``, ``vector_env(num_envs=1024)`` in rounds of one whole 50-game episode, and
``parallel_env`` with ``num_games=50`` in a Python loop, by thread CPU time.
Run by hand::

    python benchmarks/bench_vector.py            # every table
    python benchmarks/bench_vector.py --quick    # a few rounds
    python benchmarks/bench_vector.py --memory   # the memory check alone
    python benchmarks/bench_vector.py --threads  # the threads' tables alone
    python benchmarks/bench_vector.py --resets   # the resets' table alone
    python benchmarks/bench_vector.py --json benchmarks/results/vector-DATE-COMMIT-MACHINE.json

``--json PATH`` also writes the tables (and the memory check) to ``PATH`` (a new file: an
existing one is refused before anything runs), the form of ``benchmarks/results/vector-*.json``:
the command, the commit (``git describe --always --dirty``), the date and hours (UTC), the
machine (versions, load and yardstick at the start and the end) and every table's numbers.

Target: the vector env at N = 1024, 2 agents, T = 10 >= 10 x parallel_env's copy-steps per second.
"""

from __future__ import annotations

import argparse
import datetime
import itertools
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _machine import (  # benchmarks/_machine.py, beside this script
    cpu_model,
    print_end,
    print_machine,
    yardstick,
)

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

Runner = Callable[[int], float]  # runs that many steps, returns CPU seconds (or the clock's)
Clock = Callable[[], float]


def rotated(names: list[str], r: int) -> list[str]:
    """Return ``names`` in round ``r``'s order: rotated by ``r``, so each leads in turn."""
    return names[r % len(names) :] + names[: r % len(names)]


def parallel_runner(settings: dict, clock: Clock = time.thread_time) -> Runner:
    env = imitation_game_v0.parallel_env(obs_type="flat", action_type="normalized", **settings)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = [
        {a: rng.uniform(-1, 1, 7).astype(np.float32) for a in env.possible_agents}
        for _ in range(POOL)
    ]

    actions = itertools.cycle(pool)

    def run(steps: int) -> float:
        start = clock()
        for _ in range(steps):
            env.step(next(actions))
            if not env.agents:
                env.reset()
        return clock() - start

    return run


def vector_runner(
    settings: dict, num_envs: int, num_threads: int = 1, clock: Clock = time.thread_time
) -> Runner:
    venv = imitation_game_v0.vector_env(num_envs=num_envs, num_threads=num_threads, **settings)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    shape = (num_envs, venv.num_agents, 7)
    pool = [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(POOL)]

    actions = itertools.cycle(pool)

    def run(steps: int) -> float:
        start = clock()
        for _ in range(steps):
            venv.step(next(actions))
        return clock() - start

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


def vmas_runner(
    num_agents: int, num_envs: int, num_threads: int = 1, clock: Clock = time.thread_time
) -> Runner | None:
    try:
        import torch
        import vmas
    except ImportError:
        return None
    torch.set_num_threads(num_threads)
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
        torch.set_num_threads(num_threads)  # process-wide: each run sets its own
        start = clock()
        with torch.no_grad():
            for _ in range(steps):
                env.step(next(actions))
        return clock() - start

    return run


def rss_mib() -> float:
    """The process's resident memory now, MiB (Linux's /proc/self/statm; else the peak so far)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux
    return pages * resource.getpagesize() / 2**20


def machine() -> list:
    """Print the machine section; return the modules whose versions it gave."""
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
    return modules


MEASURE = (
    "copy-steps per second, thread CPU time, {} interleaved rounds in a rotated order; median, "
    "best, and the ratio to parallel_env in a Python loop of the same settings within each round "
    "(median, min-max); the discrimination tables also give each contender's ratio to "
    "parallel_env with the verdict reward, timed in the same rounds"
)


THREADS_MEASURE = (
    "copy-steps per second by the wall clock, {} interleaved rounds in a rotated order; median, "
    "the process CPU per copy-step (us), and the ratio to parallel_env with the verdict reward in "
    "a Python loop within each round (median, min-max); then the ratios between contenders "
    "within the rounds"
)
RESETS_MEASURE = (
    "copy-steps per second, thread CPU time, {} interleaved rounds in a rotated order (the vector "
    "env one whole 50-game episode a round); median, and the ratio to parallel_env with "
    "num_games=50 in a Python loop within each round (median, min-max); then num_games=50 over "
    "num_games=10000 within the rounds"
)


def _commit() -> str:
    """The checkout's ``git describe --always --dirty``, or "unknown" outside a git checkout."""
    try:
        described = subprocess.run(
            ["git", "describe", "--always", "--dirty"], capture_output=True, text=True,
            cwd=Path(__file__).resolve().parent, timeout=30, check=True,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return described.stdout.strip() or "unknown"


def _now() -> datetime.datetime:
    return datetime.datetime.now(datetime.timezone.utc)


def _ratio_cells(ratios: list[float], digits: int = 1) -> tuple[float, str]:
    """The median of sorted ``ratios`` and their range, as the tables print them."""
    return (
        round(statistics.median(ratios), digits),
        f"{ratios[0]:.{digits}f}-{ratios[-1]:.{digits}f}",
    )


def interleaved_rates(
    runners: dict[str, tuple[Runner, int]], steps: dict[str, int], rounds: int
) -> dict[str, list[float]]:
    """Return each contender's copy-steps per second, round by round: every round runs each
    ``(run, copies)`` of ``runners`` once for its ``steps``, in an order rotated from round to
    round."""
    rates: dict[str, list[float]] = {name: [] for name in runners}
    for r in range(rounds):
        for name in rotated(list(runners), r):
            run, copies = runners[name]
            rates[name].append(steps[name] * copies / run(steps[name]))
    return rates


def within_rounds(values: list[float], baseline: list[float]) -> list[float]:
    """Return the ratios of ``values`` to ``baseline`` taken round by round, sorted."""
    return sorted(a / b for a, b in zip(values, baseline, strict=True))


def spread(values: list[float], baseline: list[float]) -> tuple[str, dict[str, Any]]:
    """Return the ratio of ``values`` to ``baseline`` within the rounds (the median and the
    range) as the tables' summary lines print it, and as ``--json`` records it."""
    median, span = _ratio_cells(within_rounds(values, baseline), 2)
    return f"{median:.2f}x (median over the rounds; {span})", {"median": median, "min_max": span}


def print_rates(
    rates: dict[str, list[float]], baseline: str, extra: dict[str, dict[str, float]]
) -> dict[str, dict[str, Any]]:
    """Print a table of ``rates``: each contender's median copy-steps per second, us per
    copy-step, the ``extra`` columns (name -> contender -> value) and its ratio to ``baseline``
    within the rounds (median, min-max); return those numbers, contender by contender (what
    ``--json`` records)."""
    table: dict[str, dict[str, Any]] = {}
    names = "".join(f" {column} |" for column in extra)
    head = "| contender | copy-steps/s (median) | us per copy-step |"
    print(f"{head}{names} ratio to {baseline} (median) | min-max |")
    print("|---|---|---|" + "---|" * len(extra) + "---|---|")
    for name, values in rates.items():
        median = statistics.median(values)
        ratios = within_rounds(values, rates[baseline])
        cells = "".join(f" {column[name]:.2f} |" for column in extra.values())
        ratio, span = _ratio_cells(ratios)
        print(f"| {name} | {median:,.0f} | {1e6 / median:.2f} |{cells} {ratio:.1f} | {span} |")
        table[name] = {"median": round(median)}
        table[name].update({label: round(column[name], 2) for label, column in extra.items()})
        table[name]["ratio_median"], table[name]["ratio_min_max"] = ratio, span
    return table


def print_spread(label: str, values: list[float], baseline: list[float], table: dict) -> None:
    """Print ``- label: `` and the :func:`spread` of ``values`` over ``baseline``; record it in
    ``table["ratios"][label]`` (median, min-max)."""
    text, cells = spread(values, baseline)
    table.setdefault("ratios", {})[label] = cells
    print(f"- {label}: {text}")


def with_cpu(runner: Runner, copies: int, out: list[float]) -> Runner:
    """``runner``, appending to ``out`` the process CPU time of each run per copy-step (us)."""

    def run(steps: int) -> float:
        cpu = time.process_time()
        seconds = runner(steps)
        out.append((time.process_time() - cpu) / (steps * copies) * 1e6)
        return seconds

    return run


THREAD_SIZES = (64, 256, 1024)
"""The N of the ``--threads`` tables' vector envs (VMAS at the largest)."""


def threads_tables(rounds: int, budget: int, tables: dict[str, Any]) -> None:
    """The ``--threads`` tables (the module docstring), at each N of :data:`THREAD_SIZES`;
    their numbers into ``tables``, by title."""
    n = THREAD_SIZES[-1]
    counts = sorted({1, os.cpu_count() or 1})
    wall = time.perf_counter
    for title in [t for t in SETTINGS if t.startswith("2 agents")]:
        settings = SETTINGS[title]
        verdict = {k: v for k, v in settings.items() if k != "reward"}
        runners: dict[str, tuple[Runner, int]] = {VERDICT_LOOP: (parallel_runner(verdict, wall), 1)}
        for size in THREAD_SIZES:
            for k in counts:
                runners[f"vector_env, N={size}, num_threads={k}"] = (
                    vector_runner(settings, size, k, wall),
                    size,
                )
        for k in counts:
            runner = vmas_runner(settings["num_agents"], n, k, wall)
            if runner is not None:
                runners[f"VMAS simple_spread (CPU), N={n}, torch threads={k}"] = (runner, n)
        # The batched contenders step 40 x 1024 copy-steps a round, at least 40 steps (4 of the
        # main tables' rounds at N = 1024): a round of wall clock must outlast the threads'
        # wake-ups and the host's hiccups, at every N.
        steps = {
            name: whole_games(max(40, (budget if m == 1 else 40 * n) // m), settings)
            for name, (_, m) in runners.items()
        }
        for name, (run, _) in runners.items():
            run(max(2, steps[name] // 10, window_filling_steps(settings)))
        cpu: dict[str, list[float]] = {name: [] for name in runners}
        rates = interleaved_rates(
            {name: (with_cpu(run, m, cpu[name]), m) for name, (run, m) in runners.items()},
            steps,
            rounds,
        )
        print(f"\n## threads, {title}: copy-steps per second, wall clock ({rounds} rounds)\n")
        process = {name: statistics.median(values) for name, values in cpu.items()}
        table = {"contenders": print_rates(rates, VERDICT_LOOP, {"us_process_cpu": process})}
        tables[f"threads, {title}"] = table
        print()
        # VMAS at its faster thread count in each round: the anchor at its best on this machine
        vmas = [name for name in rates if name.startswith("VMAS")]
        best = [max(rates[name][r] for name in vmas) for r in range(rounds)] if vmas else []
        for size in THREAD_SIZES:
            for k in counts:
                ours = f"vector_env, N={size}, num_threads={k}"
                one = f"vector_env, N={size}, num_threads=1"
                others = {one: rates[one]}
                if best and size == n:
                    others["VMAS at its faster thread count"] = best
                for other, values in others.items():
                    if other != ours:
                        print_spread(f"{ours} / {other}", rates[ours], values, table)


def resets_tables(rounds: int, budget: int, tables: dict[str, Any]) -> None:
    """The ``--resets`` tables (the module docstring), at N = 1024; their numbers into
    ``tables``, by title."""
    n = 1024
    episode = 50 * 4  # steps of a 50-game episode with feedback
    for reward in ("verdict", "discrimination"):
        settings = {"num_agents": 2, "num_samples": 10, "reward": reward}
        short, long = {**settings, "num_games": 50}, {**settings, "num_games": 10_000}
        loop = "parallel_env, num_games=50, Python loop"
        runners: dict[str, tuple[Runner, int]] = {
            loop: (parallel_runner(short), 1),
            f"vector_env, N={n}, num_games=10000": (vector_runner(long, n), n),
            f"vector_env, N={n}, num_games=50": (vector_runner(short, n), n),
        }
        steps = {
            name: episode if m > 1 else whole_games(budget, short)
            for name, (_, m) in runners.items()
        }
        for name, (run, _) in runners.items():  # the windows full, and a reset of every copy
            run(max(steps[name], window_filling_steps(settings)) + episode)
        rates = interleaved_rates(runners, steps, rounds)
        print(
            f"\n## resets, reward={reward!r}, T=10: copy-steps per second, CPU time ({rounds} rounds)\n"
        )
        table = tables[f"resets, reward={reward!r}, T=10"] = {
            "contenders": print_rates(rates, loop, {})
        }
        with_resets, without = (rates[f"vector_env, N={n}, num_games={g}"] for g in (50, 10000))
        print()
        print_spread(
            "num_games=50 / num_games=10000 (what the resets leave)", with_resets, without, table
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer copy-steps and rounds")
    only = parser.add_mutually_exclusive_group()
    only.add_argument("--memory", action="store_true", help="only the memory check")
    only.add_argument("--threads", action="store_true", help="only the threads' tables")
    only.add_argument("--resets", action="store_true", help="only the resets' tables")
    parser.add_argument(
        "--json", type=Path, metavar="PATH", help="also write the tables to PATH (a new file)"
    )
    args = parser.parse_args()
    if args.json is not None:
        if args.json.exists():
            parser.error(f"--json: {args.json} exists; name a new file")
        if not args.json.parent.is_dir():
            parser.error(f"--json: no directory {args.json.parent}")
    budget, rounds = (2_000, 3) if args.quick else (4_000, 7)
    if args.threads:
        # torch's OpenMP threads otherwise spin on a core for a while after each step, which the
        # next contender's wall clock would pay for; set before torch is first imported.
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

    started, start_load, start_yardstick = _now(), os.getloadavg()[0], yardstick()
    modules = machine()
    measure = THREADS_MEASURE if args.threads else RESETS_MEASURE if args.resets else MEASURE
    record: dict[str, Any] = {
        "benchmark": "benchmarks/bench_vector.py",
        "command": " ".join(["python", "benchmarks/bench_vector.py", *sys.argv[1:]]),
        "commit": _commit(),
        "date": started.strftime("%Y-%m-%d"),
        "measure": measure.format(rounds),
        "copy_steps_per_second": {},
    }
    tables = record["copy_steps_per_second"]
    if args.threads or args.resets:
        (threads_tables if args.threads else resets_tables)(rounds, budget, tables)
        print_end()
        _write(args.json, record, started, start_load, start_yardstick, modules)
        return
    record["memory_n1024"] = []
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
        rates = interleaved_rates(runners, steps, rounds)
        print(f"\n## {title}: copy-steps per second, CPU time ({rounds} rounds)\n")
        extra = " ratio to the verdict loop (median) | min-max |" if discrimination else ""
        print(
            "| contender | copy-steps/s (median) | best | us per copy-step | "
            "ratio to parallel_env (median) | min-max |" + extra
        )
        print("|---|---|---|---|---|---|" + ("---|---|" if discrimination else ""))
        table: dict[str, dict[str, Any]] = {}
        tables[title] = table
        for name, values in rates.items():
            median = statistics.median(values)
            row = f"| {name} | {median:,.0f} | {max(values):,.0f} | {1e6 / median:.2f} |"
            table[name] = {"median": round(median), "best": round(max(values))}
            for baseline in (BASELINE, VERDICT_LOOP) if discrimination else (BASELINE,):
                ratio, span = _ratio_cells(within_rounds(values, rates[baseline]))
                row += f" {ratio:.1f} | {span} |"
                key = "ratio" if baseline == BASELINE else "ratio_to_verdict_loop"
                table[name][f"{key}_median"], table[name][f"{key}_min_max"] = ratio, span
            print(row)
        anchor: dict[str, Any] = {}
        table["vector_env / VMAS, same N, within rounds"] = anchor
        for n in SIZES:  # the anchor, at the same N, in the same rounds
            ours, theirs = f"vector_env, N={n}", f"VMAS simple_spread (CPU), N={n}"
            if theirs in rates:
                text, cells = spread(rates[ours], rates[theirs])
                anchor[f"N={n}"] = cells
                print(f"\n{ours} / VMAS at N={n}: {text}", end="")
        if not anchor:
            del table["vector_env / VMAS, same N, within rounds"]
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
        line = (f"reward={reward!r}: resident {before:.0f} MiB after warm-up, {middle:.0f} MiB "
                f"after {long_steps // 2:,} more steps, {rss_mib():.0f} MiB after {long_steps:,} "
                f"({long_steps * 1024:,} copy-steps)")  # fmt: skip
        print(f"- {line}")
        record["memory_n1024"].append(line)
    print_end()
    _write(args.json, record, started, start_load, start_yardstick, modules)


def _write(
    path: Path | None,
    record: dict[str, Any],
    started: datetime.datetime,
    start_load: float,
    start_yardstick: float,
    modules: list,
) -> None:
    """Write ``record`` with its hours and machine to ``path`` (``--json``), if one was named."""
    if path is None:
        return
    record["time_utc"] = f"{started:%H:%M}-{_now():%H:%M}"
    record["machine"] = {
        "cpu": f"{cpu_model()}, {os.cpu_count()} logical CPUs",
        "yardstick_s": {"start": round(start_yardstick, 3), "end": round(yardstick(), 3)},
        "load_average": {"start": round(start_load, 2), "end": round(os.getloadavg()[0], 2)},
        "python": platform.python_version(),
        **{m.__name__: m.__version__ for m in modules},
    }
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(record, indent=2) + "\n")
    partial.replace(path)  # whole or not at all
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
