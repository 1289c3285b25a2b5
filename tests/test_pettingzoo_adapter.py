"""PettingZoo's behaviours that the environment relies on, pinned.

``imitation_env.imitation_game.order`` (the order checks) and ``raw_env.step`` (the cumulative
rewards) are the only places that depend on how PettingZoo works inside. If an upgrade of
PettingZoo changes one of these behaviours, a test here fails, naming it.
"""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo import AECEnv
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from imitation_env import imitation_game_v0


def test_order_wrapper_keeps_its_two_flags_and_reset_sets_both():
    wrapper = OrderEnforcingWrapper(imitation_game_v0.raw_env(num_games=2))
    assert (wrapper._has_reset, wrapper._has_updated) == (False, False)
    wrapper.reset(seed=0)
    assert (wrapper._has_reset, wrapper._has_updated) == (True, True)


def test_agent_iter_needs_an_order_wrapper_and_clears_the_update_flag():
    wrapper = OrderEnforcingWrapper(imitation_game_v0.raw_env(num_games=2))
    wrapper.reset(seed=0)
    iterator = iter(wrapper.agent_iter())
    next(iterator)
    assert wrapper._has_updated is False
    wrapper.step(imitation_game_v0.make_action())
    assert wrapper._has_updated is True
    with pytest.raises(AssertionError, match="OrderEnforcingWrapper"):
        iter(type(wrapper.agent_iter())(imitation_game_v0.raw_env(num_games=2), 10)).__next__()


def test_accumulate_rewards_adds_the_step_rewards_that_last_reports():
    env = imitation_game_v0.raw_env(num_games=3)
    env.reset(seed=0)
    assert AECEnv._accumulate_rewards is type(env)._accumulate_rewards
    env._cumulative_rewards = {"agent_0": 1.0, "agent_1": 0.0}
    env.rewards = {"agent_0": 0.5, "agent_1": 2.0}
    env._accumulate_rewards()
    assert env._cumulative_rewards == {"agent_0": 1.5, "agent_1": 2.0}
    _, reward, *_ = env.last(observe=False)
    assert reward == env._cumulative_rewards[env.agent_selection]


def _outcome(call):
    try:
        call()
    except Exception as error:  # the kind and the message are what is compared
        return type(error).__name__, str(error)
    return None


@pytest.mark.parametrize(
    "call",
    [
        lambda e: e.agents,
        lambda e: e.agent_selection,
        lambda e: e.rewards,
        lambda e: e.terminations,
        lambda e: e.truncations,
        lambda e: e.infos,
        lambda e: e.num_agents,
        lambda e: e.last(),
        lambda e: e.step(imitation_game_v0.make_action()),
        lambda e: e.observe("agent_0"),
        lambda e: e.state(),
        lambda e: e.render(),
        lambda e: e.agent_iter(),
    ],
)
def test_the_fast_order_checks_refuse_what_pettingzoos_refuse_before_reset(call):
    ours = imitation_game_v0.env(num_games=2)
    theirs = OrderEnforcingWrapper(imitation_game_v0.raw_env(num_games=2))
    expected = _outcome(lambda: call(theirs))
    assert expected is not None
    kind, message = expected
    got = _outcome(lambda: call(ours))
    assert got is not None
    assert got[0] == kind
    # ``last`` names the first attribute it reads, which differs between the two
    assert got[1] == message or "cannot be accessed before reset" in got[1]


def test_the_fast_order_checks_play_the_same_episode_as_pettingzoos():
    ours = imitation_game_v0.env(num_games=4, num_agents=3)
    theirs = OrderEnforcingWrapper(imitation_game_v0.raw_env(num_games=4, num_agents=3))
    logs = []
    for wrapped in (ours, theirs):
        wrapped.reset(seed=11)
        log = []
        for agent in wrapped.agent_iter():
            observation, reward, termination, truncation, info = wrapped.last()
            log.append((agent, observation["phase"], reward, truncation, sorted(info)))
            wrapped.step(None if termination or truncation else imitation_game_v0.make_action())
        logs.append(log)
    assert logs[0] == logs[1]
    assert len(logs[0]) > 4


def test_a_refused_reset_leaves_the_fast_wrapper_unreset():
    env = imitation_game_v0.env(num_games=2)
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed=True)
    assert not env.has_reset
    with pytest.raises(AttributeError, match="before reset"):
        _ = env.agents
    env.reset(seed=np.int64(1))
    assert env.has_reset
