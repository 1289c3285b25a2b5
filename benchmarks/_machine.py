"""What the benchmarks say about the machine they ran on (shared by every benchmark script)."""

from __future__ import annotations

import os
import platform
from pathlib import Path
from types import ModuleType


def cpu_model() -> str:
    """Return the CPU's model name from /proc/cpuinfo, or "unknown"."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def print_machine(*modules: ModuleType, notes: tuple[str, ...] = ()) -> None:
    """Print a "## machine" section: CPU, logical CPUs, Python and the modules' versions, notes."""
    print("## machine\n")
    print(f"- CPU: {cpu_model()}, {os.cpu_count()} logical CPUs")
    versions = ", ".join(f"{m.__name__} {m.__version__}" for m in modules)
    print(f"- Python {platform.python_version()}, {versions}")
    for note in notes:
        print(f"- {note}")
    print()
