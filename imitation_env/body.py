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

import numpy as np
from numpy.typing import ArrayLike

from imitation_env.noise import Noise
from imitation_env.robot import Arm
from imitation_env.vision import OBSERVATION_BOUND, Camera

__all__ = ["Body", "CalibrationError", "ACTION_SIZE"]

ACTION_SIZE = 6  # gripper start (x, y, z) then end (x, y, z), action frame, metres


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
        self._extent = arm.workspace_high - arm.workspace_low

    @property
    def rng(self) -> np.random.Generator:
        """The body's own random stream (also the one a reference policy draws its choices from)."""
        return self._rng

    def execute(self, action: ArrayLike, rng: np.random.Generator | None = None) -> np.ndarray:
        """Execute ``action`` (6,) on the arm; return the gripper trajectory ``(T, 3)``, world frame, m.

        ``rng`` defaults to the body's own stream; the environment passes the game's stream.
        """
        rng = self._rng if rng is None else rng
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (ACTION_SIZE,):
            raise ValueError(
                f"action must have shape (6,) (start xyz, end xyz), got {action.shape}"
            )
        targets = self.execution_noise.perturb(action.reshape(2, 3), self._extent, rng)
        return self.arm.trajectory(targets[0], targets[1], self.num_samples)

    def observe(self, trajectory: ArrayLike, rng: np.random.Generator | None = None) -> np.ndarray:
        """Return ``trajectory`` (world frame) as this agent's camera sees it: ``(T, 3)`` float32, m."""
        rng = self._rng if rng is None else rng
        seen = self._camera.to_camera(np.asarray(trajectory, dtype=np.float64))
        seen = self.observation_noise.perturb(seen, self._extent, rng)
        return np.clip(seen, -OBSERVATION_BOUND, OBSERVATION_BOUND).astype(np.float32)

    def execute_and_observe(self, action: ArrayLike) -> np.ndarray:
        """Execute ``action`` and observe it with the body's own stream: ``(T, 3)`` float32, camera frame."""
        return self.observe(self.execute(action))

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
