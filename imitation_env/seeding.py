"""How one random stream seeds another: the one rule every stream of the project follows.

The rule:

* **From a stream:** a child stream is ``numpy.random.default_rng(child_seed(parent))``, one draw
  of an integer in ``[0, 2**63)`` from the parent Generator. The environment seeds each agent's
  body this way at ``reset``, and the policies and wrappers that need a stream of their own do too.
* **From a name:** streams derived from a seed and a name rather than from a parent stream (one
  run of one experiment; a measure's own stream beside the game that the same seed seeds) are
  :func:`named_stream`, a :class:`numpy.random.SeedSequence` of the seed with the name as its
  ``spawn_key``.

Why this draw and not ``SeedSequence.spawn`` or ``Generator.spawn``: a drawn child seed is a
function of the parent's state alone (the same state gives the same child, however the parent was
made or restored, e.g. a Gymnasium ``np_random`` set from a saved state), while a spawned child
depends on the parent's seed sequence and on how many children it spawned before. And every seeded
result of the environment and of its reference agents was produced with this draw: another
derivation would change them all. ``tests/test_seeding.py`` scans the source tree so that no module
draws a child seed by hand (a copy of the rule can drift: another bound, another integer type).

**In compiled code:** a game's stream is numpy's PCG64 ``Generator``. Code that steps many games in
one numba loop (the vector env) draws the game's uniform doubles with :func:`pcg64_random_into` from
the same 128-bit state, moved between a Generator and a row of a uint64 array by
:func:`pcg64_state` and :func:`set_pcg64_state`: the same values as ``Generator.random``, bit for
bit, and ``Generator.integers(m)`` for small ``m`` (:func:`pcg64_integer_below`; the intents) as
well (``tests/test_seeding.py``).
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = [
    "PCG64_WORDS",
    "child_seed",
    "named_stream",
    "pcg64_integer_below",
    "pcg64_next_uint32",
    "pcg64_next_uint64",
    "pcg64_random_into",
    "pcg64_state",
    "set_pcg64_state",
]


def child_seed(rng: np.random.Generator) -> int:
    """Return a seed for a child stream: one integer in ``[0, 2**63)`` drawn from ``rng``."""
    return int(rng.integers(2**63))


def named_stream(seed: int, name: int) -> np.random.Generator:
    """Return the stream named ``name`` (an integer key) of ``seed``: never ``default_rng(seed)``.

    ``default_rng(SeedSequence(seed, spawn_key=(name,)))``; the game seeded by ``seed`` draws from
    ``default_rng(seed)``, so a named stream shares no draw with it, nor with another name's.
    """
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(name),)))


# -- the game's stream in compiled code ----------------------------------------------------------
#
# A game's stream is numpy's PCG64 Generator, and during an episode it only draws uniform doubles
# (``Generator.random``). Compiled code that steps many games at once (the vector env) draws them
# with the kernels below from the same 128-bit state, so its draws are numpy's, bit for bit; the
# state moves between a Generator and a row of a uint64 array with :func:`pcg64_state` and
# :func:`set_pcg64_state`.

PCG64_WORDS = 6
"""A PCG64 state as a row of uint64: ``[state high, state low, increment high, increment low,
has_uint32, uinteger]`` (the last two: numpy's buffered upper half of a 64-bit output, which its
32-bit draws use)."""

_MASK64 = (1 << 64) - 1
_U32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
# numpy's PCG64 multiplier (PCG's default 128-bit multiplier), as two 64-bit halves
_MULTIPLIER_HIGH = np.uint64(2549297995355413924)
_MULTIPLIER_LOW = np.uint64(4865540595714422341)
_DOUBLE_SHIFT = np.uint64(11)
_DOUBLE_UNIT = 1.0 / 9007199254740992.0  # 2**-53


@intrinsic
def _multiply_high(typingctx, a, b):
    # The high 64 bits of the 128-bit product of two uint64: one 64 x 64 -> 128-bit multiply,
    # which numba's integers cannot spell (the same bits as four 32-bit products, in one
    # instruction instead of about a dozen).
    if a != types.uint64 or b != types.uint64:
        return None

    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


# The draws are inlined into their callers (inline="always"): a call per draw would count the
# references of its state row, two atomic operations, for a few multiplications.


@numba.njit(cache=True, inline="always")
def _pcg64_step(high, low, increment_high, increment_low):
    # numpy's PCG64 step of the 128-bit state (high, low): the LCG, then XSL-RR. Returns the new
    # (high, low) and the 64-bit output.
    # state = state * multiplier + increment (mod 2**128)
    new_low = low * _MULTIPLIER_LOW
    new_high = (
        _multiply_high(low, _MULTIPLIER_LOW) + low * _MULTIPLIER_HIGH + high * _MULTIPLIER_LOW
    )
    low = new_low + increment_low
    high = new_high + increment_high + (np.uint64(1) if low < new_low else np.uint64(0))
    value = high ^ low
    rotation = high >> np.uint64(58)
    return high, low, (value >> rotation) | (value << ((np.uint64(64) - rotation) & np.uint64(63)))


@numba.njit(cache=True, inline="always")
def pcg64_next_uint64(state):
    """Kernel: advance a PCG64 ``state`` row (:data:`PCG64_WORDS` uint64, in place) and return
    its next 64-bit output, as numpy's ``PCG64`` does (the 128-bit LCG step, then XSL-RR)."""
    state[0], state[1], value = _pcg64_step(state[0], state[1], state[2], state[3])
    return value


