"""imitation_env.torchrl: the vector game as one batched TorchRL env."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torchrl")

import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs.utils import check_env_specs

from imitation_env import imitation_game_v0
from imitation_env.torchrl import ImitationGameTorchRLEnv

ROOT = Path(__file__).resolve().parent.parent
SMALL = {"num_agents": 2, "num_samples": 10, "num_games": 2}


def test_check_env_specs_and_the_keys_shapes() -> None:
    env = ImitationGameTorchRLEnv(num_envs=3, **{**SMALL, "num_agents": 3})
    env.set_seed(0)
    check_env_specs(env)
    td = env.reset()
    assert env.batch_size == torch.Size([3])
    assert td["agent", "observation"].shape == (3, 3, 14 + 3 * 10)
    assert td["agent", "active"].shape == (3, 3, 1)
    assert td["agent", "active"].sum(dim=1).flatten().tolist() == [1, 1, 1]
    assert td["state"].shape == (3, 15 + 2 * 3 + 6 * 10)
    assert env.full_action_spec["agent", "action"].shape == (3, 3, 7)
    assert env.full_reward_spec["agent", "reward"].shape == (3, 3, 1)
    assert env.full_done_spec["agent", "truncated"].shape == (3, 3, 1)
    assert env.full_done_spec["done"].shape == (3, 1)
    assert env.group_map == {"agent": ["agent_0", "agent_1", "agent_2"]}


def test_a_rollout_is_the_vector_envs_with_the_last_observation_and_state_at_done() -> None:
    # 2 games of 4 steps: every copy ends its episode at step 8; TorchRL resets it (rollout with
    # break_when_any_done=False) and the next episode is the vector env's automatic reset.
    env = ImitationGameTorchRLEnv(num_envs=2, **SMALL)
    game = imitation_game_v0.vector_env(2, **SMALL)
    env.set_seed(5)
    obs, _ = game.reset(seed=5)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (12, 2, 2, 7)).astype(np.float32)
    td = env.reset()
    for t in range(12):
        np.testing.assert_array_equal(td["agent", "observation"].numpy(), obs)
        np.testing.assert_array_equal(td["agent", "active"][..., 0].numpy(), game.active)
        np.testing.assert_array_equal(td["state"].numpy(), game.state())
        td["agent", "action"] = torch.as_tensor(actions[t])
        td = env.step(td)
        obs, rewards, _, truncations, infos = game.step(actions[t])
        nxt = td["next"]
        np.testing.assert_array_equal(nxt["agent", "reward"][..., 0].numpy(), rewards)
        np.testing.assert_array_equal(nxt["agent", "truncated"][..., 0].numpy(), truncations)
        assert nxt["done"][:, 0].tolist() == [t == 7] * 2
        if t == 7:
            np.testing.assert_array_equal(nxt["agent", "observation"].numpy(), infos["final_obs"])
            np.testing.assert_array_equal(nxt["state"].numpy(), infos["final_state"])
            assert not nxt["agent", "active"].any()
        td = env.step_mdp(td)
        if t == 7:
            td = env.reset(td.set("_reset", torch.ones(2, 1, dtype=torch.bool)))


@pytest.mark.parametrize("seats", ["every", "acting"])
def test_without_the_state_the_rollout_is_the_same_but_for_its_key(seats: str) -> None:
    # return_state=False drops "state" from the specs and every step, and changes nothing else
    with_state = ImitationGameTorchRLEnv(num_envs=2, seats=seats, **SMALL)
    without = ImitationGameTorchRLEnv(num_envs=2, seats=seats, return_state=False, **SMALL)
    check_env_specs(without)
    assert "state" not in set(without.observation_spec.keys(True, True))
    rollouts = []
    for env in (with_state, without):
        env.set_seed(3)
        torch.manual_seed(0)  # the same random actions
        rollouts.append(env.rollout(20, break_when_any_done=False))
    full, lean = rollouts
    full_keys, lean_keys = (set(rollout.keys(True, True)) for rollout in rollouts)
    assert full_keys - lean_keys == {"state", ("next", "state")}
    assert lean_keys <= full_keys
    assert (full.exclude("state", ("next", "state")) == lean).all()


def test_the_acting_seats_keys_shapes_and_specs() -> None:
    env = ImitationGameTorchRLEnv(num_envs=3, seats="acting", **{**SMALL, "num_agents": 3})
    env.set_seed(0)
    check_env_specs(env)
    td = env.reset()
    assert env.group_map == {"agent": ["acting_seat"]}
    assert td["agent", "observation"].shape == (3, 1, 14 + 3 * 10)
    assert td["agent", "seat"].shape == (3, 1, 1)
    assert ("agent", "active") not in td.keys(include_nested=True)
    assert env.full_action_spec["agent", "action"].shape == (3, 1, 7)
    assert env.full_reward_spec["agent", "reward"].shape == (3, 1, 1)
    assert env.full_done_spec["agent", "truncated"].shape == (3, 1, 1)


def test_an_acting_seats_rollout_is_the_vector_envs_acting_stream() -> None:
    # The same draws as every seat's view: the acting seat's observation, its action, the reward
    # it earned; at the step that ends the episode (t = 7) its last observation and seat.
    env = ImitationGameTorchRLEnv(num_envs=2, seats="acting", **SMALL)
    game = imitation_game_v0.vector_env(2, **SMALL)
    env.set_seed(5)
    obs, _ = game.reset(seed=5)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (12, 2, 7)).astype(np.float32)
    td = env.reset()
    rows = np.arange(2)
    for t in range(12):
        seat = game.acting_agent
        np.testing.assert_array_equal(td["agent", "observation"][:, 0].numpy(), obs[rows, seat])
        assert td["agent", "seat"][:, 0, 0].tolist() == seat.tolist()
        td["agent", "action"] = torch.as_tensor(actions[t][:, None])
        td = env.step(td)
        full = np.zeros((2, 2, 7), dtype=np.float32)
        full[rows, seat] = actions[t]
        obs, rewards, _, _, infos = game.step(full)
        nxt = td["next"]
        np.testing.assert_array_equal(nxt["agent", "reward"][:, 0, 0].numpy(), rewards[rows, seat])
        assert nxt["done"][:, 0].tolist() == [t == 7] * 2
        if t == 7:
            last = infos["final_obs"][rows, seat]
            np.testing.assert_array_equal(nxt["agent", "observation"][:, 0].numpy(), last)
            assert nxt["agent", "seat"][:, 0, 0].tolist() == seat.tolist()
            np.testing.assert_array_equal(nxt["state"].numpy(), infos["final_state"])
        else:
            np.testing.assert_array_equal(
                nxt["agent", "observation"][:, 0].numpy(), obs[rows, game.acting_agent]
            )
        td = env.step_mdp(td)
        if t == 7:
            td = env.reset(td.set("_reset", torch.ones(2, 1, dtype=torch.bool)))


def test_seats_must_be_every_or_acting() -> None:
    with pytest.raises(ValueError, match="seats"):
        ImitationGameTorchRLEnv(num_envs=2, seats="idle", **SMALL)


def test_a_partial_reset_of_a_running_copy_is_refused() -> None:
    env = ImitationGameTorchRLEnv(num_envs=2, **SMALL)
    env.reset()
    with pytest.raises(RuntimeError, match="middle of an episode"):
        env.reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, batch_size=[2]))


def test_a_sync_data_collector_with_a_random_policy_runs() -> None:
    env = ImitationGameTorchRLEnv(num_envs=4, **SMALL)
    env.set_seed(1)
    collector = Collector(env, None, frames_per_batch=40, total_frames=120)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 3
    batch = batches[-1]
    assert batch.batch_size == torch.Size([4, 10])
    # every copy ended an episode every 8 steps: 30 steps per copy, reset each time
    assert batch["next", "done"].any()
    assert (batch["agent", "active"].sum(dim=2) == 1).all()


def test_the_projects_collector_options_leave_the_env_as_it_is() -> None:
    # TorchRL 0.15 warns that from 0.16 a collector appends an InitTracker for any module policy;
    # with collector_options() it neither warns nor changes the env, and no "is_init" appears
    from tensordict.nn import TensorDictModule

    from baselines.rl.marl import collector_options

    env = ImitationGameTorchRLEnv(num_envs=4, **SMALL)
    env.set_seed(1)
    size = env.observation_spec["agent", "observation"].shape[-1]
    actor = TensorDictModule(
        torch.nn.Sequential(torch.nn.Linear(size, 7), torch.nn.Tanh()),
        [("agent", "observation")],
        [("agent", "action")],
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", FutureWarning)
        collector = Collector(
            env, actor, frames_per_batch=40, total_frames=40, **collector_options()
        )
        batch = next(iter(collector))
    assert collector.env is env  # not a TransformedEnv
    collector.shutdown()
    assert "is_init" not in batch.keys(True, True)
    assert "is_init" not in batch["next"].keys(True, True)
    assert batch["agent", "action"].abs().max() <= 1


@pytest.mark.parametrize(
    ("module", "missing", "extra"),
    [
        ("imitation_env.torchrl", "torchrl", "marl"),
        ("imitation_env.sb3", "stable_baselines3", "rl"),
    ],
)
def test_without_the_extra_the_import_error_names_it(module: str, missing: str, extra: str) -> None:
    code = (
        "import sys\n"
        f"sys.modules[{missing!r}] = None\n"  # as if the library were not installed
        "try:\n"
        f"    import {module}\n"
        "except ImportError as error:\n"
        "    print(error)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,  # this checkout's package, whatever directory another test left the process in
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    assert f'pip install "imitation-env[{extra}]"' in result.stdout


def test_closing_the_env_closes_the_vector_env(monkeypatch) -> None:
    game = imitation_game_v0.vector_env(2, num_threads=2, **SMALL)
    env = ImitationGameTorchRLEnv(env=game)
    assert env.rollout(4, break_when_any_done=False).batch_size == (2, 4)
    closed = []
    monkeypatch.setattr(game, "close", lambda: closed.append(True))
    env.close()
    assert closed == [True]
    assert env.is_closed
