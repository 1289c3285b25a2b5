"""Pictures of an imitation game: the arm, the demonstration and the imitation in the world frame.

## Description

:func:`render_game` draws one frame of a game as a 3-D plot and returns it as an RGB image, for
``render_mode="rgb_array"`` and for videos. It shows

* the arm (:meth:`imitation_env.robot.Arm.link_points`) as grey links, its foot as a square and
  its joint axes and gripper point as dots, when ``joints`` are given; with ``bases`` (the
  ``"facing"`` layout's placements) every agent's arm, each at its own base;
* the initiator's demonstration (blue) and the imitator's imitation (orange) as gripper
  trajectories, world frame, each with a filled circle at its start and a small cross at its end;
* the table (z = 0) as a light square under the workspace, and a legend.

The axes are in metres, world frame (x forward, y left, z up), and their limits are the arm's
workspace bounding box (``workspace_low`` / ``workspace_high``, a little padded; with ``bases``,
the box around every base's workspace box in the world frame) whatever is drawn, with equal scale
on the three axes, so that successive frames are comparable. :func:`scene` is that geometry.

## Implementation

Matplotlib's Agg backend through ``matplotlib.figure.Figure`` and ``FigureCanvasAgg``: no pyplot,
so no global figure registry, no GUI, and nothing left open between calls (the figure is cleared
and dropped at the end of every call).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MultipleLocator
from mpl_toolkits.mplot3d import Axes3D

from imitation_env import checks
from imitation_env.robot import Arm
from imitation_env.vision import Camera

__all__ = ["ARM_COLOUR", "DEMONSTRATION_COLOUR", "IMITATION_COLOUR", "render_game", "scene"]

DEMONSTRATION_COLOUR = "#1f77b4"
IMITATION_COLOUR = "#ff7f0e"
ARM_COLOUR = "0.45"
_DPI = 100
_PAD = 0.03  # m of air around the workspace box, so that markers on its faces are not clipped


def _as_path(value: np.ndarray | None, name: str) -> np.ndarray | None:
    if value is None:
        return None
    try:
        path = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a (T, 3) array of points (m) or None") from error
    if path.ndim != 2 or path.shape[1] != 3 or path.shape[0] < 1:
        raise ValueError(f"{name} must have shape (T, 3) with T >= 1, got {path.shape}")
    if not np.isfinite(path).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return path


def _as_size(size: tuple[int, int]) -> tuple[int, int]:
    try:
        width, height = size
    except (TypeError, ValueError) as error:
        raise ValueError(f"size must be a (width, height) pair of pixels, got {size!r}") from error
    return checks.integer("width (pixels)", width, 64), checks.integer(
        "height (pixels)", height, 64
    )


def scene(
    arm: Arm, joints: np.ndarray | None, bases: Sequence[Camera] | None = None
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Return what :func:`render_game` draws besides the trajectories: ``(skeletons, low, high)``.

    ``skeletons``: each arm's :meth:`~imitation_env.robot.Arm.link_points`, world frame, m (none
    when ``joints`` is None); ``low``, ``high`` (3,): the axes' limits, m (z from the table, 0).
    ``bases`` None: one arm, its base the world frame, ``joints`` (5,) rad. Else one base per arm
    (:attr:`imitation_env.vision.Placement.base`: base frame -> world frame) and ``joints``
    (len(bases), 5), each arm's posture in its own base frame. Raises ``ValueError`` on
    malformed input.
    """
    if not isinstance(arm, Arm):
        raise ValueError(f"arm must be an Arm, got {type(arm).__name__}")
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=bool)
    box = np.where(corners, arm.workspace_high, arm.workspace_low)  # the workspace box's corners
    if bases is None:
        postures = None if joints is None else [joints]
        places: list[Camera | None] = [None]
    else:
        places = list(bases)
        if not places or not all(isinstance(base, Camera) for base in places):
            raise ValueError("bases must be a non-empty sequence of Camera (base -> world maps)")
        try:
            postures = None if joints is None else list(np.asarray(joints, dtype=np.float64))
        except (TypeError, ValueError) as error:
            raise ValueError(
                "joints must be a numeric (agents, 5) array of angles (rad)"
            ) from error
        if postures is not None and len(postures) != len(places):
            raise ValueError(
                f"joints must have one posture per base ({len(places)}), got {len(postures)}"
            )
    skeletons = []
    for k, base in enumerate(places):
        if postures is not None:
            points = arm.link_points(postures[k])
            skeletons.append(points if base is None else base.to_camera(points))
    world = np.concatenate([box if base is None else base.to_camera(box) for base in places])
    low = world.min(axis=0) - _PAD
    high = world.max(axis=0) + _PAD
    low[2] = 0.0  # show the table itself as the floor of the picture
    return skeletons, low, high


