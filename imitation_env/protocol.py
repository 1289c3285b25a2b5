"""The imitation game's vocabulary: its phases, its verdicts and the layout of an action.

Shared by the environment (:mod:`imitation_env.imitation_game`), the flat encodings
(:mod:`imitation_env.flat`) and the policies. An action is ``[x0, y0, z0, x1, y1, z1, verdict]``:
the motion (gripper start and end points, action frame, metres) then the verdict (``> 0``: success).
"""

from __future__ import annotations

import enum

import numpy as np
from numpy.typing import ArrayLike

from imitation_env.body import ACTION_SIZE

__all__ = ["VERDICT_INDEX", "Phase", "Verdict", "make_action"]

VERDICT_INDEX = ACTION_SIZE  # the verdict's place in the action vector


class Phase(enum.IntEnum):
    """What an agent is asked to do now (the ``"phase"`` observation)."""

    IDLE = 0
    DEMONSTRATE = 1
    IMITATE = 2
    JUDGE = 3
    FEEDBACK = 4


class Verdict(enum.IntEnum):
    """The ``"verdict"`` observation: what the imitator is told in ``FEEDBACK``."""

    NONE = 0
    FAILURE = 1
    SUCCESS = 2


def make_action(motion: ArrayLike | None = None, success: bool = False) -> np.ndarray:
    """Return an action (7,) float32: ``motion`` (6,) in metres (default: the origin), and a verdict.

    The verdict component is ``1.0`` for ``success=True`` and ``-1.0`` otherwise.
    """
    if motion is None:
        return (_SUCCESS_ACTION if success else _FAILURE_ACTION).copy()
    action = np.empty(ACTION_SIZE + 1, dtype=np.float32)
    motion = np.asarray(motion)
    # a (6,) array is copied in directly (cast on assignment); anything else is reshaped first
    action[:ACTION_SIZE] = motion if motion.shape == (ACTION_SIZE,) else motion.reshape(ACTION_SIZE)
    action[VERDICT_INDEX] = 1.0 if success else -1.0
    return action


_SUCCESS_ACTION = np.zeros(ACTION_SIZE + 1, dtype=np.float32)
_SUCCESS_ACTION[VERDICT_INDEX] = 1.0
_FAILURE_ACTION = np.zeros(ACTION_SIZE + 1, dtype=np.float32)
_FAILURE_ACTION[VERDICT_INDEX] = -1.0
