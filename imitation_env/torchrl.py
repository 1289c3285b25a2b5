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
* ``"state"`` (N, S) float32, each copy's ``parallel_env.state()`` (``return_state=False``: no
  such key, and no state computed, as ``PettingZooWrapper(return_state=False)``; for learners
  without a critic on it);
* ``("agent", "active")`` (N, A, 1) bool, the acting mask: True for the seat that acts at the next
  step (exactly one per copy; none in ``"next"`` at the step that ends its episode), so that a
  loss can weight each seat's transition by it (the idle seats' actions change nothing).

``seats="acting"``: the group holds only the seat that acts in each copy (one member,
:data:`ACTING_SEAT`): ``("agent", "observation")`` (N, 1, D), ``("agent", "action")`` (N, 1, 7),
``("agent", "reward")`` (N, 1, 1) and the done keys (N, 1, 1), the stream of
:meth:`~imitation_env.imitation_game.vector.ImitationGameVectorEnv.step_acting` (each step's reward
credited to the seat that acted, the next observation the next acting seat's; at the step that
ends an episode, the last observation of the seat that acted). ``("agent", "seat")`` (N, 1, 1)
int64 names the seat whose observation it is, for a learner with parameters per agent; no
``"active"``. A shared-parameter learner over it computes no idle seat: one row per copy per step.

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

from imitation_env import checks, imitation_game_v0

__all__ = ["ACTING_SEAT", "GROUP", "ImitationGameTorchRLEnv"]

GROUP = "agent"
"""The one group of every agent, as TorchRL's ``PettingZooWrapper`` names it."""

ACTING_SEAT = "acting_seat"
"""The one member of the group with ``seats="acting"``."""


