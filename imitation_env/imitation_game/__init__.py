"""The imitation game's implementation: settings, the game, and its PettingZoo APIs.

* :mod:`~imitation_env.imitation_game.config`: :class:`GameConfig`, the settings and their checks;
* :mod:`~imitation_env.imitation_game.actions`: the action box and how an action is read;
* :mod:`~imitation_env.imitation_game.kernels`: the compiled pairing and global state, shared by
  the game and the vector env;
* :mod:`~imitation_env.imitation_game.core`: :class:`Game`, the protocol, observations, state;
* :mod:`~imitation_env.imitation_game.readouts`: the read-only views both PettingZoo classes share;
* :mod:`~imitation_env.imitation_game.order`: PettingZoo's order checks (the one adapter of its
  internals);
* :mod:`~imitation_env.imitation_game.aec` and :mod:`~imitation_env.imitation_game.parallel`:
  the AEC and parallel environments;
* :mod:`~imitation_env.imitation_game.vector`: N copies of the flat parallel game stepped together
  (``imitation_game_v0.vector_env``), by the compiled loop over the copies of
  :mod:`~imitation_env.imitation_game.lockstep`.

Users import the versioned module, :mod:`imitation_env.imitation_game_v0`, whose docstring is the
specification.
"""
