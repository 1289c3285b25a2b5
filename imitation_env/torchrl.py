"""The vector game as one batched TorchRL env: ``ImitationGameTorchRLEnv``.

Needs the ``marl`` extra (``pip install "imitation-env[marl]"``: TorchRL, tensordict, torch)::

    from imitation_env.torchrl import ImitationGameTorchRLEnv

    env = ImitationGameTorchRLEnv(num_envs=64, num_agents=2, num_samples=10)
    rollout = env.rollout(8)  # batch_size [64, 8]

``ImitationGameTorchRLEnv(num_envs=N, **kwargs)`` is :func:`imitation_env.imitation_game_v0.
vector_env` ``(N, **kwargs)`` as a TorchRL ``EnvBase`` of ``batch_size=[N]``: every copy is stepped
by the vector env's compiled loop, no Python loop runs over the copies. The keys are those of
TorchRL's ``PettingZooWrapper`` over ``parallel_env(obs_type="flat", action_type="normalized")``
with ``return_state=True`` (one group ``"agent"`` of every agent), batched:

* ``("agent", "observation")`` (N, A, D) float32, ``("agent", "action")`` (N, A, 7) float32 in
  ``[-1, 1]`` (only the acting seat's is read; the others' must be finite),
  ``("agent", "reward")`` (N, A, 1) float32;
* ``("agent", "done")``, ``("agent", "terminated")``, ``("agent", "truncated")`` (N, A, 1) bool and
  ``"done"``, ``"terminated"``, ``"truncated"`` (N, 1) bool: an episode ends by truncation
  (``num_games`` games or ``max_cycles`` steps), every agent of a copy together; nothing terminates;
* ``"state"`` (N, S) float32, each copy's ``parallel_env.state()``;
* ``("agent", "active")`` (N, A, 1) bool, the acting mask: True for the seat that acts at the next
  step (exactly one per copy; none in ``"next"`` at the step that ends its episode), so that a
  loss can weight each seat's transition by it (the idle seats' actions change nothing).

Resets: TorchRL's protocol, not the vector env's same-step reset. At the step that ends a copy's
episode, ``("next", ...)`` holds its last observation and state and ``done`` is True; the copy's
next episode starts when TorchRL resets it (``_reset`` True for it, as collectors and
``rollout(break_when_any_done=False)`` do), as if reset with ``seed=None`` (its stream continues).
Inside, the vector env has already started that episode in the step (the same draws): the reset
hands out its first observation. A partial reset may only name copies whose episode has ended (a
``RuntimeError`` otherwise: the vector env resets copies only all together or when they end);
a reset of every copy, or a reset without ``_reset``, resets every copy, except right after
:meth:`~torchrl.envs.EnvBase.set_seed` (which resets the vector env with the seed: copy ``i`` gets
``seed + i``) or when every copy's episode has just ended.

``ImitationGameTorchRLEnv(env=vector_env)`` wraps a vector env already made. ``device``: where the
tensors go (the game runs on the CPU).
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    import torch
    from tensordict import TensorDict, TensorDictBase
    from torchrl.data import Bounded, Categorical, Composite, Unbounded
    from torchrl.envs import EnvBase
except ImportError as error:  # the marl extra is optional: say which one brings it
    raise ImportError(
        f'imitation_env.torchrl needs TorchRL ({error}): pip install "imitation-env[marl]"'
    ) from error

from imitation_env import imitation_game_v0

__all__ = ["GROUP", "ImitationGameTorchRLEnv"]

GROUP = "agent"
"""The one group of every agent, as TorchRL's ``PettingZooWrapper`` names it."""


