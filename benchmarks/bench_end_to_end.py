"""End to end: games per second of the paper's game with its learners, run times, reproduction time.

Run by hand, not in CI (it wants a quiet machine)::

    python benchmarks/bench_end_to_end.py                       # every section
    python benchmarks/bench_end_to_end.py --quick               # a smoke run
    python benchmarks/bench_end_to_end.py --baseline OLD        # before/after against a checkout
    python benchmarks/bench_end_to_end.py --profile             # the profile split (needs py-spy)
    python benchmarks/bench_end_to_end.py --reproduce quick     # also time `imitation-game reproduce`
    python benchmarks/bench_end_to_end.py --run-times-only --baseline OLD --rounds 4   # section 4
    python benchmarks/bench_end_to_end.py --run-times-only --population 10 20   # and populations

Sections:

1. **Games per second at about 350 categories.** The 2-agent game with feedback (``fig2``: the
   paper's section-3 imitator learners, the one ``GameParameters``) played for 10000 games through
   ``baselines.agents.rollout.play`` (the loop ``run_once`` uses), without the category-variance
   rows that ``run_once`` adds every 100 games (section 2 includes them), once through
   ``raw_env()`` (what ``run_once`` plays) and once through ``env()`` (with PettingZoo's
   order-enforcing wrapper). Every game is timed; the table gives the rate per window of 1000
   games with the repertoire size (mean over the two agents) at the window's end, which reaches
   about 350 as in the paper (345.46). At the end of every window the loop pauses (the pause is
   not counted) and times ``rps_v2.env()`` for 500 cycles of its 2 agents' steps (one rps_v2
   "cycle" is 2 AEC steps; two cycles make the 4 steps of one of our games with feedback): the
   ratio of our games per second to rps_v2's 4-step units is taken window by window.
2. **Before and after** (``--baseline DIR``, a checkout of an older commit): the last window's
   games per second of both trees, in alternating child processes (the two versions of the package
   cannot share one process), CPU time, median over the rounds and the ratio per round pair.
3. **Profile split** (``--profile``; with ``--baseline`` also of the old tree): ``py-spy record``
   of a child playing the 10000 games through ``env()``, the samples attributed to the innermost
   frame of the project (DTW, the learners, the environment's Python, the body, the arm, the
   camera, the noise) or of PettingZoo, as in the issue that set the targets.
4. **Per-experiment run times**: ``run_once(name, seed=run_seed(0, name, 0))`` of 10000 games for
   each played experiment, category variance every 100 games included (what ``imitation-game
   reproduce`` runs), median of the repeats, wall clock and CPU time (``time.process_time``: what
   the process used, which other processes on a shared machine do not inflate). With
   ``--baseline``, both trees' runs in alternating child processes and the ratio per pair.
   ``--population N ...`` adds fig3's game (5 agents) with N agents instead (rows ``fig3:N``; what
   ``sweeps/population.toml`` plays, where the category variance of the N (N - 1) / 2 pairs costs
   most), left out of the estimate below.
5. **Full reproduction.** An *estimate* from section 4 (runs x median CPU s per run / cores), and
   with ``--reproduce quick`` or ``--reproduce full`` the real command timed.

Every run is single-threaded (numba limited to one thread, as ``run_once`` does), so the numbers
are per core.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
from _machine import (  # benchmarks/_machine.py, beside this script
    print_end,
    print_machine,
    yardstick,
)

ROOT = Path(__file__).resolve().parents[1]
# The package measured: this checkout, or the tree a parent process names (--baseline's children).
TREE = os.environ.get("BENCH_END_TO_END_TREE", str(ROOT))
if TREE not in sys.path:
    sys.path.insert(0, TREE)

import imitation_env  # noqa: E402  (after the path is set)
from baselines.agents.parameters import GameParameters  # noqa: E402
from baselines.agents.rollout import play  # noqa: E402
from baselines.reproduction.experiments import EXPERIMENTS, run_once, run_seed  # noqa: E402
from imitation_env import imitation_game_v0  # noqa: E402

GAMES = 10_000
WINDOW = 1_000
# The full reproduction before the first speed pass (bdb8453), timed with `/usr/bin/time` on the
# 2 cores of the machine of that time: a recorded number for scale, never this run's measurement.
LEAD_REPRODUCTION_S = 181.0
LEAD_REPRODUCTION_CMD = "imitation-game reproduce --out results/paper"


def machine() -> None:
    print_machine(
        np, numba,
        notes=(
            f"imitation_env imported from {Path(imitation_env.__file__).parent}",
        ),
    )  # fmt: skip


def rps_units_per_second(cycles: int) -> float:
    """Return rps_v2.env()'s 4-step units per second (CPU time) over ``cycles`` cycles of 2 steps."""
    from pettingzoo.classic import rps_v2

    env = rps_v2.env(max_cycles=10**9)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 3, 1024).tolist()
    steps = 2 * cycles
    start = time.thread_time()
    for done, _ in enumerate(env.agent_iter(steps)):
        env.last()
        env.step(actions[done % 1024])
    return (steps / 4) / (time.thread_time() - start)


