"""How one random stream seeds another: the one rule every stream of the project follows.

The rule:

* **From a stream:** a child stream is ``numpy.random.default_rng(child_seed(parent))``, one draw
  of an integer in ``[0, 2**63)`` from the parent Generator. The environment seeds each agent's
  body this way at ``reset``, and the policies and wrappers that need a stream of their own do too.
* **From a name:** seeds derived from a name rather than a parent stream (one run of one
  experiment) use :class:`numpy.random.SeedSequence` with a ``spawn_key``.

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

__all__ = ["child_seed"]


def child_seed(rng: np.random.Generator) -> int:
    """Return a seed for a child stream: one integer in ``[0, 2**63)`` drawn from ``rng``."""
    return int(rng.integers(2**63))
