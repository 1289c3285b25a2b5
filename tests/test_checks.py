"""The argument checks every layer shares: what passes, what is refused, and the messages."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from imitation_env import checks


@pytest.mark.parametrize("value", [0, 7, np.int8(3), np.uint64(9)])
def test_integer_accepts_integral_types(value):
    result = checks.integer("n", value, 0)
    assert result == int(value)
    assert type(result) is int


@pytest.mark.parametrize("value", [True, np.bool_(False), 1.0, "1", None])
def test_integer_refuses_bools_and_non_integers(value):
    with pytest.raises(TypeError, match="n must be an integer"):
        checks.integer("n", value)


def test_integer_range_names_the_argument_and_the_bounds():
    with pytest.raises(ValueError, match=r"num_agents must be in \[2, 5\], got 6"):
        checks.integer("num_agents", 6, 2, 5)
    with pytest.raises(ValueError, match="seed must be >= 0, got -1"):
        checks.integer("seed", -1, 0)
    with pytest.raises(ValueError, match="k must be <= 3"):
        checks.integer("k", 4, None, 3)


def test_boolean_is_strict():
    assert checks.boolean("flag", np.bool_(True)) is True
    for value in (0, 1, "True", None):
        with pytest.raises(TypeError, match="flag must be a bool"):
            checks.boolean("flag", value)


def test_choice_lists_the_choices():
    assert checks.choice("mode", "a", ("a", "b")) == "a"
    with pytest.raises(ValueError, match=r"mode must be one of \('a', 'b'\), got 'c'"):
        checks.choice("mode", "c", ("a", "b"))
    with pytest.raises(ValueError, match="mode must be one of"):
        checks.choice("mode", 1, ("a", "b"))


def test_number_types_finiteness_and_ranges():
    assert checks.number("x", np.float32(0.5), 0.0, 1.0) == 0.5
    assert type(checks.number("x", 3)) is float
    with pytest.raises(TypeError, match="x must be a number"):
        checks.number("x", True)
    with pytest.raises(ValueError, match="x must be a finite number"):
        checks.number("x", math.nan)
    with pytest.raises(ValueError, match="x must be a finite number"):
        checks.number("x", math.inf)
    assert checks.number("x", math.inf, 0.0, finite=False) == math.inf
    with pytest.raises(ValueError, match="x must be a finite number"):
        checks.number("x", math.nan, finite=False)
    with pytest.raises(ValueError, match=r"rate must be in \(0.0, 1.0\], got 0.0"):
        checks.number("rate", 0.0, 0.0, 1.0, low_open=True)
    with pytest.raises(ValueError, match="noise must be >= 0"):
        checks.number("noise", -0.1, 0)


def test_predicates_follow_the_same_rule():
    assert checks.is_integer(np.int64(1))
    assert not checks.is_integer(True)
    assert checks.is_number(np.float16(1))
    assert not checks.is_number(np.bool_(True))


# -- no hand-written type checks elsewhere ------------------------------------------------------

ROOT = Path(__file__).resolve().parent.parent
# The names of a hand-written scalar type test: isinstance(x, <one of these>), alone, in a tuple or
# in a union (int | np.integer), is what checks.integer/boolean/number say once for everyone.
SCALAR_TYPES = {
    "bool", "int", "float", "np.bool_", "np.integer", "np.floating", "np.number",
    "numbers.Integral", "numbers.Real", "numbers.Number",
}  # fmt: skip
# Where such a test is not an argument check but a dispatch on the value's type, by module and
# enclosing function. Each entry says why; an entry that no longer matches anything fails too.
TYPE_DISPATCH = {
    # SB3's VecEnv indices are one integer or an iterable of them: the two shapes, not a check
    ("imitation_env/sb3.py", "ActingSeatsVecEnv._get_indices"): "one index or many",
    # rows written to CSV: a float by repr (every digit), other values as they are
    ("baselines/reproduction/runner.py", "write_rows"): "formatting by type",
    # report cells and sort keys by the value's type (floats rounded, bools before numbers)
    ("baselines/sweep/report.py", "_text"): "formatting by type",
    ("baselines/sweep/report.py", "_sort_key"): "ordering by type",
    ("baselines/sweep/report.py", "write_report"): "an empty CSV cell for a NaN",
    # which values the store keeps as JSON scalars (a float only when finite)
    ("baselines/sweep/store.py", "_scalar"): "which values JSON stores",
    ("baselines/sweep/store.py", "_finite"): "non-finite floats stored as null",
}


def scalar_type_tests(source: str) -> list[tuple[str, str]]:
    """Return ``(enclosing function, test)`` of every ``isinstance`` against a scalar type in
    ``source`` (module level: ``"<module>"``)."""
    found: list[tuple[str, str]] = []

    def types_of(node: ast.expr) -> set[str]:
        if isinstance(node, ast.Tuple):
            return set().union(*(types_of(e) for e in node.elts))
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.BitOr):
            return types_of(node.left) | types_of(node.right)
        return {ast.unparse(node)}

    def visit(node: ast.AST, scope: list[str]) -> None:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            scope = [*scope, node.name]
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "isinstance"
            and len(node.args) == 2
            and types_of(node.args[1]) & SCALAR_TYPES
        ):
            found.append((".".join(scope) or "<module>", ast.unparse(node)))
        for child in ast.iter_child_nodes(node):
            visit(child, scope)

    visit(ast.parse(source), [])
    return found


def test_the_type_check_scan_sees_a_hand_written_check():
    source = (
        "class A:\n"
        "    def __init__(self, n, flag, x):\n"
        "        if isinstance(n, bool) or not isinstance(n, int | np.integer):\n"
        "            raise TypeError(n)\n"
        "        assert isinstance(flag, (bool, np.bool_)) and isinstance(x, numbers.Real)\n"
        "        ok = isinstance(x, np.ndarray) and isinstance(x, str)\n"
    )
    assert scalar_type_tests(source) == [
        ("A.__init__", "isinstance(n, bool)"),
        ("A.__init__", "isinstance(n, int | np.integer)"),
        ("A.__init__", "isinstance(flag, (bool, np.bool_))"),
        ("A.__init__", "isinstance(x, numbers.Real)"),
    ]


def test_argument_checks_are_the_shared_ones():
    """No module but checks.py tests a value for int, bool or float by hand: an argument check
    calls checks.integer / boolean / number (one rule, one message); the dispatches on a value's
    type are listed in TYPE_DISPATCH."""
    found = {}
    for folder in ("imitation_env", "baselines"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            name = str(path.relative_to(ROOT))
            if name == "imitation_env/checks.py":
                continue
            for scope, test in scalar_type_tests(path.read_text(encoding="utf-8")):
                found.setdefault((name, scope), []).append(test)
    unlisted = {place: tests for place, tests in found.items() if place not in TYPE_DISPATCH}
    assert unlisted == {}, "use imitation_env.checks, or list a type dispatch in TYPE_DISPATCH"
    stale = sorted(set(TYPE_DISPATCH) - set(found))
    assert stale == [], "TYPE_DISPATCH lists places that no longer test a type"


def test_a_rotation_is_a_finite_proper_orthonormal_three_by_three():
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    checked = checks.rotation("R", turn.tolist())
    assert checked.dtype == np.float64
    assert np.array_equal(checked, turn)
    assert not checked.flags.writeable
    rounded = turn + checks.ORTHONORMAL_TOLERANCE / 10  # rounding, not a shear
    assert np.array_equal(checks.rotation("R", rounded), rounded)
    for value, match in [
        (np.diag([1.0, 1.0, -1.0]), "R must be a proper rotation"),
        (2 * np.eye(3), "R must be orthonormal"),
        (turn + 1e-6, "R must be orthonormal"),
        (np.eye(2), r"R must be a finite array of shape \(3, 3\)"),
        (np.full((3, 3), np.nan), r"R must be a finite array of shape \(3, 3\)"),
        ("eye", r"R must be a numeric array of shape \(3, 3\)"),
    ]:
        with pytest.raises(ValueError, match=match):
            checks.rotation("R", value)


def test_a_vector_is_a_finite_triple():
    checked = checks.vector3("t", [1, 2, 3])
    assert checked.dtype == np.float64
    assert checked.tolist() == [1.0, 2.0, 3.0]
    assert not checked.flags.writeable
    for value, match in [
        (np.zeros(2), r"t must be a finite array of shape \(3,\)"),
        ([0.0, np.inf, 0.0], r"t must be a finite array of shape \(3,\)"),
        (["a", "b", "c"], r"t must be a numeric array of shape \(3,\)"),
    ]:
        with pytest.raises(ValueError, match=match):
            checks.vector3("t", value)