@numba.njit(cache=True, inline="always")
def pcg64_random_into(state, out):
    """Kernel: fill ``out`` (float64) with ``Generator.random(len(out))``'s values from ``state``.

    Each value is ``(next_uint64 >> 11) * 2**-53``, numpy's double of a 64-bit output.
    """
    # The state in locals, written back once: through the row, each draw would wait for the
    # last one's stores (numba cannot tell that ``out`` and ``state`` never overlap).
    high, low = state[0], state[1]
    increment_high, increment_low = state[2], state[3]
    for i in range(out.shape[0]):
        high, low, value = _pcg64_step(high, low, increment_high, increment_low)
        out[i] = np.float64(value >> _DOUBLE_SHIFT) * _DOUBLE_UNIT
    state[0], state[1] = high, low


@numba.njit(cache=True)
def pcg64_next_uint32(state):
    """Kernel: the next 32-bit output of ``state``, as numpy's PCG64 gives it: the buffered upper
    half of the last 64-bit output if there is one, else the lower half of a new one (whose upper
    half is buffered)."""
    if state[4] != 0:
        state[4] = np.uint64(0)
        return state[5]
    value = pcg64_next_uint64(state)
    state[4] = np.uint64(1)
    state[5] = value >> _S32
    return value & _U32


@numba.njit(cache=True)
def pcg64_integer_below(state, bound):
    """Kernel: ``Generator.integers(bound)`` (int64) for ``1 <= bound < 2**32``, from ``state``.

    numpy's method for a range that fits in 32 bits: Lemire's multiply-and-reject over buffered
    32-bit outputs; ``bound == 1`` draws nothing.
    """
    if bound <= 1:
        return 0
    excluded = np.uint64(bound)
    product = pcg64_next_uint32(state) * excluded
    leftover = product & _U32
    if leftover < excluded:
        threshold = (_U32 - (excluded - np.uint64(1))) % excluded
        while leftover < threshold:
            product = pcg64_next_uint32(state) * excluded
            leftover = product & _U32
    return np.int64(product >> _S32)


def pcg64_state(rng: np.random.Generator, out: np.ndarray) -> None:
    """Write the PCG64 state of ``rng`` into ``out`` (uint64 (:data:`PCG64_WORDS`,)).

    ``ValueError`` unless ``rng``'s bit generator is a ``PCG64``.
    """
    state = rng.bit_generator.state
    if state.get("bit_generator") != "PCG64":
        raise ValueError(f"need a PCG64 Generator, got {state.get('bit_generator')!r}")
    value, increment = state["state"]["state"], state["state"]["inc"]
    out[0], out[1] = value >> 64, value & _MASK64
    out[2], out[3] = increment >> 64, increment & _MASK64
    out[4], out[5] = state["has_uint32"], state["uinteger"]


def set_pcg64_state(rng: np.random.Generator, words: np.ndarray) -> None:
    """Set the PCG64 state of ``rng`` (a PCG64 Generator) to ``words``, a row written by
    :func:`pcg64_state` and advanced by the kernels."""
    high, low, increment_high, increment_low, has_uint32, uinteger = (int(w) for w in words)
    rng.bit_generator.state = {
        "bit_generator": "PCG64",
        "state": {"state": (high << 64) | low, "inc": (increment_high << 64) | increment_low},
        "has_uint32": has_uint32,
        "uinteger": uinteger,
    }