def render_game(
    arm: Arm,
    joints: np.ndarray | None,
    demonstration: np.ndarray | None,
    imitation: np.ndarray | None,
    title: str = "",
    size: tuple[int, int] = (640, 480),
    bases: Sequence[Camera] | None = None,
) -> np.ndarray:
    """Return a picture of the game: an (H, W, 3) uint8 RGB image with ``size = (W, H)`` pixels.

    ``joints`` (5,), rad: the arm's posture to draw, or None for no arm; with ``bases``, one base
    per agent and ``joints`` (agents, 5), every arm at its own base (:func:`scene`).
    ``demonstration`` and ``imitation``: gripper trajectories (T, 3), world frame, m, or None.
    Raises ``ValueError`` on malformed or non-finite input.
    """
    skeletons, low, high = scene(arm, joints, bases)
    demonstration = _as_path(demonstration, "demonstration")
    imitation = _as_path(imitation, "imitation")
    width, height = _as_size(size)
    if not isinstance(title, str):
        raise ValueError(f"title must be a str, got {type(title).__name__}")

    # +0.5 px: Agg truncates the figure's size in pixels, and w / dpi * dpi may round below w.
    figure = Figure(figsize=((width + 0.5) / _DPI, (height + 0.5) / _DPI), dpi=_DPI)
    canvas = FigureCanvasAgg(figure)
    try:
        _draw(figure, skeletons, low, high, demonstration, imitation, title)
        canvas.draw()
        image = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    finally:
        figure.clear()
        del canvas, figure
    # Guard against a backend that rounds the pixel size differently: crop or pad with white.
    if image.shape[:2] != (height, width):
        fitted = np.full((height, width, 3), 255, dtype=np.uint8)
        h, w = min(height, image.shape[0]), min(width, image.shape[1])
        fitted[:h, :w] = image[:h, :w]
        image = fitted
    return image


def _draw(
    figure: Figure,
    skeletons: list[np.ndarray],
    low: np.ndarray,
    high: np.ndarray,
    demonstration: np.ndarray | None,
    imitation: np.ndarray | None,
    title: str,
) -> None:
    # Fill the figure: the 3-D axes get the whole canvas, the title and legend sit inside it.
    # Layers in drawing order (table, arm, trajectories, markers) rather than by depth, so that the
    # start and end markers are never hidden behind the arm.
    ax = Axes3D(figure, (0.0, -0.06, 1.0, 1.04 if title else 1.1), computed_zorder=False)
    figure.add_axes(ax)
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect((high[0] - low[0], high[1] - low[1], high[2] - low[2]), zoom=1.0)
    ax.view_init(elev=22, azim=-58)
    ax.set_xlabel("x (m)", labelpad=2)
    ax.set_ylabel("y (m)", labelpad=2)
    ax.set_zlabel("z (m)", labelpad=2)
    ax.tick_params(labelsize=7, pad=0)
    ax.xaxis.set_major_locator(MultipleLocator(0.2))
    ax.yaxis.set_major_locator(MultipleLocator(0.2))
    ax.zaxis.set_major_locator(MultipleLocator(0.1))
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_pane_color((0.97, 0.97, 0.97, 1.0))

    # The table under the workspace.
    xs, ys = np.meshgrid([low[0], high[0]], [low[1], high[1]])
    ax.plot_surface(xs, ys, np.zeros_like(xs), color="#d9cbb3", alpha=0.35, linewidth=0, zorder=0)

    handles = []
    for skeleton in skeletons:
        ax.plot(*skeleton.T, color=ARM_COLOUR, linewidth=5, solid_capstyle="round", zorder=1)
        ax.scatter(*skeleton[:1].T, color="0.25", s=90, marker="s", depthshade=False, zorder=2)
        ax.scatter(*skeleton[1:].T, color="0.15", s=22, depthshade=False, zorder=2)
    if skeletons:
        handles.append(Line2D([], [], color=ARM_COLOUR, linewidth=5, label="arm"))
    for path, colour, label in (
        (demonstration, DEMONSTRATION_COLOUR, "demonstration"),
        (imitation, IMITATION_COLOUR, "imitation"),
    ):
        if path is None:
            continue
        ax.plot(*path.T, color=colour, linewidth=2.2, zorder=3)
        marker_style: dict[str, Any] = {"color": colour, "depthshade": False, "zorder": 4}
        ax.scatter(*path[0], s=45, edgecolors="black", linewidths=0.6, **marker_style)
        ax.scatter(*path[-1], s=40, marker="x", linewidths=1.8, **marker_style)
        handles.append(Line2D([], [], color=colour, linewidth=2.2, label=label))
    if demonstration is not None or imitation is not None:
        line_style: dict[str, Any] = {"color": "0.5", "linestyle": "", "markeredgecolor": "black"}
        handles.append(Line2D([], [], marker="o", label="start", **line_style))
        handles.append(Line2D([], [], marker="x", markeredgewidth=1.8, label="end", **line_style))
    if handles:
        # In figure coordinates, below the title and clear of the 3-D box's top-left corner.
        figure.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(0.01, 0.93), fontsize=8,
            framealpha=0.9,
        )  # fmt: skip
    if title:
        figure.suptitle(title, fontsize=11, y=0.985)
