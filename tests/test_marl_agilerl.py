"""AgileRL: the AgileRL block of docs/MARL.md, and PettingZoo's tests under the PettingZoo AgileRL pins.

AgileRL pins PettingZoo < 1.27, so it lives in a virtual environment of its own (``.ci/run`` makes
``.venv-agilerl`` and runs this file there); elsewhere the tests are skipped.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from doc_snippets import ROOT, markdown_blocks, run_python
from pettingzoo.test import api_test, parallel_api_test

from imitation_env import imitation_game_v0

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("agilerl") is None, reason="AgileRL is not installed here"
)


def _marl_block(library: str) -> str:
    """The python block of docs/MARL.md that imports ``library``."""
    document = ROOT / "docs" / "MARL.md"
    blocks = [code for _, code, _ in markdown_blocks(document) if f"from {library}" in code]
    assert len(blocks) == 1, f"expected one block importing {library}, got {len(blocks)}"
    return blocks[0]


def test_the_documented_agilerl_block_runs():
    result = run_python(_marl_block("agilerl"))
    assert result.returncode == 0, result.stderr


def test_maddpg_steps_the_flat_env_and_pettingzoo_tests_pass_here():
    from agilerl.algorithms import MADDPG

    api_test(imitation_game_v0.env(obs_type="flat", action_type="normalized", num_games=30))
    parallel_api_test(
        imitation_game_v0.parallel_env(obs_type="flat", action_type="normalized", num_games=30)
    )
    env = imitation_game_v0.parallel_env(
        num_agents=3, obs_type="flat", action_type="normalized", num_games=100
    )
    agents = env.possible_agents
    maddpg = MADDPG(
        observation_spaces=[env.observation_space(a) for a in agents],
        action_spaces=[env.action_space(a) for a in agents],
        agent_ids=agents,
    )
    observations, infos = env.reset(seed=0)
    steps = 0
    while env.agents:
        actions, _ = maddpg.get_action(observations, infos)  # the initial policy, exploring
        actions = {a: np.asarray(actions[a]).reshape(-1) for a in env.agents}
        observations, _, _, _, infos = env.step(actions)
        steps += 1
    assert steps == 400
