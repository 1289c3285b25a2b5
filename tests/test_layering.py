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


def test_the_command_line_imports_no_plotting_or_statistics_library() -> None:
    # every spawned sweep worker re-imports the command line (the driver's main module) and
    # draws nothing: matplotlib and scipy.stats cost it about a second of start-up each time
    code = (
        "import sys, baselines.cli\n"
        "print(' '.join(m for m in ('matplotlib', 'scipy.stats') if m in sys.modules))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == ""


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


# Private names a consumer may use: a process's hard exit (the standard library's documented
# ``os._exit``), and the benchmarks' own helper module, imported only by the scripts beside it.
PUBLIC_EXCEPTIONS = {"os._exit", "import _machine"}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_reads(source: str, consumer: bool) -> list[str]:
    """Every place ``source`` reaches into another module's or object's private names.

    A consumer (tests, examples, benchmarks, ``baselines``) reads no ``x._name`` of anything but
    ``self``/``cls``, neither directly nor through ``getattr``/``__dict__``, and imports no private
    name or module. Inside ``imitation_env`` (``consumer=False``) an object may read the privates
    of another of its class, but no module imports another's private names or reads
    ``module._name``.
    """
    tree = ast.parse(source)
    modules = {
        (alias.asname or alias.name).split(".")[0]
        for node in ast.walk(tree)
        if isinstance(node, ast.Import | ast.ImportFrom)
        for alias in node.names
    }
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            path = [*(node.module or "").split("."), *(alias.name for alias in node.names)]
            found += [f"{node.lineno}: import {name}" for name in path if _private(name)]
        elif isinstance(node, ast.Import):
            for alias in node.names:
                found += [
                    f"{node.lineno}: import {n}" for n in alias.name.split(".") if _private(n)
                ]
        elif isinstance(node, ast.Attribute) and _private(node.attr):
            owner = node.value
            if isinstance(owner, ast.Name) and owner.id in ("self", "cls"):
                continue
            if consumer or (isinstance(owner, ast.Name) and owner.id in modules):
                found.append(f"{node.lineno}: {ast.unparse(owner)}.{node.attr}")
        elif consumer and isinstance(node, ast.Call):
            strings = [a.value for a in node.args[1:2] if isinstance(a, ast.Constant)]
            target = node.func
            by_name = isinstance(target, ast.Name) and target.id in ("getattr", "hasattr")
            dict_get = (
                isinstance(target, ast.Attribute)
                and target.attr == "get"
                and isinstance(target.value, ast.Attribute)
                and target.value.attr == "__dict__"
            )
            if dict_get:
                strings = [a.value for a in node.args[:1] if isinstance(a, ast.Constant)]
            first = node.args[0] if node.args else None
            owner_is_self = isinstance(first, ast.Name) and first.id in ("self", "cls")
            if (by_name and not owner_is_self) or dict_get:
                found += [
                    f"{node.lineno}: {ast.unparse(node)}"
                    for s in strings
                    if isinstance(s, str) and _private(s)
                ]
    return [place for place in found if place.split(": ", 1)[1] not in PUBLIC_EXCEPTIONS]


@pytest.mark.parametrize(
    ("source", "consumer", "expected"),
    [
        ("arm._d_min", True, ["1: arm._d_min"]),
        ("b = body_module._perturb", True, ["1: body_module._perturb"]),
        ("from imitation_env.robot import Arm, _elevation_bounds", True,
         ["1: import _elevation_bounds"]),
        ("has = getattr(env, '_has_reset', None)", True,
         ["1: getattr(env, '_has_reset', None)"]),
        ("x = raw.__dict__.get('_cumulative_rewards')", True,
         ["1: raw.__dict__.get('_cumulative_rewards')"]),
        ("import imitation_env._x as y", True, ["1: import _x"]),
        ("self._rng = rng\nold = getattr(self, '_actions', None)", True, []),
        ("os._exit(3)\nfrom _machine import print_machine", True, []),
        ("camera = observer._camera", False, []),
        ("from imitation_env import robot\nrobot._record(g)", False, ["2: robot._record"]),
        ("from imitation_env.robot import _record", False, ["1: import _record"]),
        ("x = env.unwrapped.__dict__", True, []),
    ],
)  # fmt: skip
def test_the_private_check_sees_every_way_in(source: str, consumer: bool, expected: list[str]):
    assert private_reads(source, consumer) == expected


# The test that pins the PettingZoo internals the environment's one adapter relies on reads them,
# by design: it exists so that a change of them fails there.
PINS_PRIVATES = {"tests/test_pettingzoo_adapter.py"}


def test_nothing_reads_another_modules_privates() -> None:
    """Consumers and tests use public names only; the environment's modules too, between them."""
    offenders = [
        f"{path.relative_to(ROOT)}:{place}"
        for folder in ("imitation_env", "baselines", "examples", "benchmarks", "tests")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if str(path.relative_to(ROOT)) not in PINS_PRIVATES
        for place in private_reads(path.read_text(encoding="utf-8"), folder != "imitation_env")
    ]
    assert offenders == []


def _design_rows() -> list[str]:
    """The paths in the first column of the table of docs/DESIGN.md, in order."""
    text = (ROOT / "docs" / "DESIGN.md").read_text(encoding="utf-8")
    return re.findall(r"^\| `([^`]+)` \|", text, flags=re.MULTILINE)


def test_the_design_table_names_every_module_and_subpackage() -> None:
    rows = _design_rows()
    package = ROOT / "imitation_env"
    tree = [
        f"imitation_env/{path.name}" + ("/" if path.is_dir() else "")
        for path in sorted(package.iterdir())
        if (path.suffix == ".py" and path.name != "__init__.py")
        or (path.is_dir() and (path / "__init__.py").exists())
    ]
    baselines = [f"baselines/{layer}/" for layer in LAYERS[:-1]] + ["baselines/cli.py"]
    assert sorted(rows) == sorted([*tree, *baselines])
    assert [row for row in rows if row.startswith("baselines/")] == baselines  # layer order


def test_imitation_env_modules_import_only_the_rows_above_them() -> None:
    """Data flows down the design table (docs/DESIGN.md): a module imports only modules listed above it."""
    order = [row.removesuffix("/").removesuffix(".py").replace("/", ".") for row in _design_rows()]
    order = [name for name in order if name.startswith("imitation_env.")]
    offenders = []
    for position, name in enumerate(order):
        path = ROOT / (name.replace(".", "/") + ".py")
        files = sorted(path.with_suffix("").rglob("*.py")) if not path.exists() else [path]
        above = set(order[:position])
        for file in files:
            for imported in _imports(file):
                inside = [m for m in order if imported == m or imported.startswith(m + ".")]
                if inside and inside[0] != name and inside[0] not in above:
                    offenders.append(f"{file.relative_to(ROOT)} imports {imported}")
    assert offenders == []


# Written in two halves so that this file does not match itself.
OUTSIDE = re.compile(
    "(?:" + r"\.\./" + "shared" + "|(?<![\\w.])/" + "work/" + r"|\bissues? ?#?\d" + ")",
    re.IGNORECASE,
)
SHIPPED = ("*.py", "*.md", "*.toml", "*.yaml", "*.yml", "*.json", "*.cfg", "*.txt", "run")


def test_the_repository_stands_alone() -> None:
    """No shipped file points outside the repository: no sibling folder, no machine path, no tracker."""
    skip = {".git", ".venv", ".venv-agilerl", "results", "build", "dist", "node_modules", "site"}
    offenders = [
        f"{path.relative_to(ROOT)}:{number}"
        for pattern in SHIPPED
        for path in sorted(ROOT.rglob(pattern))
        if not skip.intersection(path.relative_to(ROOT).parts)
        and not any(part.startswith(".") and part != ".ci" for part in path.relative_to(ROOT).parts)
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if OUTSIDE.search(line)
    ]
    assert offenders == []


@pytest.mark.parametrize(
    ("line", "found"),
    [
        ("see ../" + "shared/DESIGN.md", True),
        ("/" + "work/venvs/aeon/lib/python3.11/site-packages/x.py:564: Warning", True),
        ("fixed in iss" + "ue 4", True),
        ("as Iss" + "ue #12 asks", True),
        ("a known issue of numpy", False),
        ("results/quick/summary.json", False),
        ("the network/work/ split", False),
    ],
)
def test_the_outside_pattern(line: str, found: bool) -> None:
    assert bool(OUTSIDE.search(line)) is found
