"""The paper's agents and the random baselines, behind one :class:`~baselines.agents.policy.Policy`.

* :mod:`baselines.agents.policy`: the interface every seat of the game is played through.
* :mod:`baselines.agents.parameters`: the one parameter set of the learners and the world's noise.
* :mod:`baselines.agents.repertoire`: the action category memory (actions, observations, uses,
  success ratios).
* :mod:`baselines.agents.category_learner`: what both learners share (categorising, selection).
* :mod:`baselines.agents.imitator_learner`: section 3, the imitator learns with feedback.
* :mod:`baselines.agents.initiator_learner`: section 5.2, the initiator learns without feedback.
* :mod:`baselines.agents.random_policy`: random motions and random repertoires (the baselines).
* :mod:`baselines.agents.learners`: the one factory of these agents by learner name.
* :mod:`baselines.agents.rollout`: the one game loop that seats any mix of policies.
"""
