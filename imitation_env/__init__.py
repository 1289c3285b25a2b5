"""imitation-env: the imitation game for emerging action categories as a PettingZoo environment.

Modules, in the order data flows (no module imports one further down this list):

* :mod:`imitation_env.checks`: argument checks, one rule for every layer.
* :mod:`imitation_env.seeding`: how one random stream seeds another (used by every layer).
* :mod:`imitation_env.robot`: the Teach-robot-like arm, forward and inverse kinematics.
* :mod:`imitation_env.noise`: execution and observation noise ("noise (e.g. 5%)").
* :mod:`imitation_env.vision`: what a camera reports: a rigid transform of the world.
* :mod:`imitation_env.dtw`: Dynamic Time Warping, nearest prototype, all-pairs distances.
* :mod:`imitation_env.body`: one agent's arm, camera, noise and random stream.
* :mod:`imitation_env.protocol`: the game's vocabulary: phases, verdicts, the layout of an action.
* :mod:`imitation_env.motions`: ground truth about motions: same-motion threshold, distinct motions,
  the discrimination verdict.
* :mod:`imitation_env.flat`: flat observations and normalised actions for MARL libraries.
* :mod:`imitation_env.rendering`: pictures of a game (matplotlib).
* :mod:`imitation_env.imitation_game`: the game's settings (``GameConfig``), protocol and PettingZoo
  AEC and parallel envs; :mod:`imitation_env.imitation_game_v0`, the versioned API, is its
  specification.
* :mod:`imitation_env.wrappers`: action clipping for users who prefer it to errors.

The environment is registered with PettingZoo as ``imitation_env/imitation_game_v0``.
"""

import pettingzoo as _pettingzoo

__version__ = "0.1.0"
ENV_ID = "imitation_env/imitation_game_v0"

# pettingzoo.register arrived in PettingZoo 1.28; older versions simply have no registry to fill.
if hasattr(_pettingzoo, "register"):
    _pettingzoo.register("aec", ENV_ID, entry_point="imitation_env.imitation_game_v0:env")
    _pettingzoo.register(
        "parallel", ENV_ID, entry_point="imitation_env.imitation_game_v0:parallel_env"
    )
