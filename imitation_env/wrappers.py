"""Action clipping, for users who prefer clipping to the environment's ``ValueError``.

The environment refuses an action outside its ``Box`` (see
:mod:`imitation_env.imitation_game_v0`). Learned policies with Gaussian heads produce
such actions routinely; these wrappers clip every finite action into the box first. NaN and infinite
components are still refused: clipping them would hide a broken policy.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper, BaseWrapper

__all__ = ["ClipAction", "ClipActionParallel", "clip_action"]


def clip_action(action: Any, low: np.ndarray, high: np.ndarray) -> Any:
    """Return ``action`` clipped into ``[low, high]`` (float32), or unchanged if it is None.

    Wrong shapes and non-finite values pass through unchanged for the environment to refuse.
    """
    if action is None:
        return None
    array = np.asarray(action)
    if array.shape != low.shape or array.dtype.kind not in "fiu" or not np.all(np.isfinite(array)):
        return action
    return np.clip(array.astype(np.float32), low, high)


class ClipAction(BaseWrapper):
    """AEC wrapper: clip every agent's action into its action space before stepping."""

    def step(self, action: Any) -> None:
        space = self.env.action_space(self.env.agent_selection)
        self.env.step(clip_action(action, space.low, space.high))


class ClipActionParallel(BaseParallelWrapper):
    """Parallel wrapper: clip every agent's action into its action space before stepping."""

    def step(self, actions: dict[str, Any]):
        clipped = {}
        for agent, action in actions.items():
            space = self.env.action_space(agent)
            clipped[agent] = clip_action(action, space.low, space.high)
        return self.env.step(clipped)
