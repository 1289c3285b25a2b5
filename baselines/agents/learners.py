"""The one factory of the paper's agents and the random policy, by learner name.

``"imitator"``: section 3's learner (the game with feedback, :class:`ImitatorLearner`);
``"initiator"``: section 5.2's learner (the game without feedback, :class:`InitiatorLearner`);
``"random"``: :class:`RandomPolicy`. The experiments and the RL role environments both seat their
paper's agents through :func:`make_learner`.
"""

from __future__ import annotations

from typing import Literal, get_args

from baselines.agents.category_learner import Selection
from baselines.agents.imitator_learner import ImitatorLearner
from baselines.agents.initiator_learner import FailureRule, InitiatorLearner, SuccessRule
from baselines.agents.parameters import GameParameters
from baselines.agents.policy import Policy
from baselines.agents.random_policy import RandomPolicy

__all__ = ["Learner", "make_learner"]

Learner = Literal["imitator", "initiator", "random"]


def make_learner(
    learner: Learner,
    parameters: GameParameters | None = None,
    *,
    selection: Selection = "random",
    failure_rule: FailureRule = "high_success_shift",
    imitator_random_add: bool = True,
    success_rule: SuccessRule = "none",
) -> Policy:
    """Return a fresh, unbound policy of ``learner`` (see the module docstring).

    ``parameters`` (default :class:`GameParameters()`) and ``selection`` go to both category
    learners; ``failure_rule``, ``imitator_random_add`` and ``success_rule`` to the initiator
    learner only. The
    random policy takes none of them.
    """
    if learner == "imitator":
        return ImitatorLearner(parameters, selection=selection)
    if learner == "initiator":
        return InitiatorLearner(
            parameters,
            selection=selection,
            failure_rule=failure_rule,
            imitator_random_add=imitator_random_add,
            success_rule=success_rule,
        )
    if learner == "random":
        return RandomPolicy()
    raise ValueError(f"learner must be one of {get_args(Learner)}, got {learner!r}")