def new_policy(experiment, parameters):
    """A fresh learner of ``experiment``, in the spelling of the tree measured (older: a function)."""
    if hasattr(experiment, "make_policy"):
        return experiment.make_policy(parameters)
    from baselines.reproduction import experiments

    return experiments.make_policy(experiment, parameters)


def play_fig2(games: int, seed: int, wrapped: bool, pause=None) -> dict:
    """Play fig2's game; per 1000-game window: CPU and wall seconds, act seconds, sizes."""
    experiment = EXPERIMENTS["fig2"]
    parameters = GameParameters()
    make = imitation_game_v0.env if wrapped else imitation_game_v0.raw_env
    env = make(
        num_agents=experiment.num_agents,
        feedback=experiment.feedback,
        calibrated=experiment.calibrated,
        num_games=games,
        **parameters.env_kwargs(),
    )
    policies = {agent: new_policy(experiment, parameters) for agent in env.possible_agents}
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
    windows: list[dict] = []
    clock = {"wall": 0.0, "cpu": 0.0, "act": 0.0}

    def on_game(info) -> None:
        if (info["game"] + 1) % WINDOW == 0:
            wall, cpu = time.perf_counter(), time.thread_time()
            windows.append(
                {
                    "wall": wall - clock["wall"],
                    "cpu": cpu - clock["cpu"],
                    "act": in_act[0] - clock["act"],
                    "size": float(np.mean([len(p.categories()) for p in policies.values()])),
                    "rps": pause() if pause is not None else None,
                }
            )
            # the pause is not part of the next window
            clock.update(wall=time.perf_counter(), cpu=time.thread_time(), act=in_act[0])

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        clock.update(wall=time.perf_counter(), cpu=time.thread_time(), act=0.0)
        played = play(env, policies, seed, on_game)
    finally:
        numba.set_num_threads(threads)
    assert played == games
    return {"windows": windows}


