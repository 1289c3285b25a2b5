"""The one rule for child streams (``imitation_env.seeding``), and a scan that keeps it the only one.

A stream seeds a child stream with ``child_seed``; nothing else in the source tree draws a seed from a
stream by hand (``rng.integers(2**63)``, ``default_rng(rng.integers(...))``), since a second,
slightly different rule would give different results for the same seed.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from imitation_env.seeding import (
    PCG64_WORDS,
    child_seed,
    named_stream,
    pcg64_integer_below,
    pcg64_random_into,
    pcg64_state,
    set_pcg64_state,
)

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("imitation_env", "baselines", "examples", "benchmarks", "tests")
# The rule's module, and this file (its reference draw and the scan's examples).
EXEMPT = (ROOT / "imitation_env" / "seeding.py", Path(__file__).resolve())
# What makes a stream: a seed given to any of these is a stream's seed.
SEEDED = {"default_rng", "SeedSequence", "PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64",
          "Generator", "RandomState", "seed"}  # fmt: skip
# What a stream draws: one of these inside a seed is a seed drawn from a stream.
DRAWS = {"integers", "random", "randint", "choice", "uniform", "bytes", "getrandbits"}


def test_child_seed_is_one_draw_below_2_to_the_63() -> None:
    # The value every documented result was produced with: one integers(2**63) draw.
    for seed in range(50):
        rng, twin = np.random.default_rng(seed), np.random.default_rng(seed)
        value = child_seed(rng)
        assert type(value) is int
        assert 0 <= value < 2**63
        assert value == int(twin.integers(2**63))
        assert rng.bit_generator.state == twin.bit_generator.state  # one draw, no more


def test_child_streams_differ_from_their_parent_and_from_each_other() -> None:
    parent = np.random.default_rng(7)
    first, second = (np.random.default_rng(child_seed(parent)) for _ in range(2))
    reference = np.random.default_rng(7).random(8)
    assert not np.array_equal(first.random(8), reference)
    assert not np.array_equal(first.random(8), second.random(8))


def _name(node: ast.expr) -> str:
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else ""


def _is_large_power_of_two(node: ast.expr) -> bool:
    """``2**k`` (k >= 31), ``2**k - 1`` or an integer literal >= 2**31: the bound of a seed draw."""
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Sub):
        return _is_large_power_of_two(node.left)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        base, exponent = node.left, node.right
        return (
            isinstance(base, ast.Constant)
            and base.value == 2
            and isinstance(exponent, ast.Constant)
            and isinstance(exponent.value, int)
            and exponent.value >= 31
        )
    return isinstance(node, ast.Constant) and type(node.value) is int and node.value >= 2**31


def hand_rolled_child_seeds(source: str) -> list[int]:
    """The lines of ``source`` that draw a seed from a stream without :func:`child_seed`."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Call):
            continue
        name = _name(node.func)
        if isinstance(node.func, ast.Attribute) and _name(node.func.value) in ("st", "strategies"):
            continue  # hypothesis's st.integers(...) draws test data, not a stream's seed
        arguments = [*node.args, *(keyword.value for keyword in node.keywords)]
        bounded_draw = name == "integers" and any(_is_large_power_of_two(a) for a in arguments)
        seeded_by_a_draw = name in SEEDED and any(
            isinstance(inner, ast.Call) and _name(inner.func) in DRAWS
            for argument in arguments
            for inner in ast.walk(argument)
        )
        if bounded_draw or seeded_by_a_draw:
            lines.append(node.lineno)
    return sorted(set(lines))


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("rng = np.random.default_rng(int(body.rng.integers(2**63)))", [1]),
        ("seed = int(rng.integers(0, 2**63 - 1))", [1]),
        ("seed = rng.integers(np.int64(0), 9223372036854775807)", [1]),
        ("g = np.random.Generator(np.random.PCG64(rng.integers(10)))", [1]),
        ("s = np.random.SeedSequence(rng.integers(5, size=4))", [1]),
        ("x = rng.integers(2**63)\ny = 1", [1]),
        ("rng = np.random.default_rng(child_seed(parent))", []),
        ("i = int(rng.integers(len(actions)))", []),
        ("seeds = st.integers(0, 2**32 - 1)", []),
        ("rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1,)))", []),
    ],
)
def test_the_scan_finds_hand_rolled_child_seeds(source: str, expected: list[int]) -> None:
    assert hand_rolled_child_seeds(source) == expected


def test_no_module_draws_a_child_seed_by_hand() -> None:
    """Every child seed in the source tree comes from ``child_seed`` (its own module aside)."""
    offenders = [
        f"{path.relative_to(ROOT)}:{line}"
        for folder in FOLDERS
        for path in sorted((ROOT / folder).rglob("*.py"))
        if path not in EXEMPT
        for line in hand_rolled_child_seeds(path.read_text(encoding="utf-8"))
    ]
    assert not offenders, f"draw child seeds with imitation_env.seeding.child_seed: {offenders}"


