"""The packages' layering: every subpackage imports alone, and no import runs back up a layer.

``imitation_env`` never imports ``baselines``. Inside ``baselines`` the layers are, lowest first,
agents -> sweep -> reproduction -> rl -> cli: a module imports only from its own layer or from
lower ones. The check reads every ``import`` statement of every module (also those inside
functions), so a lazy import cannot hide a cycle.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAYERS = ["agents", "sweep", "reproduction", "rl", "cli"]
SUBPACKAGES = ["imitation_env", *(f"baselines.{layer}" for layer in LAYERS)]


def _imports(path: Path) -> set[str]:
    """The absolute module names that the file at ``path`` imports, anywhere in it."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise AssertionError(f"{path}: relative import; the project imports absolutely")
            names.add(node.module or "")
    return names


def _layer(module: str) -> str | None:
    """The layer of a ``baselines`` module name, or None for any other module."""
    parts = module.split(".")
    if parts[0] != "baselines" or len(parts) < 2:
        return None
    return parts[1]


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_each_subpackage_imports_alone_in_a_fresh_interpreter(name: str) -> None:
    result = subprocess.run(
        [sys.executable, "-c", f"import {name}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr


def test_the_layers_list_every_subpackage() -> None:
    found = {
        p.stem if p.suffix == ".py" else p.name
        for p in (ROOT / "baselines").iterdir()
        if p.suffix == ".py" or (p / "__init__.py").exists()
    }
    found.discard("__init__")
    assert found == set(LAYERS)


@pytest.mark.parametrize("package", ["imitation_env", "baselines"])
def test_each_package_ships_its_type_hints(package: str) -> None:
    assert (ROOT / package / "py.typed").is_file()


def test_imitation_env_never_imports_baselines() -> None:
    offenders = {
        str(path.relative_to(ROOT)): sorted(m for m in _imports(path) if m.startswith("baselines"))
        for path in _modules("imitation_env")
    }
    assert {k: v for k, v in offenders.items() if v} == {}


def test_no_baselines_module_imports_a_higher_layer() -> None:
    offenders = {}
    for path in _modules("baselines"):
        own = _layer(".".join(path.relative_to(ROOT).with_suffix("").parts))
        if own is None:  # baselines/__init__.py imports nothing of its own
            assert not {m for m in _imports(path) if m.startswith("baselines")}
            continue
        higher = [
            m
            for m in _imports(path)
            if (layer := _layer(m)) is not None and LAYERS.index(layer) > LAYERS.index(own)
        ]
        if higher:
            offenders[str(path.relative_to(ROOT))] = sorted(higher)
    assert offenders == {}


def test_the_layering_check_sees_a_lazy_upward_import(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from baselines.cli import main\n    return main\n")
    assert "baselines.cli" in _imports(module)


def test_consumers_use_only_the_versioned_environment() -> None:
    """Outside ``imitation_env`` nothing imports the game's module, only ``imitation_game_v0``."""
    offenders = [
        str(path.relative_to(ROOT))
        for folder in ("baselines", "examples", "benchmarks", "tests")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if any(m.startswith("imitation_env.imitation_game.") for m in _imports(path))
    ]
    assert offenders == []


def test_consumers_do_not_read_the_games_internals() -> None:
    """The env's state is read through its public properties, never through its private game."""
    internals = re.compile(r"\b(?:unwrapped|raw|env|penv|raw_env\(\))\." + "game" + r"\b")
    offenders = [
        f"{path.relative_to(ROOT)}:{number}"
        for folder in ("baselines", "examples", "benchmarks", "tests")
        for path in sorted((ROOT / folder).rglob("*.py"))
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if internals.search(line)
    ]
    assert offenders == []