class ImitationGameTorchRLEnv(EnvBase):
    """N copies of the flat game as one TorchRL env of ``batch_size=[N]`` (see the module docstring)."""

    def __init__(
        self,
        num_envs: int | None = None,
        env: Any = None,
        device: Any = "cpu",
        seats: str = "every",
        return_state: bool = True,
        **kwargs: Any,
    ) -> None:
        checks.choice("seats", seats, imitation_game_v0.SEATS)
        self.return_state = checks.boolean("return_state", return_state)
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
        self.seats = seats
        super().__init__(batch_size=torch.Size([env.num_envs]), device=device)
        n, a = env.num_envs, env.num_agents
        self.num_agents = a
        self.possible_agents = list(env.possible_agents)
        acting = seats == "acting"
        self.group_map = {GROUP: [ACTING_SEAT] if acting else list(env.possible_agents)}
        observation = env.single_observation_space
        state = env.state_space
        action = env.single_action_space
        group = (n, 1 if acting else a)
        # the acting stream names its seat; every seat's view marks the acting one
        marker = (
            {"seat": Categorical(a, shape=(*group, 1), dtype=torch.int64, device=self.device)}
            if acting
            else {"active": Categorical(2, shape=(*group, 1), dtype=torch.bool, device=self.device)}
        )
        observations: dict[str, Any] = {
            GROUP: Composite(
                {
                    "observation": _box(observation, group, self.device),
                    **marker,
                },
                shape=group,
            )
        }
        if self.return_state:
            observations["state"] = _box(state, (), self.device)  # the vector env's, batched
        self.observation_spec = Composite(observations, shape=(n,))
        self.action_spec = Composite(
            {
                GROUP: Composite(
                    {"action": _box(action, group, self.device)},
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
        self._group = group
        self._seed: int | None = None
        # copies whose next episode the vector env started in the step that ended the last one
        self._started = np.zeros(n, dtype=np.bool_)
        self._obs: np.ndarray | None = None  # the group's observations a reset hands out
        self._marker: np.ndarray | None = None  # and their "seat" or "active" (N, g, 1)

    # -- TorchRL's EnvBase API -------------------------------------------------------------------

    def close(self, **kwargs: Any) -> None:
        """Close the vector env (its threads, with ``num_threads > 1``), then as TorchRL closes."""
        vector = self.__dict__.get("vector_env")  # absent if __init__ failed (TorchRL's __del__)
        if vector is not None:
            vector.close()
        super().close(**kwargs)

    def _set_seed(self, seed: int | None) -> None:
        """Reset the vector env with ``seed`` (copy ``i``: ``seed + i``); the next reset keeps it."""
        self._first(self.vector_env.reset(seed=seed)[0])
        self._started[:] = True

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = self._reset_mask(tensordict)
        if mask is None or mask.all():
            if not self._started.all() or self._obs is None:
                self._first(self.vector_env.reset()[0])
        elif (mask & ~self._started).any():
            copies = np.flatnonzero(mask & ~self._started).tolist()
            raise RuntimeError(
                f"copies {copies} are reset in the middle of an episode: a partial reset may "
                "only name copies whose episode has ended (or reset every copy)"
            )
        self._started[:] = False if mask is None else self._started & ~mask
        assert self._obs is not None
        assert self._marker is not None
        n = self.vector_env.num_envs
        no = torch.zeros((n, 1), dtype=torch.bool, device=self.device)
        agent_no = torch.zeros((*self._group, 1), dtype=torch.bool, device=self.device)
        return TensorDict(
            {
                GROUP: TensorDict(
                    {
                        "observation": self._tensor(self._obs),
                        self._marker_key: self._tensor(self._marker),
                        "done": agent_no,
                        "terminated": agent_no.clone(),
                        "truncated": agent_no.clone(),
                    },
                    batch_size=self._group,
                    device=self.device,
                ),
                **({"state": self._tensor(self.vector_env.state())} if self.return_state else {}),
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
        if self.seats == "acting":
            out_obs, reward, done, state, marker = self._step_acting(actions)
        else:
            out_obs, reward, done, state, marker = self._step_every(actions)
        self._started |= done
        truncated = torch.as_tensor(done[:, None], device=self.device)
        agent_truncated = truncated[:, None].expand(*self._group, 1).clone()
        no = torch.zeros_like(truncated)
        agent_no = torch.zeros_like(agent_truncated)
        return TensorDict(
            {
                GROUP: TensorDict(
                    {
                        "observation": self._tensor(out_obs),
                        self._marker_key: self._tensor(marker),
                        "reward": self._tensor(reward.astype(np.float32)),
                        "done": agent_truncated,
                        "terminated": agent_no,
                        "truncated": agent_truncated.clone(),
                    },
                    batch_size=self._group,
                    device=self.device,
                ),
                **({"state": self._tensor(state)} if state is not None else {}),
                "done": truncated,
                "terminated": no,
                "truncated": truncated.clone(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    # -- helpers ---------------------------------------------------------------------------------

    @property
    def _marker_key(self) -> str:
        return "seat" if self.seats == "acting" else "active"

    def _first(self, obs: np.ndarray) -> None:
        """Keep what a reset hands out of the vector env's observations ``obs`` (N, A, D)."""
        env = self.vector_env
        if self.seats == "acting":
            self._obs = env.acting(obs)[:, None]
            self._marker = env.acting_agent[:, None, None]
        else:
            self._obs = obs
            self._marker = env.active[..., None]

    def _step_every(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
        """Step every seat: ``(observations, rewards, done, state, active)`` of the "next" keys
        (``state`` None without ``return_state``)."""
        obs, rewards, _, truncations, infos = self.vector_env.step(actions)
        self._first(obs)
        out_obs, active = obs, self._marker
        assert active is not None
        done = truncations[:, 0]  # nothing terminates: an episode ends by truncation
        if done.any():  # the ended copies' last observation; the vector env already started anew
            out_obs = np.where(done[:, None, None], infos["final_obs"], obs)
            active = active & ~done[:, None, None]
        return out_obs, rewards[..., None], done, self._next_state(done, infos), active

    def _step_acting(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
        """Step the acting seats (:meth:`ImitationGameVectorEnv.step_acting`): the "next" keys."""
        env = self.vector_env
        step = env.step_acting(actions[:, 0])
        self._obs = step.obs[:, None]
        self._marker = env.acting_agent[:, None, None]
        seat = self._marker
        if step.done.any():
            seat = np.where(step.done[:, None, None], step.seat[:, None, None], seat)
        state = self._next_state(step.done, step.infos)
        return step.next_obs[:, None], step.reward[:, None, None], step.done, state, seat

    def _next_state(self, done: np.ndarray, infos: dict[str, Any]) -> np.ndarray | None:
        """The "next" state after a step whose copies ``done`` ended their episode (their last
        state, from ``infos``), or None without ``return_state``."""
        if not self.return_state:
            return None
        state = self.vector_env.state()
        return np.where(done[:, None], infos["final_state"], state) if done.any() else state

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


def _box(space: Any, batch: tuple[int, ...], device: Any) -> Bounded:
    """The float32 ``Bounded`` spec of the Gymnasium ``Box`` ``space`` repeated over the leading
    ``batch`` dimensions."""
    low, high = (
        torch.as_tensor(np.broadcast_to(b, (*batch, *b.shape)).astype(np.float32))
        for b in (space.low, space.high)
    )
    return Bounded(
        low=low, high=high, shape=(*batch, *space.shape), dtype=torch.float32, device=device
    )
