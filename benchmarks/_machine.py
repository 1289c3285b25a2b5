"""What the benchmarks say about the machine they ran on (shared by every benchmark script)."""

from __future__ import annotations

import os
import platform
import statistics
import time
from pathlib import Path
from types import ModuleType

# The loop the yardstick times: fixed, pure Python, no allocation, so its time follows the
# interpreter's speed on this machine at this moment and nothing of the project.
YARDSTICK_LOOPS = 3_000_000


def cpu_model() -> str:
    """Return the CPU's model name from /proc/cpuinfo, or "unknown"."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def yardstick(repeats: int = 5) -> float:
    """Return the median CPU seconds of a fixed pure-Python loop (3 million multiply-adds).

    A shared virtual machine's own speed moves by more than a code change does (docs/PERFORMANCE.md
    gives the readings). Printed at the start and the end of every benchmark, it says
    roughly how fast the hour was, so that wall-clock readings of different hours can be compared;
    the ratios a benchmark measures within one run, contenders interleaved, need no such correction.
    """
    times = []
    for _ in range(repeats):
        start = time.process_time()
        x = 0.0
        for i in range(YARDSTICK_LOOPS):
            x = x * 0.5 + i
        times.append(time.process_time() - start)
    return statistics.median(times)


def print_machine(*modules: ModuleType, notes: tuple[str, ...] = ()) -> None:
    """Print a "## machine" section: CPU, logical CPUs, versions, notes, load and the yardstick."""
    print("## machine\n")
    print(f"- CPU: {cpu_model()}, {os.cpu_count()} logical CPUs")
    versions = ", ".join(f"{m.__name__} {m.__version__}" for m in modules)
    print(f"- Python {platform.python_version()}, {versions}")
    for note in notes:
        print(f"- {note}")
    print(
        f"- load average at start: {os.getloadavg()[0]:.2f} (above ~0.5 the wall-clock times "
        "include other people's work; the CPU times much less so)"
    )
    print(f"- {_yardstick_line()}")
    print()


def print_end() -> None:
    """Print the load average and the yardstick at the end of a benchmark (see :func:`yardstick`)."""
    print(f"\nload average at the end: {os.getloadavg()[0]:.2f}; {_yardstick_line()}")


def _yardstick_line() -> str:
    return (
        f"yardstick: {yardstick():.3f} s CPU for {YARDSTICK_LOOPS:,} pure-Python multiply-adds "
        "(median of 5: roughly how fast the machine is this hour)"
    )
