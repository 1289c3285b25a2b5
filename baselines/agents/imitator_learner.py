"""The learner of section 3: the imitator learns, with feedback (the game of figures 2 to 5).

Every agent runs this policy and plays both roles. With ``r = shift_rate`` and the thresholds of
:class:`~baselines.agents.parameters.GameParameters`:

Initiator
    *demonstrate*: (if the memory is empty, add a random category) select a category ``a`` (uniformly
    by default) and execute its action. *judge*: categorise O2 (the imitation, in its camera frame)
    as ``a'_rec``; the verdict is success iff ``a'_rec == a``. Count one use of ``a`` (and a success
    if so), then end the game (removal, random add: :mod:`baselines.agents.category_learner`).

Imitator
    *imitate*: (if empty, add a random category) categorise O1 as ``a_rec`` by the nearest
    observation under DTW and execute ``a_rec``'s action. *feedback*, with ``s`` = the success ratio
    of ``a_rec`` before this game ("successful in the past"):

    * success: shift ``a_rec`` towards O1;
    * failure and ``s > high_success`` (strictly; 0.5): add a new category for O1 (its observation is
      O1, its action is recovered from O1 through the calibration);
    * failure and ``s <= high_success``: shift ``a_rec`` towards O1.

    Then count one use of ``a_rec`` (a success if so), then end the game.

*Shift towards O1* moves both components of ``a_rec`` the fraction ``r`` of the way: the observation
prototype towards O1 point by point (camera frame), and the action towards the action recovered
from O1 (action frame). The paper shifts "the category" in observation space; moving the action by
the same rate towards the action that caused O1 keeps the two components of the prototype
associated (the alternative, re-executing the shifted action, would replace the prototype's
averaged observation by one fresh noisy observation).

*Recovered action* of an observation ``O``: its first and last points mapped to the action frame,
``body.to_action_frame(O[0])`` and ``body.to_action_frame(O[-1])`` (an action is the gripper's start
and end point; the calibration is what section 2.1 requires for this), clipped into the action box.
A calibrated body is therefore required (``CalibrationError`` otherwise, at the first use).

Order of the imitator's updates: decide with the old success ratio, shift or add, count, remove,
random add. A category added in this game (0 uses) is never removed in the same game.

The imitator learns at its FEEDBACK turn, so this learner needs the game with feedback
(``feedback=True``); in the game without it, its imitator would never learn nor count anything.
"""

from __future__ import annotations

import numpy as np

from baselines.agents.category_learner import CategoryLearner
from imitation_env.imitation_game_v0 import Verdict

__all__ = ["ImitatorLearner"]


class ImitatorLearner(CategoryLearner):
    """Section 3's agent: as imitator it shifts or adds categories from the initiator's verdict."""

    def judge(self, o2: np.ndarray) -> bool:
        """Initiator: verdict ``a'_rec == a`` for O2 (camera frame); count the use; end the game."""
        demonstrated = self._pending(self._demonstrated, "demonstrated")
        rep = self.repertoire
        success = rep.categorise(o2) == demonstrated
        rep.record(demonstrated, success)
        self.end_game()
        return success

    def feedback(self, verdict: int) -> None:
        """Imitator: shift ``a_rec`` towards O1 or add a category for O1 (module docstring)."""
        if verdict not in (Verdict.FAILURE, Verdict.SUCCESS):
            raise ValueError(
                f"feedback verdict must be FAILURE (1) or SUCCESS (2), got {verdict!r}"
            )
        recognised = self._pending(self._recognised, "imitated")
        rep = self.repertoire
        success = verdict == Verdict.SUCCESS
        o1 = self._pending(self._o1, "imitated")
        recovered = self.recovered_action(o1)
        if not success and rep.success_ratio_of(recognised) > self.parameters.high_success:
            rep.add(recovered, o1, "failure")
        else:
            rep.shift(recognised, self.parameters.shift_rate, observation=o1, action=recovered)
        rep.record(recognised, success)
        self.end_game()

    def recovered_action(self, observation: np.ndarray) -> np.ndarray:
        """Return the action (6,) (action frame, m) that caused ``observation`` (T, 3), camera frame.

        Its first and last points through the calibration, clipped into the action box.
        """
        observation = np.asarray(observation)
        # rows 0 and T - 1 as a strided view (no gather); to_action_frame converts it once
        ends = self.body.to_action_frame(observation[:: max(observation.shape[0] - 1, 1)])
        return self.clip_action(ends.reshape(-1))
