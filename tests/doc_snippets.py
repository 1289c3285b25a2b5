"""What the snippet tests share: the code blocks of a Markdown file, and running one as a user would.

Used by ``test_docs_snippets.py`` (every block of README.md and docs/) and ``test_marl_agilerl.py``
(the AgileRL block of docs/MARL.md, in a virtual environment of its own).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SLOW_MARK = "<!-- snippet: slow -->"
PYTHON_FENCE = re.compile(r"^```python[ \t]*\n(.*?)^```[ \t]*$", re.DOTALL | re.MULTILINE)


def markdown_blocks(
    path: Path, fence: re.Pattern[str] = PYTHON_FENCE
) -> list[tuple[int, str, bool]]:
    """Return the blocks of one Markdown file: (line of the fence, code, marked slow)."""
    text = path.read_text(encoding="utf-8")
    blocks = []
    for match in fence.finditer(text):
        line = text.count("\n", 0, match.start()) + 1
        before = text[: match.start()].rstrip().splitlines()
        slow = bool(before) and before[-1].strip() == SLOW_MARK
        blocks.append((line, match.group(1), slow))
    return blocks


def run_python(code: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter from the repository root; return the finished process."""
    environment = dict(os.environ)
    # The checkout under test wins over any installed copy of the project.
    environment["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT), *filter(None, [environment.get("PYTHONPATH")])]
    )
    environment.setdefault("MPLBACKEND", "Agg")
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env=environment,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
