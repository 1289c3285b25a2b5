"""The vector game as a Stable-Baselines3 ``VecEnv`` of its acting seats: ``ActingSeatsVecEnv``.

Needs the ``rl`` extra (``pip install "imitation-env[rl]"``: Stable-Baselines3, torch)::

    from stable_baselines3 import PPO
    from imitation_env.sb3 import ActingSeatsVecEnv

    venv = ActingSeatsVecEnv(num_envs=64, num_agents=2, num_samples=10)
    model = PPO("MlpPolicy", venv, n_steps=64).learn(4096)

SB3 env ``i`` is copy ``i`` of :func:`imitation_env.imitation_game_v0.vector_env` seen through the
seat that acts in it: the game is turn-based (exactly one seat acts per copy per step, the others'
actions are ignored), so a shared-parameter learner needs only the acting seats' observations and
actions. ``observation_space`` is one seat's flat ``Box`` (``14 + 3 T + M``,), ``action_space``
``Box(-1, 1, (7,))``; ``step_async(actions)`` takes (N, 7) and gives each to its copy's acting seat
(:meth:`ImitationGameVectorEnv.scatter`). Compared with SuperSuit's vector env over the parallel
game (one SB3 env per seat, every seat stepped), no transition is an idle seat's.

Rewards (the credit scheme)
---------------------------
Env ``i``'s stream is copy ``i``'s turns in order: DEMONSTRATE (the initiator), IMITATE (the
imitator), JUDGE (the initiator), FEEDBACK (the imitator), the next game's DEMONSTRATE, ... The
reward of the transition of step ``t`` is ``rewards[i, k]``, where ``k`` is the seat that acted at
step ``t``: the reward the acting seat earned at that very step. In this game every nonzero reward
of a step goes to both players of the game (the initiator and the imitator) in equal amounts, and
the acting seat is always one of them, so this is the step's reward, counted once, credited to the
action that caused it:

* ``reward="discrimination"``: the bits, earned at IMITATE, go with the imitator's IMITATE
  transition; the initiator's demonstration gets them through PPO's bootstrap, ``gamma``
  times the value of the imitator's observation at the next transition of the same stream; the
  similarity shaping, paid when a game ends, goes with the game's last transition (JUDGE without
  feedback, FEEDBACK with it);
* ``reward="similarity"``: ``-distance`` with the IMITATE transition;
* ``reward="verdict"``: the verdict (1 or 0) with the initiator's JUDGE transition.

That is the game as one cooperative team of its two players, each game's credit reaching its
earlier turns through the stream. It differs from the per-seat streams of SuperSuit's env in two
ways: the reward is counted once (the per-seat streams see each game's reward twice, once per
player), and the return of a game's last turn continues with the next game's turns, whoever plays
them (with more than 2 agents a different pair), discounted by ``gamma`` per turn, where a seat's
own stream continues with that seat's next game. Crediting each seat's rewards to its own last turn
is not possible in one stream: a reward that reaches an idle seat would be counted a second time
(the acting player's transition already carries it), and SB3 cannot amend a reward it has stored.

Episodes: a copy's episode ends after ``num_games`` games or ``max_cycles`` steps, a truncation;
the copy is reset inside the step (the vector env's same-step reset), ``dones[i]`` is True, the
returned observation is the new episode's first, and ``infos[i]`` holds ``"terminal_observation"``
(the last observation of the seat that acted at that step) and ``"TimeLimit.truncated": True``, as
SB3's own vector envs give them. ``infos[i]`` also holds the game-end infos of a game that ended at
the step (``"game"``, ``"initiator"``, ``"imitator"``, ``"success"``, ``"distance"``, with intents
``"intent"``, with ``reward="discrimination"`` ``"ground_truth"`` and ``"bits"``: the vector env's
keys, :data:`GAME_INFO_KEYS`), from ``final_info`` when the episode ended with it; ``"seat"``: the
index of the seat that acted.

``seed(s)`` seeds copy ``i`` with ``s + i`` at the next ``reset()`` (SB3's rule, which is also the
vector env's); ``reset()`` without a pending seed continues every copy's stream. ``get_attr`` and
``set_attr`` read and write the vector env's attributes (the same value for every index),
``env_method`` calls one of its methods once per index asked, ``env_is_wrapped`` is False (no
Gymnasium wrappers). ``render`` is not supported.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import (
        VecEnv,
        VecEnvIndices,
        VecEnvObs,
        VecEnvStepReturn,
    )
except ImportError as error:  # the rl extra is optional: say which one brings it
    raise ImportError(
        f'imitation_env.sb3 needs Stable-Baselines3 ({error}): pip install "imitation-env[rl]"'
    ) from error

from gymnasium import spaces

from imitation_env import imitation_game_v0

__all__ = ["GAME_INFO_KEYS", "ActingSeatsVecEnv"]

GAME_INFO_KEYS = (
    "game",
    "initiator",
    "imitator",
    "success",
    "distance",
    "intent",
    "ground_truth",
    "bits",
)
"""The game-end infos an SB3 env's ``infos[i]`` holds at the step that ended a game."""


