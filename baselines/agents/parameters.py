"""The one parameter set of the paper's experiments: the world's noise and the learners' rule.

The paper runs every experiment "using the same parameters" but names only a few of them: noise
"(e.g. 5%)", the success-ratio thresholds 0.5 (add or shift on failure) and 0.7 (removal, "after five
or more categorizations"), and the random-add probability "(e.g. 0.02)". :class:`GameParameters`
holds those and the ones the paper leaves open (the shift rate, the number of samples T of an
observed trajectory, the noise reading), with documented defaults. Everything that plays or
measures an experiment (:mod:`baselines.reproduction.experiments`) and both category learners
(:mod:`baselines.agents.imitator_learner`, :mod:`baselines.agents.initiator_learner`) take
this one object, so a sensitivity sweep changes one field with :func:`dataclasses.replace` and nothing else.

Fields the environment reads, under its names: ``execution_noise`` and ``observation_noise``
(noise levels, fractions),
``noise_mode`` (see :mod:`imitation_env.noise`), ``num_samples`` (T), ``layout`` (see
:mod:`imitation_env.vision`). Fields the learners read:
``shift_rate``, ``high_success``, ``removal_uses``, ``removal_success``, ``random_add_probability``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, get_args

from imitation_env import checks
from imitation_env.noise import NoiseMode
from imitation_env.vision import LAYOUTS, Layout

__all__ = ["GameParameters"]

_NOISE_MODES = get_args(NoiseMode)


@dataclass(frozen=True)
class GameParameters:
    """Parameters shared by every experiment (defaults: the paper's where it gives one).

    * ``execution_noise = observation_noise = 0.05``: the paper's one "noise (e.g. 5%)", for both
      execution and observation (a sweep moves both together with ``[tie]``).
    * ``noise_mode = "physical"``: execution noise 5% of the arm's reach, observation noise 5% of
      the distance from the stereo head's optical centre along the viewing ray (see
      :mod:`imitation_env.noise`); chosen by its meaning, not by its results. ``"range"`` and
      ``"relative"`` are kept for comparison.
    * ``layout = "shared"``: every arm and stereo head at one place, so that an agent sees its
      partner's arm as it sees its own (the paper's set-up as simulated); ``"facing"`` stands the
      robots around a table, each head above its own base (an option, not the paper's).
    * ``num_samples = 50``: T, points per observed trajectory (the environment's default).
    * ``shift_rate = 0.2``: the fraction of the way a shifted category moves towards its target
      (observation prototype and action alike); the paper gives no value.
    * ``high_success = 0.5``: a category "has been successful in the past" when its success ratio
      is strictly above this (paper: "above 0.5").
    * ``removal_uses = 5`` and ``removal_success = 0.7``: a category is removed when it has been used
      at least ``removal_uses`` times and its success ratio is strictly below ``removal_success``
      (paper: "after five or more categorizations and when the success-ratio is below 0.7").
    * ``random_add_probability = 0.02``: chance that a participant adds a random category at the end
      of a game (paper: "with a small probability (e.g. 0.02)").

    Raises ``ValueError`` naming the field when a value is out of range.
    """

    execution_noise: float = 0.05
    observation_noise: float = 0.05
    noise_mode: NoiseMode = "physical"
    layout: Layout = "shared"
    num_samples: int = 50
    shift_rate: float = 0.2
    high_success: float = 0.5
    removal_uses: int = 5
    removal_success: float = 0.7
    random_add_probability: float = 0.02

    def __post_init__(self) -> None:
        for name in ("execution_noise", "observation_noise"):
            checks.number(f"GameParameters.{name}", getattr(self, name), 0.0)
        checks.choice("GameParameters.noise_mode", self.noise_mode, _NOISE_MODES)
        checks.choice("GameParameters.layout", self.layout, LAYOUTS)
        for name, low in (("num_samples", 2), ("removal_uses", 1)):
            # A plain int, so that asdict() and the JSON records never hold a numpy integer.
            value = checks.integer(f"GameParameters.{name}", getattr(self, name), low)
            object.__setattr__(self, name, value)
        checks.number("GameParameters.shift_rate", self.shift_rate, 0.0, 1.0, low_open=True)
        for name in ("high_success", "removal_success", "random_add_probability"):
            checks.number(f"GameParameters.{name}", getattr(self, name), 0.0, 1.0)

    def env_kwargs(self) -> dict[str, Any]:
        """Return the environment arguments these parameters set (noise levels, mode, layout, T)."""
        return {
            "num_samples": self.num_samples,
            "execution_noise": float(self.execution_noise),
            "observation_noise": float(self.observation_noise),
            "noise_mode": self.noise_mode,
            "layout": self.layout,
        }

    def as_dict(self) -> dict[str, Any]:
        """Return the parameters as a plain dict (for JSON and run keys)."""
        return asdict(self)
