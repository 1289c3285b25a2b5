"""Each MARL library takes the flat, normalised env through its own wrapper, with its own checker.

One test per library (slow tier): construct the env through the library's PettingZoo wrapper, run
the library's checker where it has one, then step a few hundred steps with random actions and with
the library's freshly initialised (untrained) policy. The snippets of docs/MARL.md (``test_docs_snippets``)
show the same roads as a user writes them; these tests pin the checkers and the random half.
AgileRL needs a virtual environment of its own (``test_marl_agilerl.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

from imitation_env import imitation_game_v0

pytestmark = pytest.mark.slow

MARL = {"obs_type": "flat", "action_type": "normalized"}
STEPS = 300


def test_torchrl_parallel_and_aec_wrappers_pass_check_env_specs() -> None:
    torchrl_envs = pytest.importorskip("torchrl.envs")
    from torchrl.envs.utils import check_env_specs

    parallel = torchrl_envs.PettingZooWrapper(
        imitation_game_v0.parallel_env(num_agents=3, num_games=40, **MARL),
        use_mask=False,
        categorical_actions=False,
        return_state=True,
        seed=0,
    )
    check_env_specs(parallel)
    rollout = parallel.rollout(STEPS, break_when_any_done=False)  # random actions
    assert rollout["agent", "observation"].shape[-2:] == (3, 14 + 3 * 50)
    assert bool(np.isfinite(rollout["next", "agent", "reward"].numpy()).all())

    aec = torchrl_envs.PettingZooWrapper(
        imitation_game_v0.env(num_agents=2, num_games=40, **MARL), use_mask=True, seed=0
    )
    check_env_specs(aec)
    assert aec.rollout(STEPS, break_when_any_done=False).batch_size[0] == STEPS


def test_rllib_checker_and_random_and_initial_policy_steps() -> None:
    pytest.importorskip("ray.rllib")
    import torch
    from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import (
        DefaultPPOTorchRLModule,
    )
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv, PettingZooEnv
    from ray.rllib.utils.pre_checks.env import check_multiagent_environments

    parallel = ParallelPettingZooEnv(imitation_game_v0.parallel_env(num_games=40, **MARL))
    check_multiagent_environments(parallel)
    aec = PettingZooEnv(imitation_game_v0.env(num_games=40, **MARL))
    check_multiagent_environments(aec)

    agent = parallel.get_agent_ids().pop() if hasattr(parallel, "get_agent_ids") else "agent_0"
    module = RLModuleSpec(
        module_class=DefaultPPOTorchRLModule,
        observation_space=parallel.observation_space[agent],
        action_space=parallel.action_space[agent],
        model_config=DefaultModelConfig(),
    ).build()
    for policy in ("random", "initial"):
        observations, _ = parallel.reset(seed=0)
        for _ in range(STEPS):
            if policy == "random":
                actions = {a: parallel.action_space[a].sample() for a in observations}
            else:
                batch = torch.as_tensor(np.stack(list(observations.values())))
                out = module.forward_inference({"obs": batch})
                dist = module.get_inference_action_dist_cls().from_logits(out["action_dist_inputs"])
                sampled = dist.sample().numpy()
                actions = dict(zip(observations, sampled, strict=True))
            observations, rewards, terminations, truncations, _ = parallel.step(actions)
            assert all(np.isfinite(r) for r in rewards.values())
            if terminations["__all__"] or truncations["__all__"]:
                observations, _ = parallel.reset()


def test_sb3_supersuit_vector_env_with_random_and_initial_policy() -> None:
    ss = pytest.importorskip("supersuit")
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecCheckNan

    vec = ss.pettingzoo_env_to_vec_env_v1(imitation_game_v0.parallel_env(num_games=40, **MARL))
    vec = ss.concat_vec_envs_v1(vec, 2, num_cpus=0, base_class="stable_baselines3")
    try:
        checked = VecCheckNan(vec, raise_exception=True)  # SB3's checker for vector envs
        # no seed=: SuperSuit's Stable-Baselines3 vector env has no seed()
        model = PPO("MlpPolicy", vec, n_steps=32, batch_size=32, n_epochs=1)
        observations = checked.reset()
        assert checked.observation_space.contains(observations[0])
        for step in range(STEPS):
            if step % 2:
                actions = np.stack([checked.action_space.sample() for _ in range(checked.num_envs)])
            else:
                actions, _ = model.predict(observations, deterministic=False)
            observations, rewards, _dones, _ = checked.step(actions)
            assert np.isfinite(rewards).all()
    finally:
        vec.close()


def test_tianshou_pettingzoo_env_steps_with_random_actions() -> None:
    tianshou_env = pytest.importorskip("tianshou.env")
    env = tianshou_env.PettingZooEnv(imitation_game_v0.env(num_games=40, **MARL))
    observation, _ = env.reset(seed=0)
    for _ in range(STEPS):
        assert env.observation_space.contains(observation["obs"])
        observation, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.isfinite(reward).all()
        if terminated or truncated:
            observation, _ = env.reset()
