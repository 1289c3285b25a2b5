"""Sweeps: many runs of the paper's experiments over parameter grids, locally or on Ray, resumable.

* :mod:`baselines.sweep.spec`: the sweep spec (TOML or flags), checked before anything runs, and
  the runs it expands to, each with a stable key and a seed derived from it.
* :mod:`baselines.sweep.store`: one atomically written file per finished run; resume by skipping.
* :mod:`baselines.sweep.backends`: local processes, Ray tasks or serial; the driver and progress.
* :mod:`baselines.sweep.report`: mean and std per grid point, and plots.
* the run function of the paper's experiments is :mod:`baselines.reproduction.runs`; the
  ``imitation-game sweep`` and ``sweep-report`` commands are in :mod:`baselines.cli`.

Spec files for the questions the paper leaves open are in ``sweeps/`` at the repository's root.
"""
