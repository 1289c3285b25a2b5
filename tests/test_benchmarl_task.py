"""The BenchMARL task shipped in the package (``imitation_env.benchmarl``, the ``marl`` extra).

The task builds the flat, normalised game in TorchRL's wrapper with the state: one group of every
agent, continuous actions in [-1, 1], the state; it is seeded; its config is any env argument but
the ones it sets, checked by the env when the task is made; its default config ships as package
data. A tiny MAPPO experiment runs in the slow tier (and the README's block runs there too).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import imitation_env

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

pytest.importorskip("benchmarl")
pytest.importorskip("torchrl")

import torch

from imitation_env.benchmarl import (
    DEFAULT_CONFIG,
    FIXED,
    ImitationGameClass,
    ImitationGameTask,
    checked_config,
)

TASK = ImitationGameTask.IMITATION_GAME
SMALL = {"num_agents": 3, "num_games": 5, "num_samples": 10, "reward": "discrimination"}


def _env(config=SMALL, seed=0):
    task = TASK.get_task(config=config)
    return task, task.get_env_fun(1, True, seed, "cpu")()


def test_the_env_has_one_group_continuous_actions_the_flat_observation_and_the_state() -> None:
    task, env = _env()
    agents = ["agent_0", "agent_1", "agent_2"]
    assert task.group_map(env) == {"agent": agents}
    action = task.action_spec(env)["agent", "action"]
    assert action.shape == (3, 7)
    assert action.dtype == torch.float32
    assert torch.all(action.space.low == -1)
    assert torch.all(action.space.high == 1)
    assert task.observation_spec(env)["agent", "observation"].shape == (3, 14 + 3 * 10)
    assert task.state_spec(env)["state"].shape == (15 + 2 * 3 + 6 * 10,)
    assert task.action_mask_spec(env) is None
    assert task.supports_continuous_actions()
    assert not task.supports_discrete_actions()
    assert task.has_state()
    assert not task.has_render(env)
    rollout = env.rollout(20)
    assert rollout["state"].shape == (20, 15 + 2 * 3 + 6 * 10)
    assert bool(torch.isfinite(rollout["next", "agent", "reward"]).all())


def test_the_same_seed_plays_the_same_game_and_another_seed_another() -> None:
    states = []
    for seed in (7, 7, 8):
        _, env = _env(seed=seed)
        torch.manual_seed(0)  # the same random actions for every env
        states.append(env.rollout(12)["next", "state"].numpy())
    np.testing.assert_array_equal(states[0], states[1])
    assert not np.array_equal(states[0], states[2])


def test_the_evaluation_length_is_max_cycles_else_the_whole_episode() -> None:
    assert TASK.get_task(config={"num_games": 5, "max_cycles": 9}).max_steps(None) == 9
    assert TASK.get_task(config={"num_games": 5}).max_steps(None) == 20  # 4 phases a game
    assert TASK.get_task(config={"num_games": 5, "feedback": False}).max_steps(None) == 15
    assert TASK.get_task(config={}).max_steps(None) == 10000 * 4  # the env's default episode


def test_unknown_keys_surface_the_envs_list_of_valid_names() -> None:
    with pytest.raises(TypeError, match=r"unknown argument\(s\) \['num_agent'\].*'num_agents'"):
        TASK.get_task(config={"num_agent": 2})
    for fixed in [*FIXED, "render_mode"]:
        with pytest.raises(TypeError, match="not accepted"):
            TASK.get_task(config={fixed: None})
    with pytest.raises(ValueError, match="num_agents"):
        TASK.get_task(config={"num_agents": 1})
    with pytest.raises(TypeError, match="mapping"):
        checked_config(["num_agents"])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="unknown"):
        ImitationGameClass("IMITATION_GAME", {"games": 3})  # BenchMARL may build it directly


def test_the_default_config_is_package_data_and_loads_from_yaml(tmp_path: Path) -> None:
    assert DEFAULT_CONFIG.is_file()
    task = TASK.get_from_yaml()
    assert isinstance(task, ImitationGameClass)
    assert task.config == {
        "num_agents": 2,
        "reward": "discrimination",
        "num_samples": 10,
        "num_games": 50,
    }
    assert TASK.get_task() == task  # get_task() without a config reads the same file
    own = tmp_path / "task.yaml"
    own.write_text("defaults:\n  - _self_\nnum_agents: 4\nnum_games: 3\n")
    assert TASK.get_from_yaml(str(own)).config == {"num_agents": 4, "num_games": 3}
    own.write_text("num_agent: 4\n")
    with pytest.raises(TypeError, match="unknown"):
        TASK.get_from_yaml(str(own))
    own.write_text("- 1\n")
    with pytest.raises(TypeError, match="YAML mapping"):
        TASK.get_from_yaml(str(own))


def test_the_pyproject_ships_the_default_config() -> None:
    pyproject = tomllib.loads(
        (Path(__file__).resolve().parent.parent / "pyproject.toml").read_text()
    )
    patterns = pyproject["tool"]["setuptools"]["package-data"]["imitation_env"]
    relative = DEFAULT_CONFIG.relative_to(Path(imitation_env.__file__).parent)
    assert any(relative.match(pattern) for pattern in patterns), patterns


def test_without_the_marl_extra_the_import_error_names_it() -> None:
    code = (
        "import sys\n"
        "sys.modules['benchmarl'] = None\n"  # as if BenchMARL were not installed
        "try:\n"
        "    import imitation_env.benchmarl\n"
        "except ImportError as error:\n"
        "    print(error)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300
    )
    assert 'pip install "imitation-env[marl]"' in result.stdout


def tiny_mappo(tmp_path: Path, task: Any, frames: int, evaluation_episodes: int, **more: Any):
    """A BenchMARL MAPPO experiment of ``frames`` frames in two batches, evaluated once, on CPU."""
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = frames
    config.on_policy_collected_frames_per_batch = frames // 2
    config.on_policy_n_minibatch_iters = 1
    config.on_policy_minibatch_size = frames // 4
    config.evaluation = True
    config.evaluation_interval = frames // 2
    config.evaluation_episodes = evaluation_episodes
    for name, value in more.items():
        setattr(config, name, value)
    config.loggers = []
    config.checkpoint_at_end = False
    config.create_json = False
    config.save_folder = str(tmp_path)
    config.sampling_device = config.train_device = "cpu"
    return Experiment(
        task=task,
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=config,
    )


@pytest.mark.slow
def test_a_tiny_mappo_experiment_runs(tmp_path: Path) -> None:
    task = TASK.get_task(config={"num_agents": 2, "num_games": 5, "num_samples": 10})
    experiment = tiny_mappo(tmp_path, task, 200, evaluation_episodes=1)
    experiment.run()
    assert experiment.total_frames == 200
    assert experiment.max_steps == 20


VECTOR = {"num_agents": 2, "num_games": 5, "num_samples": 10, "reward": "similarity"}


def test_the_vectorised_task_builds_one_batched_env_and_gives_one_copys_specs() -> None:
    task = TASK.get_task(config={**VECTOR, "vectorised": True})
    assert task.vectorised
    env = task.get_env_fun(4, True, 0, "cpu")()
    assert env.batch_size == torch.Size([4])
    assert task.group_map(env) == {"agent": ["agent_0", "agent_1"]}
    assert task.observation_spec(env)["agent", "observation"].shape == (2, 14 + 3 * 10)
    assert list(task.observation_spec(env)["agent"].keys()) == ["observation"]
    assert task.state_spec(env)["state"].shape == (15 + 2 * 2 + 6 * 10,)
    assert task.action_spec(env)["agent", "action"].shape == (2, 7)
    assert task.action_mask_spec(env) is None
    # the same seed, the same games; another seed, others
    first = [task.get_env_fun(4, True, seed, "cpu")().reset()["state"] for seed in (0, 0, 1)]
    assert torch.equal(first[0], env.reset()["state"])
    assert torch.equal(first[0], first[1])
    assert not torch.equal(first[0], first[2])
    assert not TASK.get_task(config=VECTOR).vectorised


def test_the_vectorised_task_checks_its_flag_and_takes_the_default_config() -> None:
    with pytest.raises(TypeError, match="vectorised"):
        TASK.get_task(config={**VECTOR, "vectorised": "yes"})
    task = TASK.get_task(config={**VECTOR, "reward": "discrimination", "vectorised": True})
    env = task.get_env_fun(2, True, 0, "cpu")()
    assert env.rollout(4)["next", "agent", "reward"].shape == (2, 4, 2, 1)


def test_the_vectorised_task_on_the_acting_seats_has_a_group_of_one() -> None:
    task = TASK.get_task(config={**VECTOR, "vectorised": True, "seats": "acting"})
    env = task.get_env_fun(4, True, 0, "cpu")()
    assert task.group_map(env) == {"agent": ["acting_seat"]}
    assert task.observation_spec(env)["agent", "observation"].shape == (1, 14 + 3 * 10)
    assert task.action_spec(env)["agent", "action"].shape == (1, 7)
    assert env.rollout(4)["next", "agent", "reward"].shape == (4, 4, 1, 1)
    # the flags with their defaults spelled out build the per-copy task too
    plain = TASK.get_task(config={**VECTOR, "vectorised": False, "seats": "every"})
    assert plain.get_env_fun(1, True, 0, "cpu")().reset()["agent", "observation"].shape == (2, 44)
    with pytest.raises(ValueError, match="seats"):
        TASK.get_task(config={**VECTOR, "vectorised": True, "seats": "idle"})
    with pytest.raises(ValueError, match="vectorised"):
        TASK.get_task(config={**VECTOR, "seats": "acting"})


def test_the_vectorised_task_steps_its_copies_in_the_threads_it_names() -> None:
    task = TASK.get_task(config={**VECTOR, "vectorised": True, "num_threads": 2})
    env = task.get_env_fun(4, True, 0, "cpu")()
    assert env.vector_env.num_threads == 2
    assert env.rollout(8, break_when_any_done=False).batch_size == (4, 8)
    with pytest.raises(ValueError, match="num_threads"):
        task.get_env_fun(1, True, 0, "cpu")()  # more threads than copies
    with pytest.raises(ValueError, match="vectorised"):
        TASK.get_task(config={**VECTOR, "num_threads": 2})
    with pytest.raises(ValueError, match="num_threads"):
        TASK.get_task(config={**VECTOR, "vectorised": True, "num_threads": 0})


@pytest.mark.slow
@pytest.mark.parametrize("seats", ["every", "acting"])
def test_a_tiny_mappo_experiment_runs_on_the_vectorised_task(tmp_path: Path, seats: str) -> None:
    task = TASK.get_task(config={**VECTOR, "vectorised": True, "seats": seats})
    experiment = tiny_mappo(
        tmp_path, task, 400, evaluation_episodes=2, on_policy_n_envs_per_worker=10
    )
    assert experiment.test_env.batch_size == torch.Size([2])
    experiment.run()
    assert experiment.total_frames == 400
