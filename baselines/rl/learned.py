"""Learned policies as :class:`~baselines.agents.policy.Policy` objects: Stable-Baselines3 and RLlib.

A model trained on a role environment (:class:`~baselines.rl.role_env.RoleEnv`), on the environment's
``obs_type="flat", action_type="normalized"`` mode or on the flat-seat wrappers
(:class:`~imitation_env.flat.FlatSeats`, :class:`~imitation_env.flat.FlatSeatsParallel`; these
three are ``role="any"``) sees the game through a :class:`~imitation_env.flat.RoleCodec`. The adapters here
apply the same codec, so the model plays any seat of the AEC game (:func:`baselines.agents.rollout.rollout`,
:func:`baselines.reproduction.experiments.run_once`) next to the paper's agents and the random policy:

* at a turn of its role (``codec.phases``) the model gets the encoded observation and its action is
  decoded into the game's (7,) action (clipped into the box, so it is always valid);
* the imitator's FEEDBACK turn (the game reads nothing) gets a neutral action;
* turns outside its role (random pairing) go to ``other_roles`` (a Policy, e.g. the paper's agent),
  or get a neutral action when none is given (a neutral motion is the action box's origin).

:class:`SB3Policy` wraps any object with Stable-Baselines3's ``predict(observation,
deterministic=...)``; :meth:`SB3Policy.load` loads a saved model. :class:`RLlibPolicy` wraps an
RLlib ``RLModule`` of the new API stack (``forward_inference``; deterministic actions are the mean
of the Gaussian) or anything with ``compute_single_action`` (the old stack's ``Policy``);
:meth:`RLlibPolicy.from_checkpoint` restores one module of an ``Algorithm`` checkpoint.
Stable-Baselines3, torch and Ray are imported only when used (they are optional extras).
Learned policies have no action categories: ``categories()`` is ``None``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from baselines.agents.policy import Policy
from imitation_env.body import Body
from imitation_env.flat import RoleCodec
from imitation_env.imitation_game_v0 import Phase, make_action

__all__ = ["CodecPolicy", "RLlibPolicy", "SB3Policy"]


class CodecPolicy(Policy):
    """Base of the adapters: a codec between the game and a model of one role (module docstring)."""

    def __init__(
        self,
        role: str = "imitator",
        frame: str = "action",
        deterministic: bool = True,
        other_roles: Policy | None = None,
    ) -> None:
        """``role``/``frame``: as the model was trained (see :class:`RoleCodec`)."""
        RoleCodec(role, 2, spaces.Box(-1.0, 1.0, (7,), dtype=np.float32), frame)  # validates
        if other_roles is not None and not isinstance(other_roles, Policy):
            raise ValueError(f"other_roles must be a Policy, got {type(other_roles).__name__}")
        self.role = role
        self.frame = frame
        self.deterministic = bool(deterministic)
        self.other_roles = other_roles
        self.codec: RoleCodec | None = None

    def bind(self, agent: str, body: Body, action_space: spaces.Box) -> None:
        """Seat the model as ``agent``; builds the codec for this body's T and the action box."""
        super().bind(agent, body, action_space)
        self.codec = RoleCodec(self.role, body.num_samples, action_space, self.frame)
        expected = self.model_observation_shape()
        if expected is not None and tuple(expected) != self.codec.observation_space.shape:
            raise ValueError(
                f"the model observes shape {tuple(expected)}, but role={self.role!r} with "
                f"T={body.num_samples} gives {self.codec.observation_space.shape}: "
                "was it trained with another role or number of samples?"
            )
        if self.other_roles is not None:
            self.other_roles.bind(agent, body, action_space)

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """Return the game's action (7,) float32 for this seat's turn (see the module docstring)."""
        if self.codec is None:
            raise ValueError(f"{type(self).__name__} is not bound: call bind(agent, body, space)")
        phase = int(observation["phase"])
        if phase in self.codec.phases:
            encoded = self.codec.encode(observation, self.body)
            return self.codec.decode(self.predict(encoded), phase)
        if self.other_roles is not None and not (
            self.role == "imitator" and phase == Phase.FEEDBACK
        ):
            return self.other_roles.act(observation)
        return np.clip(make_action(), self.action_space.low, self.action_space.high)

    def predict(self, observation: np.ndarray) -> np.ndarray:
        """Return the model's role action for an encoded observation (role action box)."""
        raise NotImplementedError

    def model_observation_shape(self) -> tuple[int, ...] | None:
        """Return the observation shape the model expects, if it says (checked at bind)."""
        return None