def test_a_named_stream_is_the_seeds_sequence_with_the_name_and_never_the_games_stream() -> None:
    drawn = named_stream(7, 0xEC5).random(8)
    reference = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(0xEC5,))).random(8)
    np.testing.assert_array_equal(drawn, reference)  # the streams every documented result used
    np.testing.assert_array_equal(named_stream(np.int64(7), 0xEC5).random(8), drawn)
    assert not np.array_equal(drawn, np.random.default_rng(7).random(8))  # the game's stream
    assert not np.array_equal(drawn, named_stream(7, 0x1A5).random(8))


def stream_names(source: str) -> list[int]:
    """The names given to ``named_stream`` in ``source``: literals, or module constants holding one."""
    tree = ast.parse(source)
    constants = {
        target.id: node.value.value
        for node in tree.body
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant)
        for target in node.targets
        if isinstance(target, ast.Name)
    }
    names = []
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Call)
            and _name(node.func) == "named_stream"
            and len(node.args) == 2
        ):
            name = node.args[1]
            if isinstance(name, ast.Constant):
                names.append(name.value)
            elif isinstance(name, ast.Name) and name.id in constants:
                names.append(constants[name.id])
            else:
                raise AssertionError(f"a stream name that is not a literal: line {node.lineno}")
    return names


def test_every_named_stream_of_the_source_tree_has_a_name_of_its_own() -> None:
    """Two purposes under one name would draw the same numbers from the same seed."""
    names = [
        name
        for folder in ("imitation_env", "baselines", "examples")
        for path in sorted((ROOT / folder).rglob("*.py"))
        for name in stream_names(path.read_text(encoding="utf-8"))
    ]
    assert len(names) >= 5, names  # the scan sees the calls
    assert len(names) == len(set(names)), sorted(names)


@pytest.mark.parametrize("seed", [0, 1, 7, 12345, 2**32 + 5, 2**63 - 1, 2**64 + 17])
def test_the_pcg64_kernel_draws_numpys_doubles(seed: int) -> None:
    # The vector env draws the game's doubles with this kernel from the Generator's state.
    rng = np.random.default_rng(seed)
    words = np.zeros(PCG64_WORDS, dtype=np.uint64)
    for length in (0, 1, 2, 36, 156, 1000):
        pcg64_state(rng, words)
        drawn = np.empty(length)
        pcg64_random_into(words, drawn)
        assert np.array_equal(drawn, rng.random(length))  # the same values, bit for bit
        copy = np.random.default_rng(0)
        set_pcg64_state(copy, words)
        assert copy.bit_generator.state == rng.bit_generator.state


def test_the_pcg64_kernel_keeps_the_buffered_half_and_follows_other_draws() -> None:
    rng = np.random.default_rng(3)
    rng.integers(0, 2**32, dtype=np.uint32)  # a 32-bit draw leaves a buffered half
    rng.standard_normal(5)
    words = np.zeros(PCG64_WORDS, dtype=np.uint64)
    pcg64_state(rng, words)
    twin = np.random.default_rng(0)
    twin.bit_generator.state = rng.bit_generator.state
    drawn = np.empty(10)
    pcg64_random_into(words, drawn)
    assert np.array_equal(drawn, twin.random(10))
    set_pcg64_state(rng, words)
    assert rng.bit_generator.state == twin.bit_generator.state
    assert rng.integers(0, 2**32, dtype=np.uint32) == twin.integers(0, 2**32, dtype=np.uint32)


def test_the_pcg64_state_needs_a_pcg64_generator() -> None:
    with pytest.raises(ValueError, match="PCG64"):
        pcg64_state(np.random.Generator(np.random.MT19937(0)), np.zeros(PCG64_WORDS, np.uint64))


@pytest.mark.parametrize("seed", [0, 3, 99, 2**40 + 1])
def test_the_bounded_integer_kernel_draws_numpys_integers(seed: int) -> None:
    # Generator.integers(m) for the intents: 32-bit outputs, buffered halves, Lemire's rejection
    # (a bound just above 2**31 rejects often), mixed with doubles that leave the buffer alone.
    rng = np.random.default_rng(seed)
    words = np.zeros(PCG64_WORDS, dtype=np.uint64)
    pcg64_state(rng, words)
    for bound in (1, 2, 3, 5, 16, 1000, 1024, 2**31 + 1, 2**32 - 1):
        for _ in range(5):
            assert pcg64_integer_below(words, bound) == rng.integers(bound)
        drawn = np.empty(3)
        pcg64_random_into(words, drawn)
        assert np.array_equal(drawn, rng.random(3))
    copy = np.random.default_rng(0)
    set_pcg64_state(copy, words)
    assert copy.bit_generator.state == rng.bit_generator.state
