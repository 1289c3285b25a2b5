"""The argument checks every layer shares: what passes, what is refused, and the messages."""

from __future__ import annotations

import math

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
