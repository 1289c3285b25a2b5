"""The game's compiled pieces, shared by :class:`~imitation_env.imitation_game.core.Game` and the
vector env (:mod:`~imitation_env.imitation_game.vector`): who plays a game, and the global state.

Each is one numba kernel, called by the per-copy game for one game and by the vector env's loop for
many, so both compute every value with the same operations (the vector env's equality with N
parallel envs rests on it).
"""

from __future__ import annotations

import numba
import numpy as np

from imitation_env import flat
from imitation_env.flat import encode_points_into
from imitation_env.kernel_cache import source_digest

__all__ = ["pair_of", "state_into"]

_PHASES = 5  # len(Phase)
_VERDICTS = 3  # len(Verdict)
_MOTION = 6  # ACTION_SIZE


def _kernels(sources: str):
    """The kernels; ``sources`` only keys numba's cache (see :mod:`imitation_env.kernel_cache`)."""

    @numba.njit(cache=True)
    def pair(first, second, num_agents):
        """The game's (initiator, imitator) of two uniform doubles: an ordered pair of different
        agents of ``num_agents``, uniform up to 2**-53 (the draws of ``random(2)``)."""
        if sources == "":  # never true: it puts the called modules' digest into the cache key
            return 0, 1
        initiator = min(int(first * num_agents), num_agents - 1)
        imitator = min(int(second * (num_agents - 1)), num_agents - 2)
        if imitator >= initiator:
            imitator += 1
        return initiator, imitator

    @numba.njit(cache=True)
    def state(phase, initiator, imitator, num_agents, verdict, games, num_games, steps,
              max_cycles, motion, has_motion,
              demonstration, has_demonstration, imitation, has_imitation, low, span, out):  # fmt: skip
        """The global state into ``out`` (float32, 15 + 2 N + 6 T), as the game's docstring
        lays it out: ``phase`` (IDLE once over), the players (``initiator < 0``: none), the last
        ``verdict`` (0 none, 1 failure, 2 success), the fraction played (``games / num_games``, or
        ``steps / max_cycles`` when larger; ``max_cycles <= 0``: none), the commanded ``motion``
        (6,) metres and the executed trajectories (T, 3) world frame, each encoded by
        :func:`~imitation_env.flat.encode_points_into` when present."""
        if sources == "":
            return
        out[:] = 0.0
        out[phase] = 1.0
        if initiator >= 0:
            out[_PHASES + initiator] = 1.0
            out[_PHASES + num_agents + imitator] = 1.0
        at = _PHASES + 2 * num_agents
        out[at + verdict] = 1.0
        at += _VERDICTS
        elapsed = games / num_games
        if max_cycles > 0:
            elapsed = max(elapsed, steps / max_cycles)
        out[at] = np.float32(min(max(elapsed, 0.0), 1.0))
        at += 1
        if has_motion:
            encode_points_into(motion.reshape((2, 3)), low, span, True, out, at)
        at += _MOTION
        size = 3 * demonstration.shape[0]
        if has_demonstration:
            encode_points_into(demonstration, low, span, True, out, at)
        at += size
        if has_imitation:
            encode_points_into(imitation, low, span, True, out, at)

    return pair, state


pair_of, state_into = _kernels(source_digest(flat))
