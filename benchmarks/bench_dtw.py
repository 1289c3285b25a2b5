"""Benchmark of imitation_env.dtw: nearest-prototype search and all-pairs DTW, against its peers.

Run by hand, not in CI (it takes a few minutes and wants a quiet machine)::

    python benchmarks/bench_dtw.py            # full table (its readings: benchmarks/results/dtw-*.json)
    python benchmarks/bench_dtw.py --quick    # smoke run: K in {10, 350}, T = 50, a few seconds

Every ratio is measured in the same run, on the same data, by the same clock (``time.perf_counter``,
median over repeated calls, after a warm-up call so that no JIT compile is timed):

* ``nearest`` against dtaidistance's C DTW called once per prototype from Python
  (``dtw_ndim.distance_fast``), against its fastest batch call (``dtw_ndim.distance_matrix_fast`` on a
  one-row block, with and without its OpenMP parallelism; the faster one is reported), and against
  tslearn (``metrics.cdist_dtw``, the same convention: square root of the summed squared Euclidean
  costs), and against aeon (``aeon.distances.dtw_pairwise_distance`` of the query against the
  prototypes, channels first; aeon returns the summed squared cost, whose square root is our
  distance). The nearest index found by every implementation is checked equal to ours. aeon is
  optional (its releases pin numba below the project's: run this script in a venv that has it, see
  ``docs/PERFORMANCE.md``); without it its columns say "n/a".
* ``pairwise`` for K = 350 against dtaidistance's parallel distance matrix.
* first-call compile cost in a fresh process with an empty numba cache, then in a second process
  that reads the cache.

Data: trajectories as the game makes them. One agent's body (``imitation_env.body.Body``: the
default arm, a random camera, 5 % execution and observation noise) executes and observes K random
actions: its repertoire of prototypes, float32 camera-frame observations. A *matched* query is a new
execution and observation of one of those actions (the imitator observing a category it shares with
the initiator: the common case once repertoires are shared); an *unrelated* query is a new random
action (the case early in a run, and the worst case for pruning). dtaidistance needs float64, so all
implementations get the same float64 copy of the data, and ours is also timed on the float32
original (the values are identical after the exact float32 -> float64 conversion).

There is no BLAS in any of the timed code, so thread settings of OpenBLAS/MKL do not matter; numba
and dtaidistance's OpenMP use both cores.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from _machine import print_end, print_machine  # benchmarks/_machine.py, beside this script

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from imitation_env import dtw  # noqa: E402
from imitation_env.body import Body  # noqa: E402
from imitation_env.noise import Noise  # noqa: E402
from imitation_env.robot import Arm  # noqa: E402
from imitation_env.vision import Camera  # noqa: E402

# Targets (T = 50 is the environment's default number of samples).
TARGET_T = 50
TARGET_K = 350
TARGET_SPEEDUP = 100.0  # over the fastest peer's batch call, matched queries
TARGET_SPEEDUP_UNRELATED = 50.0  # the same, unrelated queries
TARGET_SCALING = 2.0  # time per search at K = 1000 over time at K = 100, at most (defaults)

Search = Callable[[np.ndarray], tuple[int, float]]


# ----------------------------------------------------------------------------------------------------
# Data


def make_body(seed: int, num_samples: int) -> Body:
    """One calibrated agent's body with the game's default noise (5 %, physical mode)."""
    rng = np.random.default_rng(seed)
    return Body(
        arm=Arm(),
        camera=Camera.random(rng),
        num_samples=num_samples,
        execution_noise=Noise(0.05),
        observation_noise=Noise(0.05),
        calibrated=True,
        rng=rng,
    )


def make_case(seed: int, num_protos: int, num_samples: int, num_queries: int):
    """Prototypes (K, T, 3) float32, matched and unrelated queries (Q, T, 3) float32."""
    body = make_body(seed, num_samples)
    actions = np.array([body.random_action() for _ in range(num_protos)])
    protos = np.array([body.execute_and_observe(a) for a in actions])
    which = body.rng.integers(num_protos, size=num_queries)
    matched = np.array([body.execute_and_observe(actions[k]) for k in which])
    unrelated = np.array([body.execute_and_observe(body.random_action()) for _ in which])
    return protos, matched, unrelated


# ----------------------------------------------------------------------------------------------------
# Implementations of "nearest prototype": each returns (index, distance), ties to the lowest index.


def ours(protos: np.ndarray, **kwargs) -> Search:
    return lambda q: dtw.nearest(q, protos, **kwargs)


def dtai_loop(protos: np.ndarray) -> Search:
    from dtaidistance import dtw_ndim

    def search(q):
        d = np.array([dtw_ndim.distance_fast(q, p) for p in protos])
        k = int(np.argmin(d))
        return k, float(d[k])

    return search


def dtai_batch(protos: np.ndarray, parallel: bool) -> Search:
    from dtaidistance import dtw_ndim

    num = len(protos)
    block = ((0, 1), (1, num + 1))

    def search(q):
        # The caller's work is part of the call: the query and the prototypes as one series set.
        series = np.concatenate((q[None], protos))
        d = dtw_ndim.distance_matrix_fast(series, block=block, compact=True, parallel=parallel)
        k = int(np.argmin(d))
        return k, float(d[k])

    return search


def have_aeon() -> bool:
    try:
        import aeon.distances  # noqa: F401
    except ImportError:
        return False
    return True


def aeon_batch(protos: np.ndarray) -> Search:
    from aeon.distances import dtw_pairwise_distance

    channels_first = np.ascontiguousarray(protos.transpose(0, 2, 1))

    def search(q):
        # The caller's work is part of the call: the query in aeon's layout (channels, time).
        d = dtw_pairwise_distance(np.ascontiguousarray(q.T)[None], channels_first)[0]
        k = int(np.argmin(d))
        return k, float(np.sqrt(d[k]))

    return search


def tslearn_cdist(protos: np.ndarray) -> Search:
    from tslearn.metrics import cdist_dtw

    def search(q):
        d = cdist_dtw(q[None], protos)[0]
        k = int(np.argmin(d))
        return k, float(d[k])

    return search


# ----------------------------------------------------------------------------------------------------
# Timing


def median_time(fn: Callable, args: list, budget: float, min_calls: int = 3) -> float:
    """Median seconds per call of fn(arg), cycling through args, within about ``budget`` seconds."""
    fn(args[0])  # warm-up: JIT compile, caches
    times: list[float] = []
    spent = 0.0
    i = 0
    while i < min_calls or (spent < budget and i < 50 * len(args)):
        arg = args[i % len(args)]
        t0 = time.perf_counter()
        fn(arg)
        dt = time.perf_counter() - t0
        times.append(dt)
        spent += dt
        i += 1
    return statistics.median(times)


def agree(reference: Search, others: dict[str, Search], queries: np.ndarray) -> str:
    """Check every implementation finds the same nearest index (and distance, rtol 1e-9)."""
    bad = []
    for q in queries:
        k, d = reference(q)
        for name, fn in others.items():
            k2, d2 = fn(q)
            if k2 != k or not np.isclose(d2, d, rtol=1e-9, atol=0.0):
                bad.append(f"{name}: ({k2}, {d2:.12g}) vs ours ({k}, {d:.12g})")
    return "yes" if not bad else "NO: " + "; ".join(bad[:3])


def us(seconds: float) -> str:
    return f"{seconds * 1e6:,.1f}"


def verdict(measured: float, target: float, higher_is_better: bool = True) -> str:
    met = measured >= target if higher_is_better else measured <= target
    if met:
        return "met"
    factor = target / measured if higher_is_better else measured / target
    return f"MISSED by {factor:.2f}x"


# ----------------------------------------------------------------------------------------------------
# Sections


def bench_nearest(sizes_t, sizes_k, num_queries, budget, seed):
    print("\n## nearest: one query against K prototypes (matched queries)\n")
    header = (
        "| T | K | ours f64 (us) | ours f32 (us) | ours, check_finite=False (us) | dtai loop (us) "
        "| dtai batch (us) | tslearn (us) | aeon (us) | loop / ours | batch / ours | tslearn / ours "
        "| aeon / ours | same index |"
    )
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    results = {}
    unrelated_rows = []
    for t in sizes_t:
        for k in sizes_k:
            protos32, matched32, unrelated32 = make_case(seed + 1000 * t + k, k, t, num_queries)
            protos = protos32.astype(np.float64)
            matched = matched32.astype(np.float64)
            unrelated = unrelated32.astype(np.float64)
            mine = ours(protos)
            t_ours = median_time(mine, list(matched), budget)
            t_ours32 = median_time(ours(protos32), list(matched), budget)
            t_nocheck = median_time(ours(protos, check_finite=False), list(matched), budget)
            t_loop = median_time(dtai_loop(protos), list(matched), budget, min_calls=2)
            batch = {p: dtai_batch(protos, parallel=p) for p in (True, False)}
            t_batch_by = {p: median_time(fn, list(matched), budget) for p, fn in batch.items()}
            best_parallel = min(t_batch_by, key=t_batch_by.get)
            t_batch = t_batch_by[best_parallel]
            t_ts = median_time(tslearn_cdist(protos), list(matched), budget, min_calls=2)
            aeon = aeon_batch(protos) if have_aeon() else None
            t_aeon = median_time(aeon, list(matched), budget, min_calls=2) if aeon else None
            others = {
                "ours f32": ours(protos32),
                "dtaidistance loop": dtai_loop(protos),
                "dtaidistance batch": batch[best_parallel],
                "tslearn": tslearn_cdist(protos),
            }
            if aeon is not None:
                others["aeon"] = aeon
            check_q = np.concatenate((matched[:3], unrelated[:2]))
            same = agree(mine, others, check_q)
            results[(t, k)] = dict(
                ours=t_ours,
                ours32=t_ours32,
                nocheck=t_nocheck,
                loop=t_loop,
                batch=t_batch,
                batch_parallel=best_parallel,
                tslearn=t_ts,
                aeon=t_aeon,
            )
            print(
                f"| {t} | {k} | {us(t_ours)} | {us(t_ours32)} | {us(t_nocheck)} | {us(t_loop)} "
                f"| {us(t_batch)} ({'parallel' if best_parallel else 'serial'}) | {us(t_ts)} "
                f"| {us(t_aeon) if t_aeon else 'n/a'} "
                f"| {t_loop / t_ours:,.0f}x | {t_batch / t_ours:,.0f}x | {t_ts / t_ours:,.0f}x "
                f"| {f'{t_aeon / t_ours:,.0f}x' if t_aeon else 'n/a'} | {same} |",
                flush=True,
            )
            # Unrelated queries: the worst case for pruning, and the batch calls for reference.
            t_unrel = median_time(mine, list(unrelated), budget)
            t_unrel_nc = median_time(ours(protos, check_finite=False), list(unrelated), budget)
            t_unrel_batch = median_time(batch[best_parallel], list(unrelated), budget)
            t_unrel_aeon = median_time(aeon, list(unrelated), budget) if aeon else None
            unrelated_rows.append((t, k, t_unrel, t_unrel_nc, t_unrel_batch, t_unrel_aeon))

    print("\n## nearest: unrelated queries (new random actions: the worst case for pruning)\n")
    print(
        "| T | K | ours f64 (us) | ours, check_finite=False (us) | dtai batch (us) | aeon (us) "
        "| batch / ours | aeon / ours |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for t, k, a, b, c, e in unrelated_rows:
        print(
            f"| {t} | {k} | {us(a)} | {us(b)} | {us(c)} | {us(e) if e else 'n/a'} "
            f"| {c / a:,.0f}x | {f'{e / a:,.0f}x' if e else 'n/a'} |"
        )
    return results, unrelated_rows


def bench_pairwise(num, t, budget, seed):
    from dtaidistance import dtw_ndim

    print(f"\n## all pairs: one repertoire against itself, K = {num}, T = {t}\n")
    protos = make_case(seed + 7, num, t, 1)[0].astype(np.float64)
    other = protos.copy()  # a different object: the full (A, B) path, no symmetry shortcut
    upper = np.triu_indices(num, 1)
    t_sym = median_time(lambda p: dtw.pairwise(p, p), [protos], budget, min_calls=3)
    t_full = median_time(lambda p: dtw.pairwise(p, other), [protos], budget, min_calls=3)
    t_dtai = median_time(
        lambda p: dtw_ndim.distance_matrix_fast(p, parallel=True), [protos], budget, min_calls=3
    )
    ours_m = dtw.pairwise(protos, protos)
    dtai_m = dtw_ndim.distance_matrix_fast(protos, parallel=True)
    full_m = dtw.pairwise(protos, other)
    rel = np.max(np.abs(ours_m[upper] - dtai_m[upper]) / np.maximum(dtai_m[upper], 1e-300))
    print("| call | time (ms) | dtai / this | pairs computed |")
    print("|---|---|---|---|")
    print(
        f"| dtaidistance distance_matrix_fast(parallel=True) | {t_dtai * 1e3:,.1f} | 1x | "
        f"{len(upper[0]):,} (upper triangle) |"
    )
    print(
        f"| ours pairwise(P, P) (same object: upper triangle) | {t_sym * 1e3:,.1f} | "
        f"{t_dtai / t_sym:,.1f}x | {len(upper[0]):,} |"
    )
    print(
        f"| ours pairwise(P, P.copy()) (full matrix) | {t_full * 1e3:,.1f} | "
        f"{t_dtai / t_full:,.1f}x | {num * num:,} |"
    )
    same = np.array_equal(ours_m, full_m)
    print(
        f"\nmax relative difference to dtaidistance on the upper triangle: {rel:.1e}; "
        f"symmetric shortcut equal to the full computation: {same}"
    )
    return t_sym, t_full, t_dtai


def bench_nearest_many(num, t, budget, seed):
    from dtaidistance import dtw_ndim

    print(f"\n## nearest_many: K = {num} queries against K = {num} prototypes, T = {t}")
    print("(the category distance between two agents' repertoires)\n")
    a32 = make_case(seed + 11, num, t, 1)[0]
    b32 = make_case(seed + 12, num, t, 1)[0]
    a, b = a32.astype(np.float64), b32.astype(np.float64)
    block = ((0, num), (num, 2 * num))

    def dtai_rows(x):
        m = dtw_ndim.distance_matrix_fast(np.concatenate((x, b)), block=block, parallel=True)
        rows = m[:num, num:]
        return rows.argmin(axis=1), rows.min(axis=1)

    t_ours = median_time(lambda x: dtw.nearest_many(x, b), [a], budget, min_calls=3)
    t_dtai = median_time(dtai_rows, [a], budget, min_calls=3)
    idx, dist = dtw.nearest_many(a, b)
    idx2, dist2 = dtai_rows(a)
    same = np.array_equal(idx, idx2) and np.allclose(dist, dist2, rtol=1e-9, atol=0.0)
    print("| call | time (ms) | dtai / this |")
    print("|---|---|---|")
    print(
        f"| dtaidistance distance_matrix_fast (block, parallel) + argmin | {t_dtai * 1e3:,.2f} | 1x |"
    )
    print(f"| ours nearest_many | {t_ours * 1e3:,.2f} | {t_dtai / t_ours:,.1f}x |")
    print(f"\nsame indices and distances: {same}")


COMPILE_SNIPPET = textwrap.dedent(
    """
    import json, sys, time
    t0 = time.perf_counter()
    import numpy as np
    sys.path.insert(0, {root!r})
    from imitation_env import dtw
    out = {{"import": time.perf_counter() - t0}}
    rng = np.random.default_rng(0)
    p = rng.random((20, 50, 3)); q = rng.random((50, 3))
    calls = [
        ("distance", lambda: dtw.distance(q, p[0])),
        ("nearest float64", lambda: dtw.nearest(q, p)),
        ("nearest float32", lambda: dtw.nearest(q, p.astype(np.float32))),
        ("nearest_many", lambda: dtw.nearest_many(p[:4], p)),
        ("pairwise", lambda: dtw.pairwise(p[:4], p)),
        ("pairwise same", lambda: dtw.pairwise(p, p)),
    ]
    for name, call in calls:
        t = time.perf_counter(); call(); out[name] = time.perf_counter() - t
    print(json.dumps(out))
    """
)


def bench_compile():
    import json

    print("\n## first-call cost: fresh process, empty numba cache, then a second process\n")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        code = COMPILE_SNIPPET.format(root=str(ROOT))
        runs = []
        for _ in range(2):
            t0 = time.perf_counter()
            proc = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            )
            wall = time.perf_counter() - t0
            runs.append((json.loads(proc.stdout.strip().splitlines()[-1]), wall))
    names = list(runs[0][0])
    print("| first call of | 1st process, cold cache (s) | 2nd process, cache on disk (s) |")
    print("|---|---|---|")
    for name in names:
        print(f"| {name} | {runs[0][0][name]:.2f} | {runs[1][0][name]:.3f} |")
    print(f"| whole process (wall) | {runs[0][1]:.2f} | {runs[1][1]:.2f} |")


def machine() -> None:
    import dtaidistance
    import numba
    import tslearn

    modules = [np, numba, dtaidistance, tslearn]
    if have_aeon():
        import aeon

        modules.append(aeon)
    print_machine(
        *modules,
        notes=(
            f"numba threads {numba.config.NUMBA_NUM_THREADS}, "
            f"threading layer {numba.config.THREADING_LAYER}",
        ),
    )  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: K in {10, 350}, T = 50")
    parser.add_argument("--seed", type=int, default=2003)
    parser.add_argument("--no-compile", action="store_true", help="skip the compile-cost section")
    args = parser.parse_args()

    if args.quick:
        sizes_t, sizes_k, num_queries, budget = (50,), (10, 350), 5, 0.05
    else:
        sizes_t, sizes_k, num_queries, budget = (50, 100), (10, 100, 350, 1000), 20, 0.5

    from dtaidistance import dtw as dtai_dtw

    if not dtai_dtw.try_import_c():
        sys.exit("dtaidistance's C library is not available: the comparison would be meaningless")

    machine()
    results, unrelated_rows = bench_nearest(sizes_t, sizes_k, num_queries, budget, args.seed)
    bench_pairwise(TARGET_K, TARGET_T, budget * 4, args.seed)
    if not args.quick:
        bench_nearest_many(TARGET_K, TARGET_T, budget * 4, args.seed)
    if not (args.quick or args.no_compile):
        bench_compile()

    print("\n## targets\n")
    if (TARGET_T, TARGET_K) in results:
        r = results[(TARGET_T, TARGET_K)]
        peers = {"dtaidistance batch": r["batch"]}
        if r["aeon"] is not None:
            peers["aeon"] = r["aeon"]
        name, fastest = min(peers.items(), key=lambda item: item[1])
        print(
            f"- nearest (defaults) at K = {TARGET_K}, T = {TARGET_T}, matched queries, >= "
            f"{TARGET_SPEEDUP:.0f}x the fastest peer ({name}; peers timed: {', '.join(peers)}): "
            f"{fastest / r['ours']:,.0f}x, {verdict(fastest / r['ours'], TARGET_SPEEDUP)}"
        )
        for t, k, a, _, c, e in unrelated_rows:
            if (t, k) == (TARGET_T, TARGET_K):
                fastest = min(x for x in (c, e) if x is not None)
                print(
                    f"- the same, unrelated queries, >= {TARGET_SPEEDUP_UNRELATED:.0f}x: "
                    f"{fastest / a:,.0f}x, {verdict(fastest / a, TARGET_SPEEDUP_UNRELATED)}"
                )
    for t in sizes_t:
        if (t, 1000) in results and (t, 100) in results:
            hi, lo = results[(t, 1000)], results[(t, 100)]
            for key, label in (
                ("ours", "float64, default"),
                ("ours32", "float32, default"),
                ("nocheck", "float64, check_finite=False"),
            ):
                ratio = hi[key] / lo[key]
                print(
                    f"- T = {t}, {label}: time at K = 1000 / time at K = 100 = {ratio:.2f} "
                    f"(target <= {TARGET_SCALING:.0f}): {verdict(ratio, TARGET_SCALING, False)}"
                )
    print_end()


if __name__ == "__main__":
    main()
