"""Tests of baselines.rl.warm_start: any torch actor, each intent at a distinct motion."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines.rl.marl import MarlConfig, intent_motions  # noqa: E402
from baselines.rl.warm_start import warm_start  # noqa: E402
from imitation_env import imitation_game_v0  # noqa: E402
from imitation_env.imitation_game_v0 import Phase  # noqa: E402

INTENTS, SAMPLES = 4, 10


def actor() -> torch.nn.Module:
    torch.manual_seed(0)
    size = (
        imitation_game_v0.parallel_env(
            obs_type="flat", action_type="normalized", intents=INTENTS, num_samples=SAMPLES
        )
        .observation_space("agent_0")
        .shape[0]
    )
    return torch.nn.Sequential(
        torch.nn.Linear(size, 64), torch.nn.Tanh(), torch.nn.Linear(64, 7), torch.nn.Tanh()
    )


def demonstrations(net: torch.nn.Module) -> np.ndarray:
    """The motion (6,) the actor demonstrates for each intent, in the env's DEMONSTRATE observation."""
    env = imitation_game_v0.parallel_env(
        obs_type="flat", action_type="normalized", intents=INTENTS, num_samples=SAMPLES
    )
    observations, _ = env.reset(seed=5)
    found: dict[int, np.ndarray] = {}
    rng = np.random.default_rng(0)
    while len(found) < INTENTS:
        for observation in observations.values():
            if np.argmax(observation[: len(Phase)]) == Phase.DEMONSTRATE:
                with torch.no_grad():
                    action = net(torch.as_tensor(observation)[None])[0].numpy()
                found[int(np.argmax(observation[-INTENTS:]))] = action[:6]
        actions = {a: rng.uniform(-1, 1, 7).astype(np.float32) for a in env.agents}
        observations, *_ = env.step(actions)
    return np.stack([found[k] for k in range(INTENTS)])


def test_each_intent_starts_at_its_own_target_motion():
    net = actor()
    before = demonstrations(net)
    residual = warm_start(net, net.parameters(), intents=INTENTS, num_samples=SAMPLES, steps=300)
    after = demonstrations(net)
    targets = intent_motions(MarlConfig(intents=INTENTS, num_samples=SAMPLES, seed=0))[0]
    assert residual < 0.1
    assert np.abs(after - targets).max() < 0.3
    spread = lambda motions: min(  # noqa: E731
        np.abs(motions[i] - motions[j]).max() for i in range(INTENTS) for j in range(i)
    )
    assert spread(before) < 0.2  # a fresh network hardly depends on its intent
    assert spread(after) > 0.3  # distinct motions, one per intent


def test_the_same_seed_gives_the_same_warm_start():
    first, second = actor(), actor()
    warm_start(first, first.parameters(), intents=INTENTS, num_samples=SAMPLES, steps=20)
    warm_start(second, second.parameters(), intents=INTENTS, num_samples=SAMPLES, steps=20)
    for a, b in zip(first.parameters(), second.parameters(), strict=True):
        assert torch.equal(a, b)


@pytest.mark.parametrize(
    ("arguments", "error"),
    [
        ({"intents": 1}, ValueError),
        ({"steps": 0}, ValueError),
        ({"learning_rate": 0.0}, ValueError),
        ({"num_agents": True}, TypeError),
        ({"groups": 1.5}, TypeError),
    ],
)
def test_bad_arguments_are_refused(arguments, error):
    net = actor()
    with pytest.raises(error):
        warm_start(net, net.parameters(), **arguments)


def test_mean_must_be_callable():
    with pytest.raises(TypeError, match="mean must be callable"):
        warm_start(None, [])  # type: ignore[arg-type]
