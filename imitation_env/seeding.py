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
"""

from __future__ import annotations

import numpy as np

__all__ = ["child_seed", "named_stream"]


def child_seed(rng: np.random.Generator) -> int:
    """Return a seed for a child stream: one integer in ``[0, 2**63)`` drawn from ``rng``."""
    return int(rng.integers(2**63))


def named_stream(seed: int, name: int) -> np.random.Generator:
    """Return the stream named ``name`` (an integer key) of ``seed``: never ``default_rng(seed)``.

    ``default_rng(SeedSequence(seed, spawn_key=(name,)))``; the game seeded by ``seed`` draws from
    ``default_rng(seed)``, so a named stream shares no draw with it, nor with another name's.
    """
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(name),)))
