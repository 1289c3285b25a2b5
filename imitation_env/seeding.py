"""How one random stream seeds another: the one rule every stream of the project follows.

A child stream is ``numpy.random.default_rng(child_seed(parent))``: one draw of an integer in
``[0, 2**63)`` from the parent Generator. The environment seeds each agent's body this way at
``reset``, so do the policies and wrappers that need a stream of their own; seeds derived from a
name instead of a parent stream (a run of an experiment) use :class:`numpy.random.SeedSequence`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["child_seed"]


def child_seed(rng: np.random.Generator) -> int:
    """Return a seed for a child stream: one integer in ``[0, 2**63)`` drawn from ``rng``."""
    return int(rng.integers(2**63))
