"""The imitation game as a BenchMARL task: ``ImitationGameTask.IMITATION_GAME``.

Needs the ``marl`` extra (``pip install "imitation-env[marl]"``: BenchMARL, TorchRL, torch)::

    from imitation_env.benchmarl import ImitationGameTask

    task = ImitationGameTask.IMITATION_GAME.get_task(config={"num_agents": 2, "num_games": 25})
    default = ImitationGameTask.IMITATION_GAME.get_from_yaml()  # the package's default config

The task builds ``imitation_game_v0.parallel_env(obs_type="flat", action_type="normalized",
**config)`` wrapped in TorchRL's ``PettingZooWrapper(..., return_state=True, seed=seed,
device=device)``: one group ``"agent"`` of every agent, continuous actions ``(7,)`` in ``[-1, 1]``
(finite values outside are clipped by the env), the flat observation ``(14 + 3 T,)`` and the global
state ``state()`` for centralised critics (MAPPO, MADDPG).

``config`` takes every keyword argument of ``parallel_env`` except ``obs_type`` and
``action_type``, which the task sets, and ``render_mode`` (the task does not render), and the task's
own key ``vectorised`` (a bool, default False): with ``vectorised: true`` the task builds one
batched env of ``batch_size=[num_envs]`` instead,
:class:`imitation_env.torchrl.ImitationGameTorchRLEnv` over ``vector_env(num_envs, **config)``
(the same keys, plus the acting mask ``("agent", "active")``; its specs are handed to BenchMARL
unbatched), which BenchMARL steps as it steps VMAS's batched envs, with no ``SerialEnv`` or
``ParallelEnv`` of per-copy envs (the vector env checks the config when the task is made). A
vectorised task also takes the key ``seats``: ``"every"`` (the default) or ``"acting"``, the
group of the acting seat alone (``ImitationGameTorchRLEnv(seats="acting")``: one row per copy
per step, the acting seats' stream), for shared-parameter algorithms, and the key
``num_threads`` (default 1): the threads the vector env steps its copies with (the same values,
at most one per copy: checked when BenchMARL builds the env of its ``num_envs``). The env's
settings check the config when the task is made (not later, inside an experiment's workers): an unknown
name raises its ``TypeError`` listing the valid ones, a bad value its own error naming the
argument.

Evaluation length (:meth:`ImitationGameClass.max_steps`, BenchMARL's evaluation rollout): ``max_cycles``
when the config sets it (as BenchMARL's PettingZoo tasks read it; it is also the env's own
truncation, so it bounds the training episodes too), else the whole episode: ``num_games`` games
of 4 steps each with feedback, 3 without (one step per phase).

:meth:`ImitationGameTask.get_from_yaml` reads ``conf/task/imitation_game/imitation_game.yaml``
shipped beside this module (BenchMARL's own tasks read theirs from BenchMARL's ``conf`` folder),
or the YAML file at ``path``: a mapping of the same keys (a ``defaults`` entry, as in BenchMARL's
own files, is ignored). BenchMARL's Hydra command line (``benchmarl/run.py``) does not see this
task: use the Python API.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

try:
    import yaml
    from benchmarl.environments.common import Task
    from benchmarl.environments.pettingzoo.common import PettingZooClass
    from torchrl.data import Composite
    from torchrl.envs import EnvBase, PettingZooWrapper
except ImportError as error:  # the marl extra is optional: say which one brings it
    raise ImportError(
        f'imitation_env.benchmarl needs BenchMARL and TorchRL ({error}): pip install "imitation-env[marl]"'
    ) from error

from imitation_env import checks, imitation_game_v0
from imitation_env.imitation_game_v0 import GameConfig

__all__ = [
    "DEFAULT_CONFIG",
    "FIXED",
    "NUM_THREADS",
    "SEATS",
    "VECTORISED",
    "ImitationGameClass",
    "ImitationGameTask",
    "checked_config",
]

FIXED = {"obs_type": "flat", "action_type": "normalized"}
"""The env arguments the task sets: the flat modes every MARL library takes."""

VECTORISED = "vectorised"
"""The task's own config key (not an env argument): build one batched env over ``vector_env``."""

SEATS = "seats"
"""The vectorised task's own config key: every seat in the group, or the acting seat's alone."""

NUM_THREADS = "num_threads"
"""The vectorised task's own config key: the threads that step the vector env's copies."""

DEFAULT_CONFIG = Path(__file__).parent / "conf" / "task" / "imitation_game" / "imitation_game.yaml"
"""The task's default config (package data), read by :meth:`ImitationGameTask.get_from_yaml`."""


