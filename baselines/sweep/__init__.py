"""Sweeps: many runs of the paper's experiments over parameter grids, locally or on Ray, resumable.

* :mod:`baselines.sweep.spec`: the sweep spec (TOML or flags), checked before anything runs, and
  the runs it expands to, each with a stable key and a seed derived from it.
* :mod:`baselines.sweep.runs`: the default run function (one :func:`baselines.experiments.run_once`)
  and the parameters a spec may set, introspected from the environment and the experiments.
* :mod:`baselines.sweep.store`: one atomically written file per finished run; resume by skipping.
* :mod:`baselines.sweep.backends`: local processes, Ray tasks or serial; the driver and progress.
* :mod:`baselines.sweep.report`: mean and std per grid point, and plots.
* :mod:`baselines.sweep.cli`: ``imitation-game sweep`` and ``imitation-game sweep-report``.

Spec files for the questions the paper leaves open are in ``sweeps/`` at the repository's root.
"""
