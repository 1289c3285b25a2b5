"""The language-game instruments on hand-made populations with known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from baselines.agents.repertoire import Repertoire
from baselines.reproduction.experiments import run_once
from baselines.reproduction.instruments import (
    Turnover,
    alignment,
    convergence_games,
    noise_radius,
    random_repertoire_success,
    role_success,
    summarise_instruments,
)
from baselines.reproduction.metrics import CategoryVariance, TrajectoryDistance
from imitation_env import dtw
from imitation_env.body import Body
from imitation_env.noise import Noise
from imitation_env.robot import Arm
from imitation_env.vision import Camera

ARM = Arm()
ACTIONS = ARM.sample_reachable(np.random.default_rng(0), 8).reshape(4, 6)


def test_role_success_by_hand() -> None:
    # agent 0 initiates 3 games (2 won) with agent 1, agent 1 initiates 1 (lost) with agent 2.
    out = role_success([0, 0, 0, 1], [1, 1, 1, 2], [True, True, False, False], 3)
    assert out["as_initiator"] == [2 / 3, 0.0, None]
    assert out["as_imitator"] == [None, 2 / 3, 0.0]
    assert out["per_agent"] == [2 / 3, 2 / 4, 0.0]
    assert out["pairwise"][0][1] == 2 / 3
    assert out["pairwise"][1][2] == 0.0
    assert out["pairwise"][2][0] is None
    assert out["pairwise_games"] == [[0, 3, 0], [0, 0, 1], [0, 0, 0]]


@pytest.mark.parametrize(
    ("args", "match"),
    [(([0], [0], [True], 2), "itself"), (([0], [2], [True], 2), "indices"),
     (([0, 1], [1], [True], 2), "equal length"), (([0], [1], [True], 1), "num_agents")],
)  # fmt: skip
def test_role_success_refuses_bad_games(args: tuple, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        role_success(*args)


def test_alignment_of_identical_repertoires_is_complete() -> None:
    assert alignment([ACTIONS, ACTIONS[::-1]], radius=1e-9) == {"aligned": 1.0, "mutual": 1.0}


def test_alignment_counts_counterparts_within_the_radius_and_mutual_neighbours() -> None:
    near = ACTIONS[1] + 0.01  # a slightly moved copy of category 1: not within a tiny radius
    a = ACTIONS[:2]
    b = np.stack([ACTIONS[0], near])
    tiny = alignment([a, b], radius=1e-9)
    assert tiny["aligned"] == 0.5  # only the shared category 0, both ways
    assert tiny["mutual"] == 1.0  # 0 <-> 0 and 1 <-> near
    assert alignment([a, b], radius=10.0)["aligned"] == 1.0


def test_alignment_equals_both_searches_of_every_ordered_pair() -> None:
    # the definition searched A -> B and B -> A for every ordered pair (each search twice);
    # alignment searches each once: the same values, bit for bit
    rng = np.random.default_rng(3)
    sets = [ARM.sample_reachable(rng, 2 * k).reshape(k, 6) for k in (7, 1, 12, 5)]
    distance = TrajectoryDistance(ARM, 20)
    prepared = [distance.prepare(s) for s in sets]
    searched = {
        (i, j): (dtw.nearest_many(a, b), dtw.nearest_many(b, a))
        for i, a in enumerate(prepared)
        for j, b in enumerate(prepared)
        if i != j
    }
    # a radius that separates the pairs' nearest distances into two halves
    radius = float(np.median(np.concatenate([ab[1] for ab, _ in searched.values()])))
    aligned, mutual = [], []
    for (i, _), ((a_to_b, d_ab), (b_to_a, _)) in searched.items():
        aligned.append(float(np.mean(d_ab <= radius)))
        mutual.append(float(np.mean(b_to_a[a_to_b] == np.arange(len(prepared[i])))))
    expected = {"aligned": float(np.mean(aligned)), "mutual": float(np.mean(mutual))}
    assert 0 < expected["aligned"] < 1
    assert 0 < expected["mutual"] < 1
    assert alignment(sets, radius, distance) == expected


def test_alignment_reuses_the_searches_of_the_cv_tracker() -> None:
    rng = np.random.default_rng(5)
    sets = [ARM.sample_reachable(rng, 2 * k).reshape(k, 6) for k in (6, 9, 4)]
    distance = TrajectoryDistance(ARM, 20)
    tracker = CategoryVariance(distance)
    tracker(sets)
    searches = tracker.searches(sets)
    assert len(searches) == 6
    radius = 0.05
    assert alignment(sets, radius, distance, searches) == alignment(sets, radius, distance)
    some = dict(list(searches.items())[:2])  # the others are searched
    assert alignment(sets, radius, distance, some) == alignment(sets, radius, distance)
    wrong = {(0, 1): (np.zeros(5, dtype=np.int64), np.zeros(5))}
    with pytest.raises(ValueError, match="not searches of set 0"):
        alignment(sets, radius, distance, wrong)
    with pytest.raises(ValueError, match="NaN"):
        alignment([sets[0], np.full((2, 6), np.nan)], radius, distance, searches)


def test_alignment_needs_two_non_empty_sets() -> None:
    with pytest.raises(ValueError, match="two non-empty"):
        alignment([ACTIONS, np.empty((0, 6))], radius=0.1)


def repertoire_with(origins: list[str]) -> Repertoire:
    rep = Repertoire(4)
    for origin, action in zip(origins, ACTIONS, strict=False):
        rep.add(action, np.zeros((4, 3)), origin)
    return rep


def test_turnover_by_hand() -> None:
    rep = repertoire_with(["empty", "random", "failure"])
    turnover = Turnover()
    first = turnover.update(100, rep)
    assert (first["adds_empty"], first["adds_random"], first["adds_failure"]) == (1, 1, 1)
    for _ in range(5):
        rep.record(1, False)  # category id 1: used 5 times, removed at the block ending at 300
    assert turnover.update(200, rep)["removals"] == 0
    rep.remove(np.array([False, True, False]))
    # added and removed within one block: lifetime 0
    rep.add(ACTIONS[3], np.zeros((4, 3)), "random")
    for _ in range(5):
        rep.record(2, True)
    rep.remove(np.array([False, False, True]))
    third = turnover.update(300, rep)
    assert third["removals"] == 2
    assert third["adds_random"] == 1
    summary = turnover.summary()
    assert summary["additions"] == {"empty": 1, "random": 2, "failure": 1, "other": 0}
    assert summary["removals"] == 2
    assert sorted(turnover.lifetimes) == [0, 200]
    assert summary["ever_added"] == 4
    assert summary["share_used_5_times"] == 0.5  # the two removed ones, not the two unused


def test_turnover_summary_before_any_update_counts_nothing() -> None:
    summary = Turnover().summary()
    assert summary["ever_added"] == 0
    assert summary["removals"] == 0
    assert summary["additions"] == dict.fromkeys(["empty", "random", "failure", "other"], 0)


def test_convergence_games_finds_where_the_run_settles() -> None:
    success = [0.5 + 0.04 * b for b in range(10)] + [0.9] * 30
    rows = [{"games": 100 * (b + 1), "success": s, "cv": 1.0} for b, s in enumerate(success)]
    assert convergence_games(rows) == 1000  # block 9 (0.86) is the first within 0.05 of 0.9
    rows[20]["cv"] = 3.0  # a CV excursion later moves it
    assert convergence_games(rows) == 2200
    assert convergence_games([{"games": 100, "success": 1.0, "cv": None}]) is None


def bodies(noise: float) -> list[Body]:
    return [
        Body(ARM, Camera.identity(), 20, Noise(noise), Noise(noise), True, np.random.default_rng(i))
        for i in range(2)
    ]


def test_random_repertoire_success_with_one_category_each_is_one() -> None:
    sets = [ACTIONS[:1], ACTIONS[1:2]]
    assert random_repertoire_success(bodies(0.05), sets, np.random.default_rng(0), 50) == 1.0


def test_random_repertoire_success_of_shared_noise_free_categories_is_one() -> None:
    rng = np.random.default_rng(0)
    assert random_repertoire_success(bodies(0.0), [ACTIONS, ACTIONS], rng, 50) == 1.0
    assert random_repertoire_success(bodies(0.0), [ACTIONS, np.empty((0, 6))], rng) is None


def test_random_repertoire_success_equals_its_games_played_step_by_step() -> None:
    # the games as section 3 describes them, with the bodies' separate execute and observe and
    # the searches' default checks: the same wins and the same draws from the stream
    rng = np.random.default_rng(5)
    population = [
        Body(ARM, Camera.random(rng), 20, Noise(0.05), Noise(0.05), True, np.random.default_rng(i))
        for i in range(3)
    ]
    sets = [ARM.sample_reachable(rng, 2 * k).reshape(k, 6) for k in (6, 0, 9)]
    reference, stream = np.random.default_rng(11), np.random.default_rng(11)
    agents = [0, 2]
    prototypes = {
        i: np.stack([population[i].observe(population[i].execute(a, reference), reference)
                     for a in sets[i]])
        for i in agents
    }  # fmt: skip
    wins = 0
    for _ in range(200):
        initiator, imitator = reference.choice(agents, size=2, replace=False)
        a = int(reference.integers(len(sets[initiator])))
        seen = population[initiator].execute(sets[initiator][a], reference)
        a_rec, _ = dtw.nearest(population[imitator].observe(seen, reference), prototypes[imitator])
        seen = population[imitator].execute(sets[imitator][a_rec], reference)
        back, _ = dtw.nearest(population[initiator].observe(seen, reference), prototypes[initiator])
        wins += int(back == a)
    assert 0 < wins < 200  # noisy enough that the games are not all won
    assert random_repertoire_success(population, sets, stream, 200) == wins / 200
    assert stream.random() == reference.random()


def test_noise_radius_grows_with_the_noise_and_is_zero_without() -> None:
    radius = [
        noise_radius(ARM, Noise(level), np.random.default_rng(1), 20) for level in (0, 0.05, 0.1)
    ]
    assert radius[0] == 0.0
    assert 0 < radius[1] < radius[2]


def test_instruments_never_change_the_game_and_appear_in_the_rows() -> None:
    plain = run_once("fig2", seed=5, games=300, instruments=False)
    measured = run_once("fig2", seed=5, games=300)
    keys = ("success", "categories", "cv", "ecv", "distance")
    assert [[r[k] for k in keys] for r in plain] == [[r[k] for k in keys] for r in measured]
    last = measured[-1]
    assert last["random_success"] is not None
    assert last["aligned"] is not None
    assert sum(r["adds_random"] + r["adds_failure"] + r["adds_empty"] for r in measured) > 0
    roles = json.loads(last["instruments"])["roles"]
    assert sum(map(sum, roles["pairwise_games"])) == 300
    summary = summarise_instruments({0: measured})
    assert summary["success_as_initiator"]["runs"] == 1
    assert summary["random_success_last"]["mean"] == last["random_success"]
    a, b = roles["as_initiator"], roles["as_imitator"]
    assert summary["role_gap_max"]["mean"] == max(abs(a[0] - b[0]), abs(a[1] - b[1]))
    assert summary["pairwise_spread"]["mean"] == abs(
        roles["pairwise"][0][1] - roles["pairwise"][1][0]
    )


def test_the_ledger_refuses_an_unknown_origin() -> None:
    with pytest.raises(ValueError, match="origin"):
        Repertoire(4).add(ACTIONS[0], np.zeros((4, 3)), "invented")
