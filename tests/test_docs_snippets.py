"""Every ```python block of README.md and docs/*.md runs, as a user would run it, from the repo root.

Each block runs alone in a fresh interpreter (a block must not rely on another one). A block that
imports an optional library which is not installed is skipped, naming the library. A block that
takes more than a few seconds is marked by the line ``<!-- snippet: slow -->`` right before its
opening fence and runs in the slow tier.

Every ``imitation-game`` command of a ```bash block is parsed by the console script's parser (a
renamed or removed option fails here), and every ``sweep`` command validates its spec file with
``--dry-run`` (it plays nothing).
"""

from __future__ import annotations

import ast
import importlib.util
import re
import shlex
from pathlib import Path

import pytest
from doc_snippets import ROOT, SLOW_MARK, markdown_blocks, run_python

from baselines.cli import build_parser, main

DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
_SHELL = re.compile(r"^```(?:bash|sh|console)[ \t]*\n(.*?)^```[ \t]*$", re.DOTALL | re.MULTILINE)
_LOOP = re.compile(r"for (\w+) in ([^;]+); do")


def _snippets() -> list:
    params = []
    for path in DOCUMENTS:
        for line, code, slow in markdown_blocks(path):
            name = f"{path.relative_to(ROOT)}:{line}"
            marks = [pytest.mark.slow] if slow else []
            params.append(pytest.param(code, id=name, marks=marks))
    return params


def _commands(code: str) -> list[list[str]]:
    """The ``imitation-game`` command lines of a shell block as argument lists, loops unrolled."""
    commands = []
    loop: tuple[str, list[str]] | None = None
    for line in code.splitlines():
        if (match := _LOOP.search(line)) is not None:
            loop = (match.group(1), match.group(2).split())
        if line.strip() == "done":
            loop = None
        for part in line.split("&&"):
            words = shlex.split(part, comments=True)
            if not words or words[0] != "imitation-game":
                continue
            if loop is None:
                commands.append(words[1:])
            else:
                name, values = loop
                commands.extend([w.replace(f"${name}", v) for w in words[1:]] for v in values)
    return commands


def _documented_commands() -> list:
    params = []
    for path in DOCUMENTS:
        for line, code, _ in markdown_blocks(path, _SHELL):
            for argv in _commands(code):
                name = f"{path.relative_to(ROOT)}:{line}:{' '.join(argv[:2])}"
                params.append(pytest.param(argv, id=name))
    return params


def _missing_imports(code: str) -> list[str]:
    """The top-level modules that ``code`` imports and that cannot be found here."""
    modules = set()
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            modules.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            modules.add(node.module.split(".")[0])
    return sorted(m for m in modules if importlib.util.find_spec(m) is None)


def test_the_documents_have_snippets() -> None:
    # Guards the extraction itself: the README's usage section is python.
    assert len(markdown_blocks(ROOT / "README.md")) >= 2


def test_shell_commands_are_found_and_loops_unrolled() -> None:
    code = (
        "pip install x && imitation-game reproduce --quick  # a comment\n"
        "for s in a b; do\n  imitation-game sweep sweeps/$s.toml --out r/$s\ndone\n"
    )
    assert _commands(code) == [
        ["reproduce", "--quick"],
        ["sweep", "sweeps/a.toml", "--out", "r/a"],
        ["sweep", "sweeps/b.toml", "--out", "r/b"],
    ]
    assert len(_documented_commands()) >= 5


def test_the_slow_mark_is_read(tmp_path: Path) -> None:
    text = f"x\n\n{SLOW_MARK}\n```python\nprint(1)\n```\n\n```python\nprint(2)\n```\n"
    document = tmp_path / "probe.md"
    document.write_text(text, encoding="utf-8")
    assert [(line, code, slow) for line, code, slow in markdown_blocks(document)] == [
        (4, "print(1)\n", True),
        (8, "print(2)\n", False),
    ]


@pytest.mark.parametrize("code", _snippets())
def test_snippet_runs(code: str) -> None:
    missing = _missing_imports(code)
    if missing:
        pytest.skip(f"optional libraries not installed: {', '.join(missing)}")
    result = run_python(code)
    assert result.returncode == 0, f"snippet failed:\n{code}\n--- stderr ---\n{result.stderr}"


@pytest.mark.parametrize("argv", _documented_commands())
def test_documented_command_parses(argv: list[str], tmp_path: Path, monkeypatch) -> None:
    args = build_parser().parse_args(argv)
    if args.command == "sweep" and args.spec is not None:
        monkeypatch.chdir(ROOT)  # spec paths are relative to the repository's root
        out = argv.index("--out") + 1
        dry = [*argv[:out], str(tmp_path / "sweep"), *argv[out + 1 :], "--dry-run", "--no-progress"]
        assert main(dry) == 0
