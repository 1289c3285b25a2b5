"""One agent's body: its arm, its camera, its noise, and its own random stream.

The paper assumes that "given an action, the agent can obtain the associated observation, simply by
executing the action and observing the result" (section 2.1). A :class:`Body` is that ability, given
to every agent by the environment (``env.unwrapped.body(agent)``) so that reference policies can build
their action categories without reaching into the game.

* ``execute(action)``: the commanded gripper start and end points (action frame = world frame, metres)
  are perturbed by the execution noise, mapped onto the reachable set, and the arm moves between them
  in joint space. Returns the executed gripper trajectory, world frame, ``(T, 3)`` float64.
* ``observe(trajectory)``: the trajectory as this agent's stereo camera reports it: the camera's rigid
  transform, then the observation noise, then clipping to ``OBSERVATION_BOUND``. ``(T, 3)`` float32,
  camera frame.
* ``to_action_frame(points)``: the calibration, camera frame -> action frame. Only a calibrated agent
  has it (section 5: without calibration the agent "must never calculate what action caused a given
  observation"); an uncalibrated body raises :class:`CalibrationError`.

The environment uses the same code to execute and observe the motions of a game, each body with the
game's random stream; the body's own stream (used when a policy calls it) is separate, so a policy that
rehearses its categories never changes what happens in the game.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import ArrayLike

from imitation_env.noise import Noise, NoiseAnchor, perturb_kernel, perturb_point
from imitation_env.robot import Arm
from imitation_env.vision import OBSERVATION_BOUND, Camera, _as_points

__all__ = ["ACTION_SIZE", "Body", "CalibrationError"]

ACTION_SIZE = 6  # gripper start (x, y, z) then end (x, y, z), action frame, metres


@numba.njit(cache=True)
def _seen(rotated, translation, draws, code, level, extent, reach, centre, bound, out):
    # What observe() computes after the camera's rotation, fused into one pass over the points
    # (N, 3): the camera's translation (Camera.to_camera: (p @ R^T) + t), the observation noise
    # (noise.perturb_point, the one implementation of every noise formula), the clip to
    # [-bound, bound] (numpy's clip: min(max(x, -b), b) for finite x) and the float64 -> float32
    # rounding of astype. Every value goes through the same IEEE operations in the same order as
    # the numpy version (compiled without fast-math: no reassociation, no FMA contraction); the
    # tests compare both bit for bit.
    low = -bound
    for i in range(rotated.shape[0]):
        x, y, z = perturb_point(
            rotated[i, 0] + translation[0], rotated[i, 1] + translation[1],
            rotated[i, 2] + translation[2], draws[i, 0], draws[i, 1], draws[i, 2],
            code, level, extent, reach, centre,
        )  # fmt: skip
        for j, v in enumerate((x, y, z)):
            v = v if v > low else low
            v = v if v < bound else bound
            out[i, j] = v


class CalibrationError(RuntimeError):
    """Raised when an uncalibrated agent asks for the map from observations to actions."""


class Body:
    """An agent's arm, camera and noise, with its own seeded random stream."""

    def __init__(
        self,
        arm: Arm,
        camera: Camera,
        num_samples: int,
        execution_noise: Noise,
        observation_noise: Noise,
        calibrated: bool,
        rng: np.random.Generator,
    ) -> None:
        self.arm = arm
        self.num_samples = int(num_samples)
        self.calibrated = bool(calibrated)
        self.execution_noise = execution_noise
        self.observation_noise = observation_noise
        self._camera = camera
        self._rng = rng
        # The physical set-up the noise refers to: in the world (action) frame for the execution,
        # in this agent's camera frame for the observation (the same optical centre, moved).
        world = NoiseAnchor.of_arm(arm)
        self._execution_arguments = execution_noise.kernel_arguments(world, role="execution")
        self._observation_arguments = observation_noise.kernel_arguments(
            world.moved(camera.rotation, camera.translation), role="observation"
        )

    @property
    def rng(self) -> np.random.Generator:
        """The body's own random stream (also the one a reference policy draws its choices from)."""
        return self._rng

    def execute(self, action: ArrayLike, rng: np.random.Generator | None = None) -> np.ndarray:
        """Execute ``action`` (6,) on the arm; return the gripper trajectory ``(T, 3)``, world frame, m.

        ``rng`` defaults to the body's own stream; the environment passes the game's stream.
        """
        rng = self._rng if rng is None else rng
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        try:
            action = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError("action must be a numeric array of shape (6,)") from error
        if action.shape != (ACTION_SIZE,):
            raise ValueError(
                f"action must have shape (6,) (start xyz, end xyz), got {action.shape}"
            )
        if not np.isfinite(action).all():
            raise ValueError(f"action must be finite (no NaN or inf), got {action}")
        return self._execute_unchecked(action, rng)

    def _execute_unchecked(self, action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """:meth:`execute` of a finite float64 ``(6,)`` action with a Generator, without re-checks.

        Internal fast path: the environment calls it with actions its own ``check_action`` has
        already validated (the noise and the arm would only repeat those checks).
        """
        targets = np.empty((2, 3))
        perturb_kernel(
            action.reshape(2, 3), rng.random((2, 3)), *self._execution_arguments, targets
        )
        x0, y0, z0, x1, y1, z1 = targets.ravel().tolist()
        return self.arm._trajectory_unchecked(x0, y0, z0, x1, y1, z1, self.num_samples)

    def observe(self, trajectory: ArrayLike, rng: np.random.Generator | None = None) -> np.ndarray:
        """Return ``trajectory`` (world frame) as this agent's camera sees it: ``(T, 3)`` float32, m."""
        rng = self._rng if rng is None else rng
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        points = _as_points(trajectory, "trajectory")  # the camera's own check: (..., 3), finite
        return self._observe_unchecked(points, rng)

    def _observe_unchecked(self, trajectory: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """:meth:`observe` of a finite float64 ``(..., 3)`` world-frame array, without re-checks.

        Internal fast path for trajectories the arm has just computed (finite by construction).
        """
        # Same steps as to_camera, perturb, np.clip and astype(np.float32): the rotation (the same
        # numpy call) and the random draws by numpy, the rest fused in _seen.
        camera = self._camera
        rotated = camera._rotate(trajectory)
        draws = rng.random(rotated.shape)
        out = np.empty(rotated.shape, dtype=np.float32)
        _seen(
            rotated.reshape(-1, 3), camera.translation, draws.reshape(-1, 3),
            *self._observation_arguments, OBSERVATION_BOUND, out.reshape(-1, 3),
        )  # fmt: skip
        return out

    def execute_and_observe(self, action: ArrayLike) -> np.ndarray:
        """Execute ``action`` and observe it with the body's own stream: ``(T, 3)`` float32, camera frame."""
        return self._observe_unchecked(self.execute(action), self._rng)

    def to_action_frame(self, points: ArrayLike) -> np.ndarray:
        """Map camera-frame points ``(..., 3)`` to the action frame (float64, m); calibrated agents only."""
        if not self.calibrated:
            raise CalibrationError(
                "this agent is uncalibrated: its observation and action spaces are not related by a "
                "known transform (paper, section 5)"
            )
        return self._camera.to_world(np.asarray(points, dtype=np.float64))

    def random_action(self) -> np.ndarray:
        """Return a random action (6,): two reachable gripper points, action frame, m."""
        return self.arm.sample_reachable(self._rng, 2).reshape(ACTION_SIZE)