def games_per_second(games: int, seed: int) -> dict[str, float]:
    """Section 1: both loops, rps_v2 timed between windows; returns the last windows' rates."""
    results = {}
    for wrapped in (False, True):
        label = "env()" if wrapped else "raw_env()"
        windows = play_fig2(games, seed, wrapped, pause=lambda: rps_units_per_second(500))[
            "windows"
        ]
        print(f"\n## games per second: fig2's game through {label}, {games:,} games, seed {seed}\n")
        print(
            "| games | categories (mean) at the end | games/s, CPU | games/s, wall | ms/game, CPU "
            "| share in the policies' act (wall) | rps_v2.env() 4-step units/s (CPU) "
            "| games/s / rps_v2 units/s |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for w, window in enumerate(windows):
            bold = "**" if w == len(windows) - 1 else ""
            rate = WINDOW / window["cpu"]
            print(
                f"| {bold}{w * WINDOW + 1:,}-{(w + 1) * WINDOW:,}{bold} | {window['size']:.1f} "
                f"| {bold}{rate:,.0f}{bold} | {WINDOW / window['wall']:,.0f} "
                f"| {window['cpu'] / WINDOW * 1e3:.3f} | {window['act'] / window['wall']:.0%} "
                f"| {window['rps']:,.0f} | {rate / window['rps']:.2f} |"
            )
        last = windows[-1]
        results[label] = WINDOW / last["cpu"]
        total = sum(window["cpu"] for window in windows)
        print(f"\nall {games:,} games: {total:.2f} s CPU ({games / total:,.0f} games/s)")
    return results


def child_rate(games: int, seed: int) -> None:
    """--child-rate: print, as JSON, the last window's games/s (CPU) through raw_env() and env()."""
    run_once("fig2", seed=1, games=200)  # warm-up: numba kernels from the cache
    out: dict = {"tree": str(Path(imitation_env.__file__).resolve().parents[1])}
    for wrapped in (False, True):
        last = play_fig2(games, seed, wrapped)["windows"][-1]
        out["env()" if wrapped else "raw_env()"] = WINDOW / last["cpu"]
    print(json.dumps(out))


def before_after(baseline: Path, rounds: int, games: int, seed: int) -> None:
    """Section 2: the two trees in alternating child processes."""
    trees = {"before": baseline.resolve(), "after": ROOT}
    rates: dict[str, list[dict]] = {"before": [], "after": []}
    for r in range(rounds):
        for name in ("before", "after") if r % 2 == 0 else ("after", "before"):
            environment = dict(os.environ, BENCH_END_TO_END_TREE=str(trees[name]))
            result = subprocess.run(
                [sys.executable, __file__, "--child-rate", "--games", str(games), "--seed", str(seed)],
                env=environment, cwd=trees[name], check=True, capture_output=True, text=True,
            )  # fmt: skip
            rates[name].append(json.loads(result.stdout.strip().splitlines()[-1]))
    print(
        f"\n## before and after: games {games - WINDOW + 1:,}-{games:,} of fig2, {rounds} rounds\n"
    )
    measured = {name: {x["tree"] for x in rates[name]} for name in rates}
    print(f"before: {sorted(measured['before'])}; after: {sorted(measured['after'])} (imported)\n")
    print(
        "| loop | before: games/s (CPU), median | after | ratio after / before (median, min-max) |"
    )
    print("|---|---|---|---|")
    for loop in ("raw_env()", "env()"):
        before = [x[loop] for x in rates["before"]]
        after = [x[loop] for x in rates["after"]]
        ratios = sorted(a / b for a, b in zip(after, before, strict=True))
        print(
            f"| {loop} | {statistics.median(before):,.0f} | {statistics.median(after):,.0f} "
            f"| {statistics.median(ratios):.2f} ({ratios[0]:.2f}-{ratios[-1]:.2f}) |"
        )
    old_env = statistics.median(x["env()"] for x in rates["before"])
    new_raw = statistics.median(x["raw_env()"] for x in rates["after"])
    verdict = "met" if new_raw / old_env >= 3 else f"MISSED by {3 / (new_raw / old_env):.2f}x"
    print(
        f"\nTarget >= 3x: the reproduction's loop after (raw_env) against before (env(), what "
        f"run_once played): {new_raw / old_env:.2f}x: {verdict}"
    )


_CATEGORIES = (
    ("imitation_env/dtw.py", "DTW (dtw.py)"),
    ("imitation_env/noise.py", "noise"),
    ("imitation_env/robot.py", "arm: IK, joint path, FK (robot.py)"),
    ("imitation_env/vision.py", "camera (vision.py)"),
    ("imitation_env/body.py", "body: execution + observation (body.py)"),
    ("baselines/agents/", "learners (baselines/agents)"),
    ("imitation_env/imitation_game/", "environment's Python (imitation_game/)"),
    ("pettingzoo/", "PettingZoo wrapper and AEC base"),
)


def profile_split(tree: Path, games: int, seed: int) -> dict[str, float] | None:
    """Section 3: py-spy of a child playing through env(); the share of each category."""
    if shutil.which("py-spy") is None:
        print("\n(py-spy is not installed: no profile split; pip install py-spy)")
        return None
    with tempfile.TemporaryDirectory() as scratch:
        raw = Path(scratch) / "profile.txt"
        subprocess.run(
            ["py-spy", "record", "-r", "500", "-f", "raw", "-o", str(raw), "--",
             sys.executable, __file__, "--child-play", "--games", str(games), "--seed", str(seed)],
            env=dict(os.environ, BENCH_END_TO_END_TREE=str(tree)), cwd=tree, check=True,
            capture_output=True,
        )  # fmt: skip
        counts: dict[str, int] = {}
        total = 0
        for line in raw.read_text().splitlines():
            stack, _, count = line.rpartition(" ")
            if "play_fig2" not in stack:  # only the games, not the imports and the warm-up
                continue
            total += int(count)
            frames = stack.split(";")
            label = "other"
            for frame in reversed(frames):
                found = next((name for key, name in _CATEGORIES if key in frame), None)
                if found is not None:
                    label = found
                    break
            counts[label] = counts.get(label, 0) + int(count)
    return {label: count / total for label, count in counts.items()}


def print_profiles(profiles: dict[str, dict[str, float]]) -> None:
    names = list(profiles)
    print("\n## profile split: fig2's game through env(), 10000 games (py-spy, innermost frame)\n")
    print("| part | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    labels = [name for _, name in _CATEGORIES] + ["other"]
    for label in labels:
        print(
            f"| {label} | " + " | ".join(f"{profiles[n].get(label, 0):.0%}" for n in names) + " |"
        )


def _experiment(spec: str):
    """The experiment ``spec`` names: ``fig3``, or ``fig3:20`` (fig3's game with 20 agents, as
    ``sweeps/population.toml`` plays it)."""
    name, _, agents = spec.partition(":")
    experiment = EXPERIMENTS[name]
    return dataclasses.replace(experiment, num_agents=int(agents)) if agents else experiment


def _time_run(spec: str) -> tuple[float, float]:
    # One run as `imitation-game reproduce` plays it: (wall s, CPU s of this process).
    name = spec.partition(":")[0]
    wall0, cpu0 = time.perf_counter(), time.process_time()
    run_once(_experiment(spec), seed=run_seed(0, name, 0), games=GAMES)
    return time.perf_counter() - wall0, time.process_time() - cpu0


def child_run(spec: str) -> None:
    """--child-run SPEC: print, as JSON, the wall and CPU s of one run (after a warm-up block)."""
    run_once(_experiment(spec), seed=1, games=100)  # numba kernels from the cache, first calls paid
    wall, cpu = _time_run(spec)
    tree = str(Path(imitation_env.__file__).resolve().parents[1])
    print(json.dumps({"tree": tree, "wall": wall, "cpu": cpu}))


def run_times(names: list[str], repeats: int, baseline: Path | None = None) -> dict[str, float]:
    """Section 4: per-experiment times of 10000-game runs; returns median CPU s per run.

    With ``baseline``, each repeat times one run of the old tree and one of this one in child
    processes, alternating which goes first, and reports both and their ratio.
    """
    print(f"\n## run times: run_once of {GAMES:,} games, median of {repeats}\n")
    print(
        "`run_once(name, seed=run_seed(0, name, 0))`, category variance every 100 games "
        "included (what `imitation-game reproduce` plays per run).\n"
    )
    if baseline is not None:
        print(
            "Child processes of the two trees, alternating (before first in even repeats); "
            "CPU s per run, median (minimum).\n"
        )
        print(
            "| experiment | agents | feedback | before: CPU s | after: CPU s "
            "| before / after, median (min-max) | after: games/s, CPU |"
        )
        print("|---|---|---|---|---|---|---|")
    else:
        print(
            "| experiment | agents | feedback | s per run, wall | s per run, CPU | games/s, CPU |"
        )
        print("|---|---|---|---|---|---|")
    medians = {}
    for name in names:
        experiment = _experiment(name)
        flags = f"| {name} | {experiment.num_agents} | {'yes' if experiment.feedback else 'no'} "
        if baseline is None:
            walls, cpus = zip(*(_time_run(name) for _ in range(repeats)), strict=True)
            wall, cpu = statistics.median(walls), statistics.median(cpus)
            medians[name] = cpu
            print(f"{flags}| {wall:.2f} | {cpu:.2f} | {GAMES / cpu:,.0f} |", flush=True)
            continue
        trees = {"before": baseline.resolve(), "after": ROOT}
        cpus_of: dict[str, list[float]] = {"before": [], "after": []}
        for r in range(repeats):
            for which in ("before", "after") if r % 2 == 0 else ("after", "before"):
                environment = dict(os.environ, BENCH_END_TO_END_TREE=str(trees[which]))
                result = subprocess.run(
                    [sys.executable, __file__, "--child-run", name],
                    env=environment, cwd=trees[which], check=True, capture_output=True, text=True,
                )  # fmt: skip
                cpus_of[which].append(json.loads(result.stdout.strip().splitlines()[-1])["cpu"])
        before, after = cpus_of["before"], cpus_of["after"]
        ratios = sorted(b / a for b, a in zip(before, after, strict=True))
        medians[name] = statistics.median(after)
        print(
            f"{flags}| {statistics.median(before):.2f} ({min(before):.2f}) "
            f"| {statistics.median(after):.2f} ({min(after):.2f}) "
            f"| {statistics.median(ratios):.2f} ({ratios[0]:.2f}-{ratios[-1]:.2f}) "
            f"| {GAMES / statistics.median(after):,.0f} |",
            flush=True,
        )
    return medians


def reproduction_estimate(cpu_per_run: dict[str, float]) -> None:
    """Section 3: the estimated wall time of the full reproduction from the run times."""
    cores = os.cpu_count() or 1
    cpu_per_run = {name: cpu for name, cpu in cpu_per_run.items() if name in EXPERIMENTS}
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
        f"\nFor scale, not measured in this run: before the first speed pass (bdb8453), "
        f"`{LEAD_REPRODUCTION_CMD}` took {LEAD_REPRODUCTION_S:.0f} s on 2 cores of the machine "
        "of that time; `--reproduce full` times it here."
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
        before = yardstick()
        start = time.perf_counter()
        subprocess.run(command, check=True, cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - start
    print(f"\n## measured: `{shown}`\n")
    print(
        f"wall time {wall:.1f} s (load average now {os.getloadavg()[0]:.2f}; yardstick "
        f"{before:.3f} s before, {yardstick():.3f} s after, see the machine section)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repeat, fig2 and fig6 only")
    parser.add_argument("--seed", type=int, default=0, help="seed of the games-per-second game")
    parser.add_argument("--games", type=int, default=GAMES, help=argparse.SUPPRESS)
    parser.add_argument("--baseline", type=Path, help="a checkout of an older commit to compare")
    parser.add_argument("--rounds", type=int, default=4, help="before/after rounds (default 4)")
    parser.add_argument("--profile", action="store_true", help="py-spy profile split")
    parser.add_argument(
        "--reproduce",
        choices=("quick", "full"),
        help="also time `imitation-game reproduce` (--quick, or the paper's run counts)",
    )
    parser.add_argument("--child-rate", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--child-play", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--child-run", help=argparse.SUPPRESS)
    parser.add_argument(
        "--population",
        type=int,
        nargs="+",
        default=[],
        metavar="N",
        help="section 4 also times fig3's game with N agents (named fig3:N), as the population "
        "sweep plays it",
    )
    parser.add_argument(
        "--run-times-only",
        action="store_true",
        help="only section 4 (with --baseline: before and after) and the estimate",
    )
    args = parser.parse_args()
    if args.child_rate:
        child_rate(args.games, args.seed)
        return
    if args.child_run:
        child_run(args.child_run)
        return
    if args.run_times_only:
        machine()
        names = ["fig2", "fig6"] if args.quick else list(EXPERIMENTS)
        names += [f"fig3:{n}" for n in args.population]
        reproduction_estimate(run_times(names, args.rounds, args.baseline))
        print_end()
        return
    if args.child_play:
        run_once("fig2", seed=1, games=200)
        play_fig2(args.games, args.seed, wrapped=True)
        return

    machine()
    run_once("fig2", seed=1, games=200)  # warm-up: numba kernels from the cache
    games_per_second(args.games, args.seed)
    if args.baseline is not None:
        before_after(args.baseline, args.rounds, args.games, args.seed)
    if args.profile:
        profiles = {}
        if args.baseline is not None:
            profiles["before"] = profile_split(args.baseline.resolve(), args.games, args.seed)
        profiles["after" if args.baseline is not None else "now"] = profile_split(
            ROOT, args.games, args.seed
        )
        if all(p is not None for p in profiles.values()):
            print_profiles(profiles)
    if args.quick:
        medians = run_times(["fig2", "fig6"], repeats=1)
    else:
        names = list(EXPERIMENTS) + [f"fig3:{n}" for n in args.population]
        medians = run_times(names, repeats=3, baseline=args.baseline)
    reproduction_estimate(medians)
    if args.reproduce:
        reproduce(args.reproduce)
    print_end()


if __name__ == "__main__":
    main()
