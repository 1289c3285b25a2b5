"""Ground-truth repertoire measures and probe populations, on populations with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.agents.learners import make_learner
from baselines.agents.probes import (
    ConstantPolicy,
    Copier,
    FixedJudge,
    FixedRepertoire,
    IgnoresO1,
    shared_motions,
)
from baselines.agents.random_policy import RandomPolicy
from baselines.reproduction.population import (
    DemonstrationRecorder,
    clustered_repertoire,
    distinct_motions,
    measure,
    measure_over,
)

QUIET = {"execution_noise": 0.0, "observation_noise": 0.0}


def test_distinct_motions_counts_repeated_clusters_only():
    motions = shared_motions(4, 1)
    actions = np.concatenate([motions[[0, 1, 2, 0, 1, 2, 2]], motions[[3]]])
    assert distinct_motions(actions, 0.01) == 3
    assert distinct_motions(np.zeros((0, 6)), 0.01) == 0
    repertoire = clustered_repertoire(actions, 0.01)
    np.testing.assert_array_equal(repertoire, motions[[0, 1, 2]])


def test_medoid_is_the_central_member():
    base = shared_motions(1, 2)[0]
    nudged = [base + d for d in (0.0, 0.004, 0.008)]
    repertoire = clustered_repertoire(np.stack([nudged[2], nudged[0], nudged[1]]), 1.0)
    np.testing.assert_array_equal(repertoire, [nudged[1]])


def _pair(make):
    return {"agent_0": make(), "agent_1": make()}


def test_constant_population_has_one_motion_and_no_bits():
    result = measure(_pair(ConstantPolicy), seed=0, num_games=40)
    assert result["motions"] == 1
    assert result["bits"] == 0.0
    assert result["ground_truth_success"] == 1.0
    assert result["judged_success"] == 1.0
    assert result["cv"] == 0.0
    assert result["sizes"] == [1, 1]


@pytest.mark.parametrize("k", [2, 4])
def test_shared_repertoire_of_k_motions_earns_log2_k_bits(k):
    motions = shared_motions(k, 3)
    result = measure(_pair(lambda: FixedRepertoire(motions)), 0, 120, last=40, **QUIET)
    assert result["motions"] == k
    assert result["bits"] == pytest.approx(np.log2(k))
    assert result["ground_truth_success"] == 1.0
    assert result["cv"] == 0.0
    assert result["cv_ratio"] == 0.0


def test_unshared_repertoires_are_as_far_apart_as_chance():
    result = measure_over(lambda: _pair(lambda: FixedRepertoire(count=6)), [0, 1, 2], 150)
    ratios = [r["cv_ratio"] for r in result["per_seed"]]
    assert 0.6 < np.mean(ratios) < 1.4
    shared = measure(_pair(lambda: FixedRepertoire(shared_motions(6, 0))), 0, 150)
    assert shared["bits"] > result["mean"]["bits"] + 0.5


def test_the_ecv_is_drawn_from_its_own_stream_of_the_seed_not_the_games():
    from baselines.reproduction.metrics import (
        TrajectoryDistance,
        ecv_stream,
        expected_category_variance,
    )

    result = measure(_pair(lambda: FixedRepertoire(count=4)), 5, 80)
    distance = TrajectoryDistance()
    ecv = expected_category_variance(result["sizes"], ecv_stream(5), distance=distance)
    assert result["ecv"] == ecv
    # the game's own stream (its cameras and noise) would give another draw
    game_stream = np.random.default_rng(5)
    assert expected_category_variance(result["sizes"], game_stream, distance=distance) != ecv


def test_random_and_copier_populations_repeat_nothing():
    for make in (RandomPolicy, Copier):
        result = measure(_pair(make), seed=1, num_games=60)
        assert result["motions"] == 0
        assert result["bits"] == 0.0
        assert result["cv"] is None
    assert measure(_pair(Copier), seed=1, num_games=60)["ground_truth_success"] > 0.9


def test_judges_and_o1_do_not_buy_bits():
    paper = measure(_pair(lambda: make_learner("imitator")), 4, 150, last=80)
    liar = measure(_pair(lambda: FixedJudge(make_learner("imitator"), True)), 4, 150, last=80)
    deaf = measure(_pair(lambda: IgnoresO1(make_learner("imitator"))), 4, 150, last=80)
    assert liar["judged_success"] == 1.0
    assert liar["bits"] < paper["bits"]
    assert deaf["ground_truth_success"] < paper["ground_truth_success"]


def test_recorder_logs_one_demonstration_per_game():
    log: list = []
    policy = DemonstrationRecorder(ConstantPolicy(), log)
    from baselines.agents.rollout import rollout

    rollout({"agent_0": policy, "agent_1": DemonstrationRecorder(RandomPolicy(), log)}, 0, 25)
    assert len(log) == 25
    assert {agent for agent, _ in log} == {"agent_0", "agent_1"}


def test_measure_is_deterministic_and_checks_its_arguments():
    assert measure(_pair(RandomPolicy), 2, 20) == measure(_pair(RandomPolicy), 2, 20)
    with pytest.raises(ValueError, match="reward"):
        measure(_pair(RandomPolicy), 0, 10, reward="verdict")
    with pytest.raises(ValueError, match="last"):
        measure(_pair(RandomPolicy), 0, 10, last=11)
    with pytest.raises(ValueError, match="seed"):
        measure_over(lambda: _pair(RandomPolicy), [], 10)
    with pytest.raises(ValueError, match="exactly one"):
        FixedRepertoire()
