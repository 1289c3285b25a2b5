"""The paper's agents and the tooling around them, one subpackage per concern.

Layers, lowest first (no subpackage imports one further down this list):

* :mod:`baselines.agents`: the paper's category learners (sections 3 and 5.2), the random
  baselines, the :class:`~baselines.agents.policy.Policy` interface and the game loop.
* :mod:`baselines.sweep`: parameter grids x seeds, local or on Ray, resumable (any run function).
* :mod:`baselines.reproduction`: the paper's experiments, metrics, summary and figures 2-6.
* :mod:`baselines.rl`: learned policies: Gymnasium role environments, SB3 and RLlib adapters.
* :mod:`baselines.cli`: the ``imitation-game`` console script.
"""
