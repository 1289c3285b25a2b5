"""AgileRL: the README's AgileRL block, and PettingZoo's tests under the PettingZoo AgileRL pins.

AgileRL pins PettingZoo < 1.27, so it lives in a virtual environment of its own (``.ci/run`` makes
``.venv-agilerl`` and runs this file there); elsewhere the tests are skipped.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test

from imitation_env import imitation_game_v0

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("agilerl") is None, reason="AgileRL is not installed here"
)


def _readme_block(library: str) -> str:
    """The README's python block that imports ``library`` (the snippet test's own extraction)."""
    spec = importlib.util.spec_from_file_location(
        "snippets", ROOT / "tests" / "test_docs_snippets.py"
    )
    snippets = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(snippets)
    blocks = [
        code for _, code, _ in snippets._blocks(ROOT / "README.md") if f"from {library}" in code
    ]
    assert len(blocks) == 1, f"expected one README block importing {library}, got {len(blocks)}"
    return blocks[0]


def test_the_readme_agilerl_block_runs():
    environment = dict(os.environ)
    environment["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT), *filter(None, [environment.get("PYTHONPATH")])]
    )
    result = subprocess.run(
        [sys.executable, "-c", _readme_block("agilerl")],
        cwd=ROOT,
        env=environment,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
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
