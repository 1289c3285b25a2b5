"""The discrimination task's table: degenerate, known-repertoire and paper's populations, held out.

Every population plays ``imitation_game_v0`` with ``reward="discrimination"`` on held-out seeds and
is measured by :func:`baselines.reproduction.population.measure_over` over the last games of each
seed: the task's measure (mean bits per game), ground-truth imitative success, the population's
own verdicts, the imitation distance, distinguishable motions and CV / ECV of the clustered
repertoires. The rows show (a) that no degenerate population scores well, (b) that the paper's
agents do, and (c) that a larger shared repertoire scores more (fixed shared repertoires of 1 to 16
motions) while the same number of unshared motions does not.

    python examples/task_table.py --out results/task_table            # 2 and 5 agents
    python examples/task_table.py --agents 2 --seeds 1000 1001 --games 200 --last 100

Writes ``results.json`` (every measure per seed, mean and spread) and ``table.md`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path

from baselines.agents.learners import make_learner
from baselines.agents.policy import Policy
from baselines.agents.probes import (
    ConstantPolicy,
    Copier,
    FixedJudge,
    FixedRepertoire,
    IgnoresO1,
    shared_motions,
)
from baselines.agents.random_policy import RandomPolicy
from baselines.reproduction.population import measure_over
from baselines.rl.evaluation import HELD_OUT_SEEDS
from imitation_env.motions import DISCRIMINATION_WINDOW

SHARED_SIZES = (1, 2, 4, 8, 16)


def rows(shared_sizes: tuple[int, ...] = SHARED_SIZES) -> dict[str, Callable[[], Policy]]:
    """Row name -> a factory of one agent of that population (every agent made the same way);
    one shared fixed repertoire row per size in ``shared_sizes``."""
    table: dict[str, Callable[[], Policy]] = {
        "paper's agents (section 3)": lambda: make_learner("imitator"),
        "random": RandomPolicy,
        "constant motion, always success": ConstantPolicy,
        "paper's agents, judge always success": lambda: FixedJudge(make_learner("imitator"), True),
        "paper's agents, judge always failure": lambda: FixedJudge(make_learner("imitator"), False),
        "paper's agents, imitator ignores O1": lambda: IgnoresO1(make_learner("imitator")),
        "random demonstrations, O1 copied": Copier,
    }
    for size in shared_sizes:
        motions = shared_motions(size, seed=0)
        table[f"shared fixed repertoire, K={size}"] = lambda m=motions: FixedRepertoire(m)
    table["own fixed repertoires, K=16 each"] = lambda: FixedRepertoire(count=16)
    return table


def _cell(mean: float | None, std: float | None, digits: int = 2) -> str:
    if mean is None:
        return "undefined"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def markdown(results: dict) -> str:
    """The table as Markdown: one row per population and size, mean ± sd over the seeds."""
    lines = []
    for agents, table in results["populations"].items():
        lines += [
            f"**{agents} agents**",
            "",
            "| population | bits / game | ground-truth success | own verdicts | distance (m) "
            "| motions | CV / ECV (seeds) |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, result in table.items():
            mean, std = result["mean"], result["std"]
            lines.append(
                f"| {name} | {_cell(mean['bits'], std['bits'])} "
                f"| {_cell(mean['ground_truth_success'], std['ground_truth_success'])} "
                f"| {_cell(mean['judged_success'], std['judged_success'])} "
                f"| {_cell(mean['distance'], std['distance'])} "
                f"| {_cell(mean['motions'], std['motions'], 1)} "
                f"| {_cell(mean['cv_ratio'], std['cv_ratio'], 3)} ({mean['cv_defined']}) |"
            )
        lines.append("")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[2, 5])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(HELD_OUT_SEEDS))
    parser.add_argument("--games", type=int, default=500, help="games per seed")
    parser.add_argument("--last", type=int, default=200, help="final games measured")
    parser.add_argument("--num-samples", type=int, default=50, help="T, points per trajectory")
    parser.add_argument(
        "--discrimination-window",
        type=int,
        default=DISCRIMINATION_WINDOW,
        help="the reward's window of recent demonstrations (default 32)",
    )
    parser.add_argument(
        "--shared-sizes",
        type=int,
        nargs="+",
        default=list(SHARED_SIZES),
        help="the shared fixed repertoires' sizes K (default 1 2 4 8 16)",
    )
    parser.add_argument("--only", nargs="*", default=None, help="row names to run (default all)")
    parser.add_argument("--out", type=Path, default=Path("results/task_table"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    table_rows = rows(tuple(args.shared_sizes))
    chosen = {k: v for k, v in table_rows.items() if args.only is None or k in args.only}
    results: dict = {"command": vars(args) | {"out": str(args.out)}, "populations": {}}
    start = time.perf_counter()
    for agents in args.agents:
        table = results["populations"].setdefault(str(agents), {})
        for name, make in chosen.items():
            table[name] = measure_over(
                lambda make=make, agents=agents: {f"agent_{i}": make() for i in range(agents)},
                args.seeds,
                args.games,
                args.last,
                num_agents=agents,
                num_samples=args.num_samples,
                discrimination_window=args.discrimination_window,
            )
            m = table[name]["mean"]
            print(f"{agents} agents  {name:40s} bits {m['bits']:.3f}  ", flush=True)
    results["seconds"] = time.perf_counter() - start
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    text = markdown(results)
    (args.out / "table.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
