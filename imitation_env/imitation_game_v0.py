"""The imitation game, version 0 (see :mod:`imitation_env.imitation_game.imitation_game`)."""

from imitation_env.imitation_game.imitation_game import (
    REWARDS,
    Phase,
    Verdict,
    action_bounds,
    env,
    make_action,
    parallel_env,
    raw_env,
)

__all__ = [
    "REWARDS",
    "Phase",
    "Verdict",
    "action_bounds",
    "env",
    "make_action",
    "parallel_env",
    "raw_env",
]