class ImitationGameTorchRLEnv(EnvBase):
    """N copies of the flat game as one TorchRL env of ``batch_size=[N]`` (see the module docstring)."""

    def __init__(
        self, num_envs: int | None = None, env: Any = None, device: Any = "cpu", **kwargs: Any
    ) -> None:
        if env is None:
            if num_envs is None:
                raise TypeError(
                    "ImitationGameTorchRLEnv needs num_envs (and the game's settings) or env"
                )
            env = imitation_game_v0.vector_env(num_envs, **kwargs)
        elif num_envs is not None or kwargs:
            raise TypeError(
                "ImitationGameTorchRLEnv: pass either env or num_envs and settings, not both"
            )
        self.vector_env = env
        super().__init__(batch_size=torch.Size([env.num_envs]), device=device)
        n, a = env.num_envs, env.num_agents
        self.num_agents = a
        self.possible_agents = list(env.possible_agents)
        self.group_map = {GROUP: list(env.possible_agents)}
        observation = env.single_observation_space
        state = env.state_space
        action = env.single_action_space
        group = (n, a)
        self.observation_spec = Composite(
            {
                GROUP: Composite(
                    {
                        "observation": Bounded(
                            low=_batched(observation.low, group),
                            high=_batched(observation.high, group),
                            shape=(*group, *observation.shape),
                            dtype=torch.float32,
                            device=self.device,
                        ),
                        "active": Categorical(
                            2, shape=(*group, 1), dtype=torch.bool, device=self.device
                        ),
                    },
                    shape=group,
                ),
                "state": Bounded(
                    low=torch.as_tensor(state.low),
                    high=torch.as_tensor(state.high),
                    shape=state.shape,
                    dtype=torch.float32,
                    device=self.device,
                ),
            },
            shape=(n,),
        )
        self.action_spec = Composite(
            {
                GROUP: Composite(
                    {
                        "action": Bounded(
                            low=_batched(action.low, group),
                            high=_batched(action.high, group),
                            shape=(*group, *action.shape),
                            dtype=torch.float32,
                            device=self.device,
                        )
                    },
                    shape=group,
                )
            },
            shape=(n,),
        )
        self.reward_spec = Composite(
            {
                GROUP: Composite(
                    {
                        "reward": Unbounded(
                            shape=(*group, 1), dtype=torch.float32, device=self.device
                        )
                    },
                    shape=group,
                )
            },
            shape=(n,),
        )
        flags = ("done", "terminated", "truncated")
        self.done_spec = Composite(
            {
                **{
                    flag: Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device)
                    for flag in flags
                },
                GROUP: Composite(
                    {
                        flag: Categorical(
                            2, shape=(*group, 1), dtype=torch.bool, device=self.device
                        )
                        for flag in flags
                    },
                    shape=group,
                ),
            },
            shape=(n,),
        )
        self._seed: int | None = None
        # copies whose next episode the vector env started in the step that ended the last one
        self._started = np.zeros(n, dtype=np.bool_)
        self._obs: np.ndarray | None = None

    # -- TorchRL's EnvBase API -------------------------------------------------------------------

    def _set_seed(self, seed: int | None) -> None:
        """Reset the vector env with ``seed`` (copy ``i``: ``seed + i``); the next reset keeps it."""
        self._obs, _ = self.vector_env.reset(seed=seed)
        self._started[:] = True

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = self._reset_mask(tensordict)
        if mask is None or mask.all():
            if not self._started.all() or self._obs is None:
                self._obs, _ = self.vector_env.reset()
        elif (mask & ~self._started).any():
            copies = np.flatnonzero(mask & ~self._started).tolist()
            raise RuntimeError(
                f"copies {copies} are reset in the middle of an episode: a partial reset may "
                "only name copies whose episode has ended (or reset every copy)"
            )
        self._started[:] = False if mask is None else self._started & ~mask
        assert self._obs is not None
        n, a = self.vector_env.num_envs, self.num_agents
        no = torch.zeros((n, 1), dtype=torch.bool, device=self.device)
        agent_no = torch.zeros((n, a, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {
                GROUP: TensorDict(
                    {
                        "observation": self._tensor(self._obs),
                        "active": self._tensor(self.vector_env.active[..., None]),
                        "done": agent_no,
                        "terminated": agent_no.clone(),
                        "truncated": agent_no.clone(),
                    },
                    batch_size=(n, a),
                    device=self.device,
                ),
                "state": self._tensor(self.vector_env.state()),
                "done": no,
                "terminated": no.clone(),
                "truncated": no.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self._started.any():
            copies = np.flatnonzero(self._started).tolist()
            raise RuntimeError(f"copies {copies} ended their episode: reset them before stepping")
        actions = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        obs, rewards, terminations, truncations, infos = self.vector_env.step(actions)
        state = self.vector_env.state()
        active = self.vector_env.active
        self._obs = obs
        out_obs = obs
        done = truncations[:, 0] | terminations[:, 0]
        if done.any():  # the ended copies' last observation; the vector env already started anew
            out_obs = np.where(done[:, None, None], infos["final_obs"], obs)
            state = np.where(done[:, None], infos["final_state"], state)
            active = active & ~done[:, None]
            self._started |= done
        n, a = self.vector_env.num_envs, self.num_agents
        term = torch.as_tensor(terminations[..., None], device=self.device)
        trunc = torch.as_tensor(truncations[..., None], device=self.device)
        return TensorDict(
            {
                GROUP: TensorDict(
                    {
                        "observation": self._tensor(out_obs),
                        "active": self._tensor(active[..., None]),
                        "reward": self._tensor(rewards[..., None].astype(np.float32)),
                        "done": term | trunc,
                        "terminated": term,
                        "truncated": trunc,
                    },
                    batch_size=(n, a),
                    device=self.device,
                ),
                "state": self._tensor(state),
                "done": (term | trunc).any(dim=1),
                "terminated": term.any(dim=1),
                "truncated": trunc.any(dim=1),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    # -- helpers ---------------------------------------------------------------------------------

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.ascontiguousarray(array), device=self.device)

    def _reset_mask(self, tensordict: TensorDictBase | None) -> np.ndarray | None:
        """The copies a ``_reset`` entry (top-level or the group's) names, or None (every copy)."""
        if tensordict is None:
            return None
        mask = None
        for key in ("_reset", (GROUP, "_reset")):
            value = tensordict.get(key, None)
            if value is None:
                continue
            rows = value.detach().cpu().numpy().reshape(self.vector_env.num_envs, -1).any(axis=1)
            mask = rows if mask is None else mask | rows
        return mask


def _batched(bound: np.ndarray, shape: tuple[int, ...]) -> torch.Tensor:
    """``bound`` repeated over the leading ``shape``, as a float32 tensor."""
    return torch.as_tensor(np.broadcast_to(bound, (*shape, *bound.shape)).astype(np.float32))
