"""End to end: games per second of the paper's game with its learners, run times, reproduction time.

Run by hand, not in CI (it wants a quiet machine)::

    python benchmarks/bench_end_to_end.py                  # about 3 minutes
    python benchmarks/bench_end_to_end.py --quick          # about 1 minute
    python benchmarks/bench_end_to_end.py --reproduce quick   # also time `imitation-game reproduce`

Sections:

1. **Games per second at about 350 categories.** The 2-agent game with feedback (``fig2``: the
   paper's section-3 imitator learners, the one ``GameParameters``) played for 10000 games through
   ``baselines.agents.rollout.play``, the loop ``baselines.reproduction.experiments.run_once``
   uses, without the
   category-variance rows that ``run_once`` adds every 100 games (section 2 includes them). Every
   game is timed; the table gives the rate per window of 1000 games with the repertoire size (mean
   over the two agents) at the window's end, which reaches about 350 at the end as in the paper
   (345.46). The repertoires are filled honestly, by playing. The time spent in the policies'
   ``act`` is measured separately from the rest (the environment's steps and the AEC loop).
2. **Per-experiment run times**: ``run_once(name, seed=run_seed(0, name, 0))`` of 10000 games for
   each played experiment, category variance every 100 games included (what ``imitation-game
   reproduce`` runs), median of the repeats, wall clock and CPU time (``time.process_time``: what
   the process used, which other processes on a shared machine do not inflate).
3. **Full reproduction.** An *estimate*, not a measurement: the sum over the experiments of (runs x
   median CPU seconds per run), divided by the number of cores (the runner spreads the runs over
   all cores; this assumes perfect packing and an otherwise idle machine). ``--reproduce quick``
   or ``--reproduce full`` also times the real command (``imitation-game reproduce [--quick]`` into
   a temporary directory, no figures); the full one takes minutes.

Every run is single-threaded (numba limited to one thread, as ``run_once`` does), so the numbers
are per core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from _machine import print_machine  # benchmarks/_machine.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import imitation_env  # noqa: E402
from baselines.agents.parameters import GameParameters  # noqa: E402
from baselines.agents.rollout import play  # noqa: E402
from baselines.reproduction.experiments import EXPERIMENTS, run_once, run_seed  # noqa: E402
from imitation_env import imitation_game_v0  # noqa: E402

GAMES = 10_000
WINDOW = 1_000
# Measured on this machine (2 cores) with `/usr/bin/time`, after the environment's speed-ups
# (292 s before them); see docs/PERFORMANCE.md.
LEAD_REPRODUCTION_S = 181.0
LEAD_REPRODUCTION_CMD = "imitation-game reproduce --out results/paper"


def machine() -> None:
    print_machine(
        np, numba,
        notes=(
            f"imitation_env imported from {Path(imitation_env.__file__).parent}",
            f"load average at start: {os.getloadavg()[0]:.2f} (above ~0.5 the wall-clock times "
            "include other people's work; the CPU times much less so)",
        ),
    )  # fmt: skip


def games_per_second(games: int, seed: int) -> None:
    """Section 1: time every game of the fig2 game with its learners."""
    experiment = EXPERIMENTS["fig2"]
    parameters = GameParameters()
    env = imitation_game_v0.env(
        num_agents=experiment.num_agents,
        feedback=experiment.feedback,
        calibrated=experiment.calibrated,
        num_games=games,
        **parameters.env_kwargs(),
    )
    policies = {agent: experiment.make_policy(parameters) for agent in env.possible_agents}
    in_act = [0.0]
    for policy in policies.values():
        act = policy.act

        def timed(observation, act=act):
            t0 = time.perf_counter()
            try:
                return act(observation)
            finally:
                in_act[0] += time.perf_counter() - t0

        policy.act = timed  # an instance attribute: play() calls it instead of the method
    ends_wall: list[float] = []
    ends_cpu: list[float] = []
    ends_act: list[float] = []
    sizes: list[float] = []

    def on_game(info) -> None:
        ends_wall.append(time.perf_counter())
        ends_cpu.append(time.process_time())
        ends_act.append(in_act[0])
        if (info["game"] + 1) % WINDOW == 0:
            sizes.append(float(np.mean([len(p.categories()) for p in policies.values()])))

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        played = play(env, policies, seed, on_game)
    finally:
        numba.set_num_threads(threads)
    assert played == games

    print(f"\n## games per second: fig2's game, {games:,} games, seed {seed}\n")
    print(
        "The 2-agent game with feedback and the paper's section-3 imitator learners, through the "
        "AEC loop of `run_once` (no category-variance rows). Rates per window of "
        f"{WINDOW:,} games.\n"
    )
    print(
        "| games | categories (mean) at the end | games/s, wall | games/s, CPU | ms/game, CPU "
        "| share in the policies' act (wall) |"
    )
    print("|---|---|---|---|---|---|")
    previous = (start_wall, start_cpu, 0.0)
    for w in range(games // WINDOW):
        end = (w + 1) * WINDOW - 1
        wall = ends_wall[end] - previous[0]
        cpu = ends_cpu[end] - previous[1]
        act = ends_act[end] - previous[2]
        bold = "**" if w == games // WINDOW - 1 else ""
        print(
            f"| {bold}{w * WINDOW + 1:,}-{end + 1:,}{bold} | {sizes[w]:.1f} | "
            f"{bold}{WINDOW / wall:,.0f}{bold} | {WINDOW / cpu:,.0f} | {cpu / WINDOW * 1e3:.3f} "
            f"| {act / wall:.0%} |"
        )
        previous = (ends_wall[end], ends_cpu[end], ends_act[end])
    total_wall = ends_wall[-1] - start_wall
    total_cpu = ends_cpu[-1] - start_cpu
    print(
        f"\nall {games:,} games: {total_wall:.2f} s wall, {total_cpu:.2f} s CPU "
        f"({games / total_wall:,.0f} games/s wall), {in_act[0] / total_wall:.0%} of it in the "
        "policies' act, the rest in the environment and the loop"
    )


def run_times(names: list[str], repeats: int) -> dict[str, float]:
    """Section 2: per-experiment times of 10000-game runs; returns median CPU s per run."""
    print(f"\n## run times: run_once of {GAMES:,} games, median of {repeats}\n")
    print(
        "`run_once(name, seed=run_seed(0, name, 0))`, category variance every 100 games "
        "included (what `imitation-game reproduce` plays per run).\n"
    )
    print("| experiment | agents | feedback | s per run, wall | s per run, CPU | games/s, CPU |")
    print("|---|---|---|---|---|---|")
    medians = {}
    for name in names:
        experiment = EXPERIMENTS[name]
        walls, cpus = [], []
        for _ in range(repeats):
            wall0, cpu0 = time.perf_counter(), time.process_time()
            run_once(name, seed=run_seed(0, name, 0), games=GAMES)
            walls.append(time.perf_counter() - wall0)
            cpus.append(time.process_time() - cpu0)
        wall, cpu = statistics.median(walls), statistics.median(cpus)
        medians[name] = cpu
        print(
            f"| {name} | {experiment.num_agents} | {'yes' if experiment.feedback else 'no'} "
            f"| {wall:.2f} | {cpu:.2f} | {GAMES / cpu:,.0f} |",
            flush=True,
        )
    return medians


def reproduction_estimate(cpu_per_run: dict[str, float]) -> None:
    """Section 3: the estimated wall time of the full reproduction from the run times."""
    cores = os.cpu_count() or 1
    print("\n## full reproduction (ESTIMATE from the run times above, not a measurement)\n")
    print("| experiment | runs | CPU s per run | CPU s |")
    print("|---|---|---|---|")
    total = 0.0
    for name, cpu in cpu_per_run.items():
        runs = EXPERIMENTS[name].runs
        total += runs * cpu
        print(f"| {name} | {runs} | {cpu:.2f} | {runs * cpu:.0f} |")
    missing = sorted(set(EXPERIMENTS) - set(cpu_per_run))
    note = f" (without {', '.join(missing)}: not timed in this mode)" if missing else ""
    print(
        f"\ntotal {total:.0f} CPU s{note}; on {cores} cores with perfect packing and an "
        f"otherwise idle machine: about {total / cores:.0f} s wall, plus process start-up and "
        "the figures."
    )
    print(
        f"\nMeasured by the lead on this machine before the environment was made faster: "
        f"`{LEAD_REPRODUCTION_CMD}` took {LEAD_REPRODUCTION_S:.0f} s (2 cores)."
    )


def reproduce(mode: str) -> None:
    """Time the real `imitation-game reproduce` (quick or full) into a temporary directory."""
    with tempfile.TemporaryDirectory() as out:
        command = [
            sys.executable,
            "-c",
            "import sys; from baselines.cli import main; sys.exit(main(sys.argv[1:]))",
            "reproduce",
            "--out",
            out,
            "--no-progress",
            "--no-figures",
        ]
        if mode == "quick":
            command.append("--quick")
        shown = "imitation-game " + " ".join(command[3:]).replace(out, "<tmp>")
        start = time.perf_counter()
        subprocess.run(command, check=True, cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - start
    print(f"\n## measured: `{shown}`\n")
    print(f"wall time {wall:.1f} s (load average now {os.getloadavg()[0]:.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat, fig2 and fig6 only")
    parser.add_argument("--seed", type=int, default=0, help="seed of the games-per-second game")
    parser.add_argument(
        "--reproduce",
        choices=("quick", "full"),
        help="also time `imitation-game reproduce` (--quick, or the paper's run counts)",
    )
    args = parser.parse_args()

    machine()
    run_once("fig2", seed=1, games=200)  # warm-up: numba kernels from the cache
    games_per_second(GAMES, args.seed)
    if args.quick:
        medians = run_times(["fig2", "fig6"], repeats=1)
    else:
        medians = run_times(list(EXPERIMENTS), repeats=3)
    reproduction_estimate(medians)
    if args.reproduce:
        reproduce(args.reproduce)
    print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
