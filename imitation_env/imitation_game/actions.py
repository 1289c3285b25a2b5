"""How the environment reads an action: the action box, and the checks of both action types.

``action_type="metres"``: the action must lie in :func:`action_bounds`' box; ``"normalized"``: a
finite action is clipped into ``[-1, 1]`` and mapped onto the box (:class:`~imitation_env.flat.
RoleCodec`). Either way a wrong shape, a dtype that is not real (bool, complex, object), NaN or
infinity raises ``ValueError`` naming the agent, the phase and the problem, before anything
changes. Every real dtype is accepted (float16 and longdouble included: they are read as float64).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from gymnasium import spaces

from imitation_env.flat import RoleCodec
from imitation_env.robot import Arm

__all__ = ["ActionReader", "action_bounds"]

# The dtypes the compiled checks read directly; any other real dtype is converted to float64 first.
_KERNEL_DTYPES = frozenset(
    np.dtype(t)
    for t in (
        np.float32, np.float64, np.int8, np.int16, np.int32, np.int64,
        np.uint8, np.uint16, np.uint32, np.uint64,
    )
)  # fmt: skip


@numba.njit(cache=True)
def _inside(action, low, high, out):
    # The action as float64 into out, and whether every component lies in [low, high] (NaN
    # compares False, so this also rejects NaN and infinities): one compiled call instead of
    # numpy's cast, comparisons and reduction.
    inside = True
    for i in range(action.shape[0]):
        value = np.float64(action[i])
        out[i] = value
        if not (low[i] <= value <= high[i]):
            inside = False
    return inside


def action_bounds(arm: Arm | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Return the action space's ``(low, high)``, float32 (7,): workspace box with the origin, verdict."""
    arm = Arm() if arm is None else arm
    low = np.minimum(arm.workspace_low, 0.0)
    high = np.maximum(arm.workspace_high, 0.0)
    return (
        np.concatenate([low, low, [-1.0]]).astype(np.float32),
        np.concatenate([high, high, [1.0]]).astype(np.float32),
    )


class ActionReader:
    """Reads an agent's action as the game's float64 (7,) action in metres, or refuses it.

    ``phase_of(agent)`` names the phase for error messages (only called when refusing).
    """

    def __init__(self, action_type: str, codec: RoleCodec, phase_of: Callable[[str], str]) -> None:
        self.metres_space = codec.env_action_space
        self.space: spaces.Box = (
            codec.action_space if action_type == "normalized" else self.metres_space
        )
        self._shape = self.metres_space.shape
        self._low = self.metres_space.low.astype(np.float64)
        self._high = self.metres_space.high.astype(np.float64)
        self._codec = codec
        self._phase_of = phase_of
        self.read: Callable[[str, Any], np.ndarray] = (
            self._normalized if action_type == "normalized" else self._metres
        )

    def _metres(self, agent: str, action: Any) -> np.ndarray:
        if (
            type(action) is np.ndarray
            and action.shape == self._shape
            and action.dtype in _KERNEL_DTYPES
        ):
            array = np.empty(self._shape)
            if _inside(action, self._low, self._high, array):
                return array
        return self._checked(agent, action)

    def _normalized(self, agent: str, action: Any) -> np.ndarray:
        if (
            isinstance(action, np.ndarray)
            and action.shape == self._shape
            and action.dtype in _KERNEL_DTYPES
        ):
            # the codec's kernel checks finiteness: only a bad action takes the slow path; it
            # reads float32 exactly (as float64), other dtypes are converted first
            if action.dtype != np.float32 or not action.flags.c_contiguous:
                action = np.ascontiguousarray(action, dtype=np.float64)
            game_action = self._codec.denormalise(action, np.empty(self._shape))
            if game_action is not None:
                return game_action
        unit = self._checked(agent, action, bounded=False)
        game_action = self._codec.denormalise(unit, np.empty(self._shape))
        if game_action is None:  # _checked has raised for a non-finite action
            raise ValueError(f"action of {agent}: not finite: {unit.tolist()}")
        return game_action

    def _checked(self, agent: str, action: Any, bounded: bool = True) -> np.ndarray:
        """Check any array-like ``action`` step by step, to say exactly what is wrong with it.

        ``bounded=False`` (normalised actions, clipped later) skips the bounds check.
        """
        where = f"action of {agent} in phase {self._phase_of(agent)}"
        try:
            array = np.asarray(action)
        except Exception as error:  # ragged lists and the like
            raise ValueError(f"{where}: not an array ({error})") from None
        if array.dtype.kind not in "fiu":
            raise ValueError(f"{where}: dtype must be numeric (float or int), got {array.dtype}")
        if array.shape != self._shape:
            raise ValueError(f"{where}: shape must be {self._shape}, got {array.shape}")
        with np.errstate(over="ignore"):  # a longdouble beyond float64 becomes inf: refused
            array = array.astype(np.float64)
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{where}: contains NaN or infinity: {array.tolist()}")
        if not bounded:
            return array
        outside = np.flatnonzero((array < self._low) | (array > self._high))
        if outside.size == 0:
            return array  # a valid action given as a list or tuple
        i = int(outside[0])
        raise ValueError(
            f"{where}: component {i} = {array[i]!r} is outside the action space "
            f"[{self._low[i]}, {self._high[i]}] (components 0-5: start and end points in "
            "metres, 6: verdict); wrap the env in imitation_env.wrappers.ClipAction to clip "
            "instead"
        )
