"""PettingZoo's order checks for the AEC environment, at the cost of a few attribute reads.

This module is the one place where the environment depends on PettingZoo's internals; the test
``tests/test_pettingzoo_adapter.py`` pins every behaviour of PettingZoo it relies on, so that an
upgrade that changes them fails there, not quietly here.

:class:`OrderEnforcing` is PettingZoo's ``OrderEnforcingWrapper`` with the same checks and
errors, and two differences:

* the data the AEC loop reads at every step (``agents``, ``agent_selection``, the agents' dicts)
  are properties, and ``last`` asks the wrapped env once: PettingZoo's wrapper reaches each of
  them through two ``__getattr__`` calls (its order check, then the base wrapper's forward),
  which is most of what a step of its wrapper costs (``benchmarks/bench_env.py`` measures it);
* a refused ``reset`` leaves it as it was: PettingZoo's marks the env as reset before resetting
  it, so after a refused reset (a bad seed) the next ``step`` would reach an env never reset.

It must stay an ``OrderEnforcingWrapper``, and keep that class's two flags, ``_has_reset`` and
``_has_updated``: PettingZoo's ``agent_iter`` iterator asserts the class and reads and clears
``_has_updated`` at every step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

__all__ = ["OrderEnforcing"]


def _checked_read(name: str) -> property:
    """A read of the wrapped env's ``name`` with the order check of PettingZoo's ``__getattr__``."""

    def read(self: OrderEnforcing) -> Any:
        if not self._has_reset:
            raise AttributeError(f"{name} cannot be accessed before reset")
        return getattr(self.env, name)

    read.__name__ = name
    read.__doc__ = f"The wrapped env's ``{name}``; AttributeError before the first reset."
    return property(read)


class OrderEnforcing(OrderEnforcingWrapper):
    """PettingZoo's order-enforcing wrapper with the same checks (see the module docstring)."""

    _has_reset: bool
    _has_updated: bool

    agents = _checked_read("agents")
    agent_selection = _checked_read("agent_selection")
    rewards = _checked_read("rewards")
    terminations = _checked_read("terminations")
    truncations = _checked_read("truncations")
    infos = _checked_read("infos")

    def last(
        self, observe: bool = True
    ) -> tuple[dict[str, Any] | np.ndarray | None, float, bool, bool, dict[str, Any]]:
        """Return the acting agent's observation, cumulative reward, termination, truncation and
        info, as PettingZoo's ``last``; AttributeError before the first reset."""
        if not self._has_reset:
            raise AttributeError("agent_selection cannot be accessed before reset")
        return self.env.last(observe)

    @property
    def has_reset(self) -> bool:
        """Whether the env has been reset (successfully) at least once: before, PettingZoo's
        order checks refuse ``step``, ``observe``, ``render``, ``state`` and the agents' data."""
        return self._has_reset

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        has_reset, has_updated = self._has_reset, self._has_updated
        try:
            super().reset(seed=seed, options=options)
        except BaseException:
            self._has_reset, self._has_updated = has_reset, has_updated
            raise
