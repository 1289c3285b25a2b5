"""What both of the paper's category learners share: a repertoire, its upkeep, and the game's turns.

A :class:`CategoryLearner` is a :class:`~baselines.agents.policy.Policy` that plays every role of the
imitation game with one :class:`~baselines.agents.repertoire.Repertoire` (its action category memory,
emptied at :meth:`bind`). The learning rule of a concrete learner lives in its subclass
(:mod:`baselines.agents.imitator_learner`: section 3; :mod:`baselines.agents.initiator_learner`: section 5.2);
this module holds the parts the paper describes once for both:

* *Random category* (sections 3 and 5): the action is ``body.random_action()`` (two reachable
  gripper points, action frame) and its observation is obtained "simply by executing the action and
  observing the result": ``body.execute_and_observe(action)`` (camera frame, with the body's own
  noise and random stream, never the game's).
* *Empty memory* (section 3): an agent that must demonstrate or imitate with no category first adds
  a random one.
* *Category selection* by the initiator (``selection=``): ``"random"`` (the paper's games, uniform
  over the repertoire), or the two strategies section 5.1 suggests and leaves open:
  ``"least_successful"`` (lowest success ratio, so the agent can "improve its unsuccessful
  categories very fast") and ``"most_successful"`` (highest success ratio). Ties are broken
  uniformly at random. A never-used category has success ratio 0.
* *End of game* for a participant, after its learning update: first remove every category with at
  least ``removal_uses`` uses and a success ratio strictly below ``removal_success``; then, with
  probability ``random_add_probability``, add one random category. One uniform variate is drawn at
  every end of game whatever the outcome, so random streams do not depend on the repertoire. A
  category created during this game has 0 uses and so is never removed in the same game.

All random choices come from the body's stream (``body.rng``), so a seeded environment makes the
learner deterministic. Actions the learner stores are clipped into the action space's motion box,
so that every action it plays is valid (a recovered or random action can lie a little outside the
box because of the noise).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal, TypeVar, get_args

import numpy as np
from gymnasium import spaces

from baselines.agents.parameters import GameParameters
from baselines.agents.policy import Policy
from baselines.agents.repertoire import Repertoire
from imitation_env.body import ACTION_SIZE, Body
from imitation_env.imitation_game_v0 import Phase, make_action

__all__ = ["CategoryLearner", "Selection", "select_category"]

Selection = Literal["random", "least_successful", "most_successful"]
_T = TypeVar("_T")

# The phases as plain ints: act() compares against them at every turn.
_DEMONSTRATE, _IMITATE, _JUDGE, _FEEDBACK = (
    int(Phase.DEMONSTRATE),
    int(Phase.IMITATE),
    int(Phase.JUDGE),
    int(Phase.FEEDBACK),
)


def select_category(repertoire: Repertoire, selection: Selection, rng: np.random.Generator) -> int:
    """Return the index of the category an initiator demonstrates (see the module docstring)."""
    if len(repertoire) == 0:
        raise ValueError("cannot select a category from an empty repertoire")
    if selection == "random":
        # One uniform double scaled to the size: the same distribution as rng.integers (up to
        # 2**-53) for about a fifth of its cost; min() guards the rounding of the largest draw.
        size = len(repertoire)
        return min(int(rng.random() * size), size - 1)
    ratio = repertoire.success_ratio()
    best = ratio.min() if selection == "least_successful" else ratio.max()
    candidates = np.flatnonzero(ratio == best)
    return int(candidates[rng.integers(candidates.size)])


class CategoryLearner(Policy):
    """Base of the paper's category learners: repertoire, random categories, turns, upkeep."""

    def __init__(
        self, parameters: GameParameters | None = None, selection: Selection = "random"
    ) -> None:
        """``parameters``: the learning rule's numbers (default :class:`GameParameters()`)."""
        if parameters is None:
            parameters = GameParameters()
        if not isinstance(parameters, GameParameters):
            raise ValueError(
                f"parameters must be a GameParameters, got {type(parameters).__name__}"
            )
        if selection not in get_args(Selection):
            raise ValueError(f"selection must be one of {get_args(Selection)}, got {selection!r}")
        self.parameters = parameters
        self.selection = selection
        self._repertoire: Repertoire | None = None
        # What this game has shown so far (None before the step that sets it).
        self._demonstrated: int | None = None
        self._recognised: int | None = None
        self._o1: np.ndarray | None = None

    def bind(self, agent: str, body: Body, action_space: spaces.Box) -> None:
        """Seat the learner as ``agent`` with an empty repertoire (the paper's agents start empty)."""
        super().bind(agent, body, action_space)
        self._repertoire = Repertoire(body.num_samples)
        self._rng = body.rng  # the body's own stream, at hand: the turns read it at every step
        self._low = np.asarray(action_space.low[:ACTION_SIZE], dtype=np.float64)
        self._high = np.asarray(action_space.high[:ACTION_SIZE], dtype=np.float64)
        self._reset_game()

    @property
    def repertoire(self) -> Repertoire:
        """Return the bound learner's action category memory; ``ValueError`` if it is not bound."""
        rep = self._repertoire
        return rep if rep is not None else self._require_bound()

    @property
    def demonstrated_category(self) -> int | None:
        """The category (repertoire index) demonstrated in this game as initiator, if any yet."""
        return self._demonstrated

    @property
    def recognised_category(self) -> int | None:
        """The category (repertoire index) O1 was categorised as in this game as imitator, if any."""
        return self._recognised

    def categories(self) -> np.ndarray:
        """Return a copy of the repertoire's actions ``(K, 6)``, action frame, metres."""
        return self.repertoire.actions.copy()

    # -- the turns -----------------------------------------------------------------------------

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Play this agent's turn: a motion (DEMONSTRATE, IMITATE), a verdict (JUDGE), or nothing."""
        if self._repertoire is None:
            self._require_bound()  # raises
        phase = int(observation["phase"])
        if phase == _DEMONSTRATE:
            return make_action(self.demonstrate())
        if phase == _IMITATE:
            return make_action(self.imitate(np.asarray(observation["trajectory"])))
        if phase == _JUDGE:
            return make_action(success=self.judge(np.asarray(observation["trajectory"])))
        if phase == _FEEDBACK:
            self.feedback(int(observation["verdict"]))
        return make_action()

    def demonstrate(self) -> np.ndarray:
        """Initiator: choose category a (the selection strategy) and return its action (6,), m."""
        rep = self._ensured()
        self._demonstrated = select_category(rep, self.selection, self._rng)
        return rep.actions[self._demonstrated]

    def imitate(self, o1: np.ndarray) -> np.ndarray:
        """Imitator: categorise O1 (camera frame) as a_rec and return a_rec's action (6,), m."""
        rep = self._ensured()
        self._recognised = rep.categorise(o1)
        self._o1 = o1
        return rep.actions[self._recognised]

    def judge(self, o2: np.ndarray) -> bool:
        """Initiator: categorise O2 as a'_rec; learn (subclass); return the verdict a'_rec == a."""
        raise NotImplementedError

    def feedback(self, verdict: int) -> None:
        """Imitator: learn from the verdict (``Verdict`` value), if the learner does (subclass)."""

    # -- shared mechanics ------------------------------------------------------------------------

    def add_random_category(self, origin: str = "random") -> int:
        """Add a random category (random action, its executed observation); return its index.

        ``origin`` is recorded in the repertoire's ledger (``"random"``, or ``"empty"`` when the
        memory was empty).
        """
        action = self.clip_action(self.body.random_action())
        return self.repertoire.add(action, self.body.execute_and_observe(action), origin)

    def clip_action(self, action: np.ndarray) -> np.ndarray:
        """Return ``action`` (6,) clipped into the action space's motion box, float64, m."""
        # np.minimum / np.maximum: np.clip's Python wrapper costs more than the clip of 6 values.
        return np.minimum(np.maximum(np.asarray(action, dtype=np.float64), self._low), self._high)

    def end_game(self) -> None:
        """This participant's last step of a game: removal, then maybe one random category."""
        p = self.parameters
        self.repertoire.remove_failing(p.removal_uses, p.removal_success)
        if self._rng.random() < p.random_add_probability:
            self.add_random_category()
        self._reset_game()

    def _ensured(self) -> Repertoire:
        """The repertoire, with a random category added first if it is empty (section 3)."""
        rep = self.repertoire
        if len(rep) == 0:
            self.add_random_category("empty")
        return rep

    def _pending(self, value: _T | None, role: str) -> _T:
        """Return ``value``, what this game has shown of the category ``role``, once it is set."""
        if value is None:
            raise ValueError(
                f"{type(self).__name__} of {self.agent}: no category {role} in this game "
                "(was the policy bound in the middle of a game?)"
            )
        return value

    def _reset_game(self) -> None:
        self._demonstrated = None
        self._recognised = None
        self._o1 = None

    def _require_bound(self) -> Repertoire:
        if self._repertoire is None:
            raise ValueError(f"{type(self).__name__} is not bound: call bind(agent, body, space)")
        return self._repertoire
