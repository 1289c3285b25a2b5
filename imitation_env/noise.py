"""Execution and observation noise: the paper's "noise (e.g. 5%)".

## Description

Section 2 of the paper: "Both in the simulated execution and observation of actions, noise (e.g.
5%) is added for simulating imprecision when performed on real physical robots." The paper does not
say 5% *of what*. :class:`Noise` implements the two natural readings, selected by ``mode``:

| mode           | perturbed coordinate ``i``, ``u ~ U(-1, 1)`` | "5%" means                      |
|----------------|----------------------------------------------|---------------------------------|
| ``"relative"`` | ``p_i * (1 + u * level)``                    | 5% of the value itself (default)|
| ``"range"``    | ``p_i + u * level * extent_i``               | 5% of the workspace's size      |
|                |                                              | along that axis                 |

* ``"relative"`` (default) is de Boer's reading in the vowel-system imitation games that this paper
  follows (noise proportional to each formant value). In Cartesian coordinates the error grows with
  the distance from the frame's origin, which is what a real arm and a real stereo head do: joint
  angle errors move the gripper in proportion to its reach from the base, and stereo triangulation
  errors grow with the distance from the camera. A coordinate near 0 gets almost no noise.
  ``extent`` is validated but unused. It is also the reading under which the paper's numbers are
  reproduced at the paper's 5% (``docs/REPRODUCTION.md``, the parameter sweep).
* ``"range"`` makes the noise independent of where the frame's origin is: with the default arm's
  workspace extent (0.82, 0.88, 0.46) m, 5% is a displacement of up to (4.1, 4.4, 2.3) cm.
  ``extent`` is the per-axis size of the workspace (``arm.workspace_high - arm.workspace_low``,
  metres). At 5% it is much harsher than the paper's world: the imitator's success with feedback
  falls to about 0.88 (paper: 0.95).

Each coordinate gets its own independent variate ``u``. The number of variates drawn is always
``points.size``, whatever the level (even 0) and mode, so that a random stream shared with other
consumers stays aligned when only the noise level changes; ``level = 0`` returns an exact copy.

Units: the units of ``points`` and ``extent`` (metres in this project); ``level`` is a fraction.
Frames: none; the noise is applied in whatever frame ``points`` are given (the body applies
execution noise to the commanded gripper points in the world frame and observation noise in the
camera frame).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["Noise", "NoiseMode"]

NoiseMode = Literal["range", "relative"]


@dataclass(frozen=True)
class Noise:
    """Uniform multiplicative or range-scaled noise at ``level`` (a fraction, e.g. 0.05 = 5%).

    Raises ``ValueError`` at construction if ``level`` is negative, NaN or infinite, or ``mode`` is
    not one of ``"range"``, ``"relative"``.
    """

    level: float = 0.05
    mode: NoiseMode = "relative"

    def __post_init__(self) -> None:
        if isinstance(self.level, bool) or not isinstance(self.level, int | float | np.floating):
            raise ValueError(f"Noise level must be a number, got {self.level!r}")
        if not math.isfinite(self.level) or self.level < 0:
            raise ValueError(f"Noise level must be finite and >= 0, got {self.level!r}")
        if self.mode not in get_args(NoiseMode):
            raise ValueError(f"Noise mode must be 'range' or 'relative', got {self.mode!r}")

    def perturb(self, points: ArrayLike, extent: ArrayLike, rng: np.random.Generator) -> np.ndarray:
        """Return a perturbed copy of ``points`` (..., 3): float64, same shape, frame and units.

        ``extent`` (3,) is the workspace size per axis (m, >= 0). Draws exactly ``points.size``
        uniform variates from ``rng`` (see the module docstring).
        """
        try:
            points = np.asarray(points, dtype=np.float64)
            extent = np.asarray(extent, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError("points and extent must be numeric arrays") from error
        if points.ndim == 0 or points.shape[-1] != 3:
            raise ValueError(f"points must have shape (..., 3), got {points.shape}")
        if extent.shape != (3,):
            raise ValueError(
                f"extent must have shape (3,) (workspace size per axis), got {extent.shape}"
            )
        if not np.isfinite(points).all():
            raise ValueError("points must be finite (no NaN or inf)")
        if not (np.isfinite(extent).all() and (extent >= 0).all()):
            raise ValueError(f"extent must be finite and >= 0, got {extent}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        u = rng.uniform(-1.0, 1.0, size=points.shape)
        if self.mode == "range":
            return points + u * (self.level * extent)
        return points * (1.0 + self.level * u)

    def _perturb_values(
        self, values: list[float], extent: tuple[float, float, float], rng: np.random.Generator
    ) -> list[float]:
        """:meth:`perturb` of a few points given flat as Python floats (``3 k`` values), unchecked.

        Internal fast path for the six values of an executed action (``Body``), which for so few
        values costs less than numpy's per-call overheads. Same variates, same IEEE double
        operations: ``rng.uniform(-1, 1)`` is ``-1 + 2 * rng.random()`` (numpy's documented
        ``low + (high - low) * random()``, computed so in its C code; the tests check both give the
        same bits and leave the stream in the same state), and the noise is applied as in the array
        version. ``extent`` holds the workspace size per axis as floats; the caller guarantees
        finite values.
        """
        draws = rng.random(len(values)).tolist()
        level = float(self.level)  # the float64 value numpy would broadcast
        if self.mode == "range":
            scaled = [level * e for e in extent] * (len(values) // 3)  # level * extent
            return [v + (-1.0 + 2.0 * d) * s for v, d, s in zip(values, draws, scaled, strict=True)]
        return [v * (1.0 + level * (-1.0 + 2.0 * d)) for v, d in zip(values, draws, strict=True)]
