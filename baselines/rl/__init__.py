"""Learned policies: Gymnasium role environments, SB3 and RLlib adapters, evaluation.

* :mod:`baselines.rl.role_env`: one role of the game as a Gymnasium env, flat-seat wrappers.
* :mod:`baselines.rl.learned`: trained SB3 and RLlib models as :class:`~baselines.agents.policy.Policy`.
* :mod:`baselines.rl.evaluation`: held-out evaluation against the paper's agents, shared by examples.
"""
