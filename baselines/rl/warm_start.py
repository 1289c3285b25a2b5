"""A warm start for any PyTorch actor on the discrimination task: each intent at a motion of its own.

With ``intents=M`` the environment gives a learned initiator the random draw the paper's agents
make, but a freshly initialised network hardly depends on that input: every intent starts at nearly
the same motion, and one motion earns ``log2(1) = 0`` bits. Whether a trainer needs the warm
start depends on the trainer (``docs/LEARNED.md``): SB3's own PPO on the environment's flat modes
kept 8 motions without it; RLlib's PPO ended at 1 motion without it and 7-8 with it, BenchMARL's
MAPPO at 3-7 without and 8 with, and ``train_marl_discrimination.py``'s shared IPPO at 2-3
without and 6-8 with. :func:`warm_start` does what the
paper's random category invention does, once, before training: it fits the actor so that intent
``k`` demonstrates a random reachable motion of its own, and leaves every other turn where it was.

It takes the deterministic action of any PyTorch actor as a callable, so it serves TorchRL,
BenchMARL, Stable-Baselines3 and RLlib modules alike::

    from baselines.rl.warm_start import warm_start

    # Stable-Baselines3: the Gaussian's mean, before clipping
    warm_start(lambda obs: model.policy.get_distribution(obs).distribution.mean,
               model.policy.parameters(), num_agents=2, intents=8, num_samples=10)

The observations are the environment's flat ones (``parallel_env(obs_type="flat",
action_type="normalized", intents=M)``, the layout every MARL library sees), gathered from random
play of the game; the targets are :func:`baselines.rl.marl.intent_motions`, the fit
:func:`baselines.rl.marl.fit_intents`. torch is imported when it runs (the ``rl`` extra).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from baselines.rl.marl import MarlConfig, fit_intents, intent_motions, intent_observations
from imitation_env import checks

__all__ = ["warm_start"]


def warm_start(
    mean: Callable[[Any], Any],
    parameters: Iterable[Any],
    *,
    num_agents: int = 2,
    intents: int = 8,
    num_samples: int = 10,
    groups: int = 1,
    seed: int = 0,
    steps: int = 400,
    learning_rate: float = 3e-3,
) -> float:
    """Fit an actor so that each intent demonstrates a distinct reachable motion; return the residual.

    ``mean(observations)``: the actor's deterministic action in ``[-1, 1]`` for a float32 tensor of
    flat observations ``(n, 14 + 3 T + M)``, as a tensor ``(n, 7)`` (one network for every seat)
    or ``(n, groups, 7)`` (``groups`` networks, e.g. one per agent), with gradients to
    ``parameters``. ``num_agents``, ``intents`` (M >= 2) and ``num_samples`` (T) are the
    environment's arguments the actor trains on; ``seed`` draws the motions and the random play
    (the same seed, the same warm start). Adam for ``steps`` steps at ``learning_rate`` on the
    mean squared error (:func:`baselines.rl.marl.fit_intents`). Returns the root mean square
    distance, in normalised action units, between the motions demonstrated after the fit and
    their targets.
    """
    if not callable(mean):
        raise TypeError(f"mean must be callable, got {type(mean).__name__}")
    checks.integer("groups", groups, 1)
    checks.integer("steps", steps, 1)
    checks.number("learning_rate", learning_rate, 0.0, low_open=True)
    config = MarlConfig(
        num_agents=checks.integer("num_agents", num_agents, 2),
        intents=checks.integer("intents", intents, 2),
        num_samples=checks.integer("num_samples", num_samples, 2),
        seed=checks.integer("seed", seed, 0),
        intent_init=True,
    )

    def grouped(observations: Any) -> Any:
        action = mean(observations)
        return action.unsqueeze(1) if action.dim() == 2 else action

    return fit_intents(
        grouped,
        parameters,
        *intent_observations(config),
        intent_motions(config, groups),
        steps=steps,
        learning_rate=learning_rate,
    )
