"""The imitation game, version 0: everything a policy or a wrapper of the game needs.

The environment (``env``, ``parallel_env``, ``raw_env``) and what acting in it takes: the phases,
the verdict, the action's layout (``ACTION_SIZE`` motion components, then the verdict at
``VERDICT_INDEX``) and ``make_action``. The specification is
:mod:`imitation_env.imitation_game.imitation_game`'s docstring; import it from here, versioned.
"""

from imitation_env.body import ACTION_SIZE
from imitation_env.imitation_game.imitation_game import (
    ACTION_TYPES,
    FRAMES,
    MAX_NUM_AGENTS,
    MAX_NUM_SAMPLES,
    NOISE_MODES,
    OBS_TYPES,
    PAIRINGS,
    REWARDS,
    VERDICT_INDEX,
    GameRecord,
    Phase,
    Verdict,
    action_bounds,
    checked_arguments,
    checked_seed,
    env,
    make_action,
    parallel_env,
    raw_env,
)

__all__ = [
    "ACTION_SIZE",
    "ACTION_TYPES",
    "FRAMES",
    "MAX_NUM_AGENTS",
    "MAX_NUM_SAMPLES",
    "NOISE_MODES",
    "OBS_TYPES",
    "PAIRINGS",
    "REWARDS",
    "VERDICT_INDEX",
    "GameRecord",
    "Phase",
    "Verdict",
    "action_bounds",
    "checked_arguments",
    "checked_seed",
    "env",
    "make_action",
    "parallel_env",
    "raw_env",
]
