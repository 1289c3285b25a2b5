"""The reproduction of the paper's figures 2-6: experiments, metrics, summary, figures, runner.

* :mod:`baselines.reproduction.experiments`: the paper's experiments and ``run_once``.
* :mod:`baselines.reproduction.metrics`: category distance (eq. 1), category variance (eq. 2), ECV.
* :mod:`baselines.reproduction.runner`: ``imitation-game reproduce``'s driver.
* :mod:`baselines.reproduction.summary`: the paper's numbers beside ours.
* :mod:`baselines.reproduction.figures`: the figures in the layout of figures 2-6.
* :mod:`baselines.reproduction.runs`: the run function and parameter schema of sweeps.
"""