class ActingSeatsVecEnv(VecEnv):
    """SB3 env ``i``: the acting seat of copy ``i`` of the vector game (see the module docstring).

    ``ActingSeatsVecEnv(num_envs=N, **kwargs)`` makes ``imitation_game_v0.vector_env(N,
    **kwargs)``; ``ActingSeatsVecEnv(env=vector_env)`` wraps one already made.
    """

    def __init__(self, num_envs: int | None = None, env: Any = None, **kwargs: Any) -> None:
        if env is None:
            if num_envs is None:
                raise TypeError("ActingSeatsVecEnv needs num_envs (and the game's settings) or env")
            env = imitation_game_v0.vector_env(num_envs, **kwargs)
        elif num_envs is not None or kwargs:
            raise TypeError("ActingSeatsVecEnv: pass either env or num_envs and settings, not both")
        self.env = env
        single = env.single_observation_space
        action = env.single_action_space
        super().__init__(
            env.num_envs,
            spaces.Box(single.low, single.high, dtype=np.float32),
            spaces.Box(action.low, action.high, dtype=np.float32),
        )
        self._actions: np.ndarray | None = None
        self._started = False

    # -- SB3's VecEnv API ----------------------------------------------------------------------

    def reset(self) -> VecEnvObs:
        """Reset every copy (with the seeds of :meth:`seed`, if any); the acting seats' (N, D)."""
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs, _ = self.env.reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        self._started = True
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self.env.acting(obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Keep the acting seats' ``actions`` (N, 7) for :meth:`step_wait`."""
        if not self._started:
            raise RuntimeError("step_async() called before reset(): call reset() first")
        self.env.scatter(np.asarray(actions))  # refuses a batch of the wrong shape or dtype now
        self._actions = np.array(actions)  # a copy: the caller may reuse its buffer

    def step_wait(self) -> VecEnvStepReturn:
        """Step every copy; ``(obs (N, D), rewards (N,) float32, dones (N,), infos)``."""
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        step = self.env.step_acting(actions)
        out = [{"seat": int(step.seat[i])} for i in range(self.num_envs)]
        self._game_infos(step.infos, out)
        if step.done.any():
            self._game_infos(step.infos["final_info"], out)
            for i in np.flatnonzero(step.done):
                out[i]["terminal_observation"] = step.next_obs[i]
                out[i]["TimeLimit.truncated"] = True
        return step.obs, step.reward.astype(np.float32), step.done, out

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector env's attribute ``attr_name``, once per index (``render_mode``: None)."""
        value = None if attr_name == "render_mode" else getattr(self.env, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the vector env's attribute ``attr_name`` (shared by every index)."""
        setattr(self.env, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call the vector env's method ``method_name`` once per index."""
        method = getattr(self.env, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """False for every index: the copies are no Gymnasium envs, nothing wraps them."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        raise NotImplementedError("ActingSeatsVecEnv does not render")

    # -- helpers -------------------------------------------------------------------------------

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int | np.integer):
            return [int(indices)]
        return list(indices)

    @staticmethod
    def _game_infos(infos: dict[str, Any], out: list[dict[str, Any]]) -> None:
        """Copy the game-end infos of the copies whose mask is set into their ``out`` dicts."""
        for key in GAME_INFO_KEYS:
            if key not in infos:
                continue
            values, mask = infos[key], infos[f"_{key}"]
            for i in np.flatnonzero(mask):
                out[i][key] = values[i].item()
