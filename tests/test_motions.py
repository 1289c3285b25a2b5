"""The ground truth about motions: same-motion threshold, clustering, discrimination verdict, reward."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from imitation_env import imitation_game_v0
from imitation_env.imitation_game_v0 import make_action
from imitation_env.motions import (
    DISCRIMINATION_WINDOW,
    RecentDemonstrations,
    cluster_motions,
    same_motion_threshold,
)
from imitation_env.noise import Noise, NoiseAnchor
from imitation_env.robot import Arm


def test_threshold_is_zero_without_noise_and_grows_with_it():
    levels = [same_motion_threshold(Noise(level)) for level in (0.0, 0.02, 0.05, 0.1)]
    assert levels[0] == 0.0
    assert all(a < b for a, b in itertools.pairwise(levels))


def test_threshold_covers_most_repeated_executions():
    arm, noise = Arm(), Noise(0.05)
    theta = same_motion_threshold(noise)
    rng = np.random.default_rng(5)
    anchor = NoiseAnchor.of_arm(arm)
    within = []
    for action in arm.sample_reachable(rng, 400).reshape(200, 2, 3):
        a, b = (
            arm.trajectory(*noise.perturb(action, anchor, rng, role="execution"), 50)
            for _ in range(2)
        )
        within.append(_dtw(a, b) <= theta)
    assert 0.9 <= np.mean(within) <= 0.99  # the 0.95 quantile, estimated on other draws


def _dtw(a, b):
    from imitation_env import dtw

    return dtw.distance(a, b)


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"noise": 0.05}, TypeError),
        ({"noise": Noise(0.05), "num_samples": 1}, ValueError),
        ({"noise": Noise(0.05), "quantile": 0.0}, ValueError),
        ({"noise": Noise(0.05), "samples": 0}, ValueError),
    ],
)
def test_threshold_rejects_bad_arguments(kwargs, error):
    with pytest.raises(error):
        same_motion_threshold(**kwargs)


def test_cluster_labels_known_groups_in_order_of_appearance():
    # points on a line: {0, 0.1} and {5, 5.05} and {9}
    x = np.array([5.0, 0.0, 5.05, 9.0, 0.1])
    labels = cluster_motions(np.abs(x[:, None] - x[None, :]), 0.2)
    assert labels.tolist() == [0, 1, 0, 2, 1]
    assert cluster_motions(np.zeros((1, 1)), 0.0).tolist() == [0]
    assert cluster_motions(np.zeros((0, 0)), 0.0).tolist() == []


@pytest.mark.parametrize(
    ("matrix", "threshold"),
    [
        (np.zeros((2, 3)), 0.1),
        (np.array([[0.0, 1.0], [2.0, 0.0]]), 0.1),
        (np.array([[0.0, -1.0], [-1.0, 0.0]]), 0.1),
        (np.zeros((2, 2)), -1.0),
        (np.zeros((2, 2)), float("nan")),
    ],
)
def test_cluster_rejects_bad_input(matrix, threshold):
    with pytest.raises(ValueError, match=r"distances|threshold"):
        cluster_motions(matrix, threshold)


def _line(offset: float) -> np.ndarray:
    t = np.linspace(0.0, 1.0, 10)
    return np.stack([t + offset, np.zeros_like(t), np.zeros_like(t)], axis=1)


def test_one_repeated_motion_earns_no_bits_however_well_copied():
    recent = RecentDemonstrations(threshold=0.01)
    verdicts = [recent.judge(_line(0.0), _line(0.0)) for _ in range(10)]
    assert all(v.success for v in verdicts)
    assert [v.bits for v in verdicts] == [0.0] * 10
    assert verdicts[-1].categories == 1


def test_two_alternating_motions_copied_earn_one_bit_once_both_repeat():
    recent = RecentDemonstrations(threshold=0.01)
    bits = [recent.judge(_line(k % 2), _line(k % 2)).bits for k in range(6)]
    # games 0, 1: nothing repeated yet; game 2: motion 0 repeats but 1 has not (k = 1)
    assert bits == [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]


def test_imitating_the_other_motion_fails():
    recent = RecentDemonstrations(threshold=0.01)
    for k in range(4):
        recent.judge(_line(k % 2), _line(k % 2))
    verdict = recent.judge(_line(0.0), _line(1.0))
    assert not verdict.success
    assert verdict.repeated
    assert verdict.bits == 0.0


def test_never_repeated_motions_earn_nothing_and_window_forgets():
    recent = RecentDemonstrations(threshold=0.01, window=3)
    verdicts = [recent.judge(_line(float(k)), _line(float(k))) for k in range(8)]
    assert not any(v.repeated for v in verdicts)
    assert sum(v.bits for v in verdicts) == 0.0
    assert len(recent) == 3


def test_recent_demonstrations_rejects_bad_arguments():
    with pytest.raises(ValueError, match="threshold"):
        RecentDemonstrations(threshold=-1.0)
    with pytest.raises(ValueError, match="window"):
        RecentDemonstrations(threshold=0.1, window=0)


def _play(motions, reward="discrimination", **kwargs):
    """Both agents play ``motions[k]`` in game k (as initiator and as imitator); every step logged."""
    env = imitation_game_v0.env(num_games=len(motions), reward=reward, pairing="fixed", **kwargs)
    env.reset(seed=3)
    steps, infos = [], []
    for agent in env.agent_iter():
        _, _, termination, truncation, info = env.last()
        if info and (not infos or infos[-1]["game"] != info["game"]):
            infos.append(info)
        if termination or truncation:
            env.step(None)
            continue
        phase = int(env.observe(agent)["phase"])
        env.step(make_action(motions[len(infos) % len(motions)], success=True))
        steps.append((phase, dict(env.rewards)))
    return steps, infos


def test_discrimination_reward_is_the_bits_at_imitate_for_both_players():
    motions = Arm().sample_reachable(np.random.default_rng(1), 4).reshape(2, 6)
    steps, infos = _play([motions[k % 2] for k in range(12)])
    assert all("ground_truth" in info and "bits" in info for info in infos)
    imitate = [rewards for phase, rewards in steps if phase == 2]
    assert [r["agent_0"] for r in imitate] == [info["bits"] for info in infos]
    assert all(r["agent_0"] == r["agent_1"] for r in imitate)
    assert all(sum(r.values()) == 0.0 for phase, r in steps if phase != 2)
    assert infos[-1]["bits"] == 1.0  # two shared, repeated, copied motions: one bit
    assert all(info["ground_truth"] for info in infos)


def test_discrimination_is_deterministic_and_leaves_other_rewards_alone():
    motions = Arm().sample_reachable(np.random.default_rng(2), 12).reshape(6, 6)
    assert _play(list(motions) * 2) == _play(list(motions) * 2)
    _, verdict_infos = _play(list(motions), reward="verdict")
    assert set(verdict_infos[0]) == {"game", "initiator", "imitator", "success", "distance"}


def test_window_is_documented_value():
    # the env's docstring and the 4-bit ceiling quoted in docs/LEARNED.md assume this window
    assert DISCRIMINATION_WINDOW == 32
