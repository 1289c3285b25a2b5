"""A learned repertoire that can grow: the motions of merged intents drawn anew during training.

The paper's agents keep inventing: "with a small probability (e.g. 0.02) new random action
categories are added to their repertoire", and categories that are not imitated are removed
(section 3), so a repertoire outgrows its start. A learned initiator with ``intents=M`` has ``M``
slots for motions, filled once by the intent initialisation (:func:`baselines.rl.marl.fit_intents`);
PPO may then merge two intents into one motion, and nothing in the gradient pulls them apart
again (a demonstration that strays from its motion is a singleton of the window, worth 0 bits).

:class:`Invention` measures and, if asked, regrows that repertoire:

* the *intent repertoire* is read from the actor, not from play: each intent's deterministic
  motion (the actor's mean at that intent's ``DEMONSTRATE`` observations of the training game,
  :func:`baselines.rl.marl.intent_observations`, averaged), executed noise-free, clustered by
  single linkage at the game's same-motion threshold
  (:func:`baselines.reproduction.population.motion_labels`); :meth:`Invention.distinct` counts the
  clusters;
* with ``MarlConfig.invent_every = F`` frames, every ``F`` frames of training (not at its end)
  :meth:`Invention.after` draws a fresh random reachable motion (as the initial ones are drawn,
  :func:`baselines.rl.marl.reachable_motions`) for every intent whose motion shares a cluster with
  a lower-numbered intent's, and fits the actor to it (:func:`~baselines.rl.marl.fit_intents`:
  the other intents towards their current motion, every other turn towards its current action).

The invention is scripted, as the paper's is; what is learned is whether the imitators come to
copy the new motions and the initiators keep them apart (``docs/LEARNED.md``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from baselines.reproduction.metrics import TrajectoryDistance, single_threaded
from baselines.reproduction.population import motion_labels
from baselines.rl.marl import (
    MarlConfig,
    fit_intents,
    intent_observations,
    reachable_motions,
    training_action_space,
)
from imitation_env.flat import denormalise_action
from imitation_env.motions import same_motion_threshold
from imitation_env.noise import Noise
from imitation_env.seeding import named_stream

__all__ = ["Invention"]


class Invention:
    """The intent repertoire of one training's actor, and its regrowth every ``invent_every`` frames.

    ``mean(observations)``: the actor's deterministic action ``(n, groups, 7)`` in ``[-1, 1]``
    for a float32 tensor of flat training observations ``(n, D)``, with gradients to
    ``parameters`` (as :func:`~baselines.rl.marl.fit_intents` takes it). Needs
    ``config.intents >= 1``. The fresh motions come from a stream named after ``config.seed``
    alone, so the same training seed invents the same motions. ``start``: the distinct motions
    when it was made; ``current``: after the last :meth:`update`; ``redrawn``: the intents given a
    fresh motion so far.
    """

    def __init__(self, config: MarlConfig, mean: Callable[[Any], Any], parameters: Any) -> None:
        if config.intents < 1:
            raise ValueError("an intent repertoire needs intents >= 1")
        self.config = config
        self.mean = mean
        self.parameters = list(parameters)
        self.observations, self.intents = intent_observations(config, episodes=4)
        self.space = training_action_space(config)
        noise = Noise(config.execution_noise, config.noise_mode)
        self.threshold = same_motion_threshold(noise, config.num_samples)
        self.distance = TrajectoryDistance(num_samples=config.num_samples)
        self.rng = named_stream(config.seed, 0x1A7)  # apart from the initial motions' stream
        self.next = config.invent_every
        self.redrawn = 0
        self.start = self.current = self.distinct()

    def motions(self) -> np.ndarray:
        """Return each intent's deterministic motion ``(groups, intents, 6)``, normalised units."""
        import torch

        with torch.no_grad():
            actions = self.mean(torch.as_tensor(self.observations)).numpy()
        out = np.empty((actions.shape[1], self.config.intents, 6), dtype=np.float32)
        for k in range(self.config.intents):
            out[:, k] = actions[self.intents == k, :, :6].mean(axis=0)
        return out

    def labels(self, motions: np.ndarray) -> np.ndarray:
        """Return the distinct-motion label ``(groups, intents)`` of normalised ``motions``, one
        clustering over every group's intents (a label shared across groups is a shared motion)."""
        flat = motions.reshape(-1, 6)
        metres = np.stack(
            [denormalise_action(np.append(m, 0.0), self.space)[:6] for m in flat]
        ).astype(np.float64)
        # one thread: launching numba's pool would set the training's torch thread count to its own
        with single_threaded():
            labels, _ = motion_labels(metres, self.threshold, self.distance)
        return labels.reshape(motions.shape[:2])

    def distinct(self) -> int:
        """Return how many distinct motions the actor's intents demonstrate now (all groups)."""
        return int(self.labels(self.motions()).max()) + 1

    def after(self, frames: int) -> int:
        """Regrow the repertoire if ``frames`` (environment steps trained so far) reached the next
        ``invent_every``; return how many intents were drawn anew (0 when none was due). Nothing is
        invented once ``frames`` reaches ``config.frames``: a motion drawn then would go untrained."""
        if not self.config.invent_every or frames < self.next or frames >= self.config.frames:
            return 0
        while self.next <= frames:
            self.next += self.config.invent_every
        motions = self.motions()
        labels = self.labels(motions)
        targets = motions.copy()
        redrawn = 0
        for group in range(len(motions)):
            seen: set[int] = set()
            for k in range(self.config.intents):
                if int(labels[group, k]) in seen:
                    targets[group, k] = reachable_motions(self.rng, 1, self.space)[0]
                    redrawn += 1
                seen.add(int(labels[group, k]))
        if redrawn:
            fit_intents(self.mean, self.parameters, self.observations, self.intents, targets)
        self.redrawn += redrawn
        return redrawn

    def update(self, frames: int) -> int:
        """After a batch: :meth:`after` (regrow if due), then return the distinct motions now
        (also kept as ``current``)."""
        self.after(frames)
        self.current = self.distinct()
        return self.current