def checked_config(config: Mapping[str, Any] | None) -> dict[str, Any]:
    """Return the task config as a dict of env keyword arguments (without :data:`FIXED`), checked.

    The env's own settings check it (:meth:`GameConfig.from_kwargs`), so every argument the env
    takes is accepted, and its errors are the env's: an unknown name raises ``TypeError`` listing the valid
    ones, a bad value ``TypeError`` or ``ValueError`` naming the argument. A name the task sets
    (:data:`FIXED`, ``render_mode``) or a config that is not a mapping raises ``TypeError``.
    """
    if config is None:
        return {}
    if not isinstance(config, Mapping):
        raise TypeError(f"the task config must be a mapping, got {type(config).__name__}")
    taken = sorted(str(name) for name in config if name in (*FIXED, "render_mode"))
    if taken:
        raise TypeError(
            f"imitation game task config: {taken} not accepted (the task sets obs_type and "
            "action_type, and does not render)"
        )
    game = game_kwargs(config)
    try:
        GameConfig.from_kwargs(**game, **FIXED)
    except TypeError as error:
        raise TypeError(
            f"imitation game task config: {error} (obs_type and action_type are set by the task)"
        ) from None
    vectorised = checks.boolean(VECTORISED, config.get(VECTORISED, False))
    if vectorised:
        try:
            imitation_game_v0.vector_env(1, **game)
        except ValueError as error:
            raise ValueError(f"imitation game task config, {VECTORISED}: {error}") from None
    seats = checks.choice(SEATS, config.get(SEATS, "every"), imitation_game_v0.SEATS)
    if seats != "every" and not vectorised:
        raise ValueError(f"imitation game task config: {SEATS}={seats!r} needs {VECTORISED}: true")
    threads = checks.integer(NUM_THREADS, config.get(NUM_THREADS, 1), 1)
    if threads != 1 and not vectorised:
        raise ValueError(
            f"imitation game task config: {NUM_THREADS}={threads} needs {VECTORISED}: true"
        )
    return dict(config)


def game_kwargs(config: Mapping[str, Any]) -> dict[str, Any]:
    """The env keyword arguments of a task config: all of it but :data:`VECTORISED`,
    :data:`SEATS` and :data:`NUM_THREADS`."""
    own = (VECTORISED, SEATS, NUM_THREADS)
    return {name: value for name, value in config.items() if name not in own}


class ImitationGameClass(PettingZooClass):
    """The imitation game's BenchMARL task (see the module docstring): continuous actions, the state.

    The specs, the group map and the reward transform are those of BenchMARL's PettingZoo tasks.
    """

    def __init__(self, name: str, config: Mapping[str, Any] | None) -> None:
        super().__init__(name=name, config=checked_config(config))

    @property
    def vectorised(self) -> bool:
        """Whether the task builds one batched env over ``vector_env`` (config ``vectorised``)."""
        return bool(self.config.get(VECTORISED, False))

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        """Return a function that builds one TorchRL env of the game: one copy (BenchMARL batches
        them), or with ``vectorised`` all ``num_envs`` copies in one env of that batch size."""
        if self.vectorised:
            from imitation_env.torchrl import ImitationGameTorchRLEnv

            game = game_kwargs(self.config)

            def batched() -> EnvBase:
                env = ImitationGameTorchRLEnv(
                    num_envs=num_envs,
                    device=device,
                    seats=self.config.get(SEATS, "every"),
                    num_threads=self.config.get(NUM_THREADS, 1),
                    **game,
                )
                if seed is not None:
                    env.set_seed(seed)
                return env

            return batched
        game = {**game_kwargs(self.config), **FIXED}
        return lambda: PettingZooWrapper(
            imitation_game_v0.parallel_env(**game), return_state=True, seed=seed, device=device
        )

    # The specs BenchMARL builds its models from: one copy's. A vectorised task's env is batched:
    # its unbatched specs, else BenchMARL's PettingZoo ones.

    def observation_spec(self, env: EnvBase) -> Composite:
        if not self.vectorised:
            return super().observation_spec(env)
        return _only(env.full_observation_spec_unbatched.clone(), "observation")

    def info_spec(self, env: EnvBase) -> Composite | None:
        if not self.vectorised:
            return super().info_spec(env)
        return _only(env.full_observation_spec_unbatched.clone(), "info")

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        if not self.vectorised:
            return super().action_mask_spec(env)
        return None  # the acting mask ("agent", "active") masks no action: a loss may weight by it

    def state_spec(self, env: EnvBase) -> Composite | None:
        if not self.vectorised:
            return super().state_spec(env)
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_spec(self, env: EnvBase) -> Composite:
        if not self.vectorised:
            return super().action_spec(env)
        return env.full_action_spec_unbatched

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_state(self) -> bool:
        return True

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        """The evaluation rollout's length in env steps: ``max_cycles``, else the whole episode."""
        if self.config.get("max_cycles") is not None:
            return int(self.config["max_cycles"])
        # one step per phase: DEMONSTRATE, IMITATE, JUDGE, and FEEDBACK in the game with feedback
        steps_per_game = 4 if self.config.get("feedback", GameConfig.feedback) else 3
        return int(self.config.get("num_games", GameConfig.num_games)) * steps_per_game

    @staticmethod
    def env_name() -> str:
        return "imitation_game"


def _only(spec: Composite, key: str) -> Composite:
    """``spec`` with only ``key`` in each group and no state (BenchMARL's PettingZoo layout)."""
    if "state" in list(spec.keys()):
        del spec["state"]
    for group in list(spec.keys()):
        for name in list(spec[group].keys()):
            if name != key:
                del spec[group][name]
    return spec


class ImitationGameTask(Task):
    """The imitation game's BenchMARL tasks: ``IMITATION_GAME``, configured by any game setting."""

    IMITATION_GAME = None

    @staticmethod
    def associated_class() -> type[ImitationGameClass]:
        return ImitationGameClass

    def get_from_yaml(self, path: str | None = None) -> ImitationGameClass:
        """Return the task with the config of the YAML file ``path`` (default: :data:`DEFAULT_CONFIG`)."""
        source = DEFAULT_CONFIG if path is None else Path(path)
        config = yaml.safe_load(source.read_text(encoding="utf-8")) or {}
        if not isinstance(config, dict):
            raise TypeError(f"{source}: a task config must be a YAML mapping, got {config!r}")
        config.pop("defaults", None)
        return self.get_task(config=config)
