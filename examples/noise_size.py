"""How large 5% noise is under each reading: RMS gripper displacement (cm), world frame.

Execution noise on 2000 reachable points; observation noise on 500 of them seen through each of 500
random agent cameras (``Camera.random``, as the environment draws them), mapped back to the world
frame. Per mode: the execution RMS, the observation RMS averaged over the cameras, and its range
over the cameras (for ``"physical"`` the range is the sampling spread of the points and draws
only: its noise does not depend on the camera frame; for ``"relative"`` it is the frame's doing).

    python examples/noise_size.py
"""

from __future__ import annotations

import numpy as np

from imitation_env.noise import Noise, NoiseAnchor
from imitation_env.robot import Arm
from imitation_env.vision import Camera


def main() -> None:
    """Print the markdown table (module docstring)."""
    arm = Arm()
    anchor = NoiseAnchor.of_arm(arm)
    rng = np.random.default_rng(0)
    points = arm.sample_reachable(rng, 2000)
    print("| mode | execution RMS (cm) | observation RMS (cm), mean over cameras | range |")
    print("|---|---|---|---|")
    for mode in ("physical", "range", "relative"):
        noise = Noise(0.05, mode)
        moved = noise.perturb(points, anchor, rng, role="execution") - points
        execution = np.sqrt(np.mean(np.sum(moved**2, axis=1))) * 100
        per_camera = []
        for _ in range(500):
            camera = Camera.random(rng, max_translation=0.5)
            seen = noise.perturb(
                camera.to_camera(points[:500]),
                anchor.moved(camera.rotation, camera.translation),
                rng,
                role="observation",
            )
            error = camera.to_world(seen) - points[:500]
            per_camera.append(np.sqrt(np.mean(np.sum(error**2, axis=1))) * 100)
        rms = np.array(per_camera)
        print(
            f"| {mode} | {execution:.2f} | {rms.mean():.2f} | {rms.min():.2f} - {rms.max():.2f} |"
        )


if __name__ == "__main__":
    main()