class SB3Policy(CodecPolicy):
    """A Stable-Baselines3 model (``predict``) playing one role of one seat."""

    def __init__(
        self,
        model: Any,
        role: str = "imitator",
        frame: str = "action",
        deterministic: bool = True,
        other_roles: Policy | None = None,
    ) -> None:
        """``model``: e.g. a trained ``stable_baselines3.PPO`` (anything with ``predict``)."""
        if not callable(getattr(model, "predict", None)):
            raise ValueError(f"model must have a predict() method, got {type(model).__name__}")
        super().__init__(role, frame, deterministic, other_roles)
        self.model = model

    @classmethod
    def load(
        cls,
        path: str | Path,
        role: str = "imitator",
        frame: str = "action",
        algorithm: str = "PPO",
        deterministic: bool = True,
        other_roles: Policy | None = None,
    ) -> SB3Policy:
        """Return the policy of a model saved with ``model.save(path)`` (``algorithm``: an SB3 class
        name, on CPU).

        Load only files you made: Stable-Baselines3's ``.zip`` files hold pickled Python objects,
        and loading one runs whatever code its author put in it. (The package's own checkpoints,
        :func:`baselines.rl.marl.load_population`, hold tensors only and are loaded without
        unpickling code.)
        """
        import stable_baselines3

        algorithm_class = getattr(stable_baselines3, algorithm, None)
        if algorithm_class is None:
            raise ValueError(f"unknown Stable-Baselines3 algorithm {algorithm!r}")
        model = algorithm_class.load(str(path), device="cpu")
        return cls(model, role, frame, deterministic, other_roles)

    def predict(self, observation: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(observation, deterministic=self.deterministic)
        return np.asarray(action, dtype=np.float32)

    def model_observation_shape(self) -> tuple[int, ...] | None:
        space = getattr(self.model, "observation_space", None)
        return None if space is None else space.shape


class RLlibPolicy(CodecPolicy):
    """An RLlib module (new API stack) or policy (old stack) playing one role of one seat."""

    def __init__(
        self,
        module: Any,
        role: str = "any",
        frame: str = "action",
        deterministic: bool = True,
        other_roles: Policy | None = None,
    ) -> None:
        """``module``: an ``RLModule`` (``forward_inference``) or an old-stack ``Policy``."""
        if not (hasattr(module, "forward_inference") or hasattr(module, "compute_single_action")):
            raise ValueError(
                "module must be an RLlib RLModule (forward_inference) or Policy "
                f"(compute_single_action), got {type(module).__name__}"
            )
        super().__init__(role, frame, deterministic, other_roles)
        self.module = module

    @classmethod
    def from_checkpoint(
        cls,
        checkpoint: str | Path,
        module_id: str = "shared",
        role: str = "any",
        frame: str = "action",
        deterministic: bool = True,
        other_roles: Policy | None = None,
    ) -> RLlibPolicy:
        """Restore module ``module_id`` from an ``Algorithm.save()`` checkpoint (new API stack)."""
        from ray.rllib.core import COMPONENT_LEARNER, COMPONENT_LEARNER_GROUP, COMPONENT_RL_MODULE
        from ray.rllib.core.rl_module.rl_module import RLModule

        path = (
            Path(checkpoint)
            / COMPONENT_LEARNER_GROUP
            / COMPONENT_LEARNER
            / COMPONENT_RL_MODULE
            / module_id
        )
        if not path.exists():
            raise ValueError(f"no RLModule {module_id!r} in checkpoint {checkpoint} ({path})")
        return cls(RLModule.from_checkpoint(path), role, frame, deterministic, other_roles)

    def predict(self, observation: np.ndarray) -> np.ndarray:
        if not hasattr(self.module, "forward_inference"):
            action = self.module.compute_single_action(observation, explore=not self.deterministic)
            return np.asarray(action[0], dtype=np.float32)
        import torch

        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.from_numpy(observation[None])})
            dist = self.module.get_inference_action_dist_cls().from_logits(
                out["action_dist_inputs"]
            )
            if self.deterministic:
                dist = dist.to_deterministic()
            return dist.sample()[0].numpy().astype(np.float32)
