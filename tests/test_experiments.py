"""One run through the PettingZoo loop, seeds, the parallel runner and the console script."""

from __future__ import annotations

import json
from dataclasses import asdict, replace

import numpy as np
import pytest

from baselines.agents.parameters import GameParameters
from baselines.agents.random_policy import RandomPolicy
from baselines.cli import main
from baselines.reproduction import runner
from baselines.reproduction.experiments import EXPERIMENTS, Experiment, resolve, run_once, run_seed
from baselines.reproduction.runner import BLOCK_COLUMNS, play_run, read_rows, reproduce, write_rows
from baselines.reproduction.summary import format_table, summarise
from baselines.sweep.store import RunStore, SweepLocked


def test_run_once_rows_blocks_and_determinism():
    rows = run_once("fig2", seed=11, games=250, run=4)
    assert [row["games"] for row in rows] == [100, 200, 250]
    assert [row["block"] for row in rows] == [0, 1, 2]
    assert all(tuple(k for k in row if k != "instruments") == BLOCK_COLUMNS for row in rows)
    assert rows[-1]["instruments"] is not None
    assert rows[0]["instruments"] is None
    assert all(
        row["run"] == 4 and row["seed"] == 11 and row["experiment"] == "fig2" for row in rows
    )
    assert all(0 <= row["success"] <= 1 and row["categories"] >= 1 for row in rows)
    assert all(row["cv"] is not None and row["cv"] < row["ecv"] for row in rows[1:])
    assert run_once("fig2", seed=11, games=250, run=4) == rows
    assert run_once("fig2", seed=12, games=250, run=4) != rows


def test_run_once_plays_raw_env_as_the_wrapped_env_would(monkeypatch):
    """run_once plays raw_env (no order-enforcing wrapper): the wrapped env gives the same rows."""
    from imitation_env import imitation_game_v0

    delivered = []
    raw = run_once("fig2", seed=3, games=300, on_block=lambda games, _: delivered.append(games))
    assert delivered == [row["games"] for row in raw]  # on_block is called as each block ends
    monkeypatch.setattr(imitation_game_v0, "raw_env", imitation_game_v0.env)
    assert run_once("fig2", seed=3, games=300) == raw


def test_run_once_cv_and_ecv_equal_the_plain_category_variance(monkeypatch):
    """The rows' CV and ECV, measured by CategoryVariance, are exactly category_variance's."""
    from baselines.reproduction import metrics

    tracked = run_once("fig3", seed=4, games=1500, instruments=False)
    assert all(row["cv"] is not None and row["ecv"] is not None for row in tracked[1:])

    def plain(self, population):
        return metrics.category_variance(population, self.distance)

    monkeypatch.setattr(metrics.CategoryVariance, "__call__", plain)
    assert run_once("fig3", seed=4, games=1500, instruments=False) == tracked


def test_run_once_variant_uncalibrated_and_five_agents():
    rows = run_once("fig6_5agents", seed=1, games=200)
    assert len(rows) == 2
    assert rows[-1]["games"] == 200
    config = replace(EXPERIMENTS["fig6"], failure_rule="always_shift", selection="least_successful")
    assert len(run_once(config, GameParameters(num_samples=20), seed=2, games=100)) == 1


def test_run_once_refuses_bad_arguments():
    with pytest.raises(ValueError, match="computed from"):
        run_once("fig4")
    with pytest.raises(ValueError, match="unknown experiment"):
        run_once("fig9")
    with pytest.raises(ValueError, match="games"):
        run_once("fig2", games=0)
    with pytest.raises(ValueError, match="failure_rule"):
        Experiment("x", 2, True, True, "initiator", failure_rule="never")


def test_configs_take_numpy_integers_as_plain_ints_and_refuse_bools():
    # The integer rule of imitation_env.checks: numpy integers count, bools do not; what is stored
    # is a plain int, so that asdict() of a config stays JSON.
    experiment = Experiment("x", np.int64(3), True, True, "initiator", num_games=np.int32(100))
    parameters = GameParameters(num_samples=np.int64(20), removal_uses=np.uint8(3))
    json.dumps([asdict(experiment), asdict(parameters)])
    assert type(experiment.num_agents) is int
    assert type(parameters.num_samples) is int
    with pytest.raises(TypeError, match=r"Experiment\.runs must be an integer, got bool"):
        Experiment("x", 2, True, True, "initiator", runs=True)
    with pytest.raises(ValueError, match=r"Experiment\.runs must be >= 1, got 0"):
        Experiment("x", 2, True, True, "initiator", runs=0)
    with pytest.raises(TypeError, match=r"GameParameters\.removal_uses must be an integer"):
        GameParameters(removal_uses=True)
    with pytest.raises(ValueError, match=r"GameParameters\.noise_mode must be one of"):
        GameParameters(noise_mode="loud")


def test_run_seeds_are_stable_and_distinct():
    seeds = {run_seed(0, name, run) for name in EXPERIMENTS for run in range(20)}
    assert len(seeds) == 20 * len(EXPERIMENTS)
    assert run_seed(0, "fig2", 3) == run_seed(0, "fig2", 3) != run_seed(1, "fig2", 3)
    assert all(0 <= seed < 2**63 for seed in seeds)


def test_resolve_adds_the_sources_of_derived_figures():
    assert resolve(["fig4", "fig2", "fig5"]) == (["fig4", "fig2", "fig5"], ["fig2", "fig3"])


@pytest.mark.slow
def test_two_agents_learn_well_above_chance():
    games = 2000
    learned = run_once(
        "fig2", seed=run_seed(0, "fig2", 0), games=games, category_variance_every_block=False
    )
    chance = run_once(
        Experiment("random", 2, True, True, "random"),
        seed=5,
        games=games,
        policy_factory=lambda agent: RandomPolicy(),
    )
    success = np.mean([row["success"] for row in learned])
    chance_success = np.mean([row["success"] for row in chance])
    assert abs(chance_success - 0.5) < 0.05
    assert success > chance_success + 0.25
    categories = [row["categories"] for row in learned]
    assert categories[-1] > 3 * categories[1]
    assert categories[-1] >= 20
    assert all(row["categories"] == 0 and row["cv"] is None for row in chance)


def test_rows_round_trip_through_csv(tmp_path):
    rows = run_once("fig2", seed=3, games=200)
    rows[0]["cv"] = None
    for row in rows:  # the run's summary goes to instruments.json, not the CSV
        del row["instruments"]
    write_rows(rows, tmp_path / "x.csv")
    assert read_rows(tmp_path / "x.csv") == rows


def test_summary_by_hand():
    def row(run, block, games, success, categories, cv=None, ecv=None):
        return dict(experiment="fig2", run=run, seed=0, block=block, games=games, success=success,
                    categories=categories, distance=0.0, cv=cv, ecv=ecv)  # fmt: skip

    rows = [
        row(0, 0, 100, 1.0, 2, 0.1, 0.5), row(0, 1, 150, 0.0, 4, 0.6, 0.5),
        row(1, 0, 100, 0.5, 2, 0.1, 0.5), row(1, 1, 150, 0.5, 6, 0.2, 0.5),
    ]  # fmt: skip
    summary = summarise(rows, ["fig2", "fig4"])
    fig2 = summary["fig2"]
    assert fig2["runs"] == 2
    assert fig2["games"] == 150
    assert fig2["categories_mean"] == 5.0
    assert fig2["categories_std"] == pytest.approx(np.sqrt(2))
    # run 0: (100 * 1.0 + 50 * 0.0) / 150; run 1: 0.5
    assert fig2["success_mean"] == pytest.approx((2 / 3 + 0.5) / 2)
    assert summary["fig4"]["cv_below_ecv_fraction"] == 0.75
    assert summary["fig4"]["cv_below_ecv_fraction_mean_curve"] == 1.0
    assert summary["fig2"]["paper"]["categories"] == [345.46, 2.34]
    assert "345.46 +- 2.34" in format_table(summary)


@pytest.mark.slow
def test_same_seed_same_summary_with_one_and_two_jobs(tmp_path, monkeypatch):
    kwargs = dict(runs=2, games=200, seed=7, progress=False, figures=False)
    one = reproduce(["fig4", "fig6"], tmp_path / "one", jobs=1, **kwargs)
    two = reproduce(["fig4", "fig6"], tmp_path / "two", jobs=2, **kwargs)
    assert one == two
    assert (tmp_path / "one" / "blocks.csv").read_text() == (
        tmp_path / "two" / "blocks.csv"
    ).read_text()
    assert set(json.loads((tmp_path / "one" / "summary.json").read_text())["experiments"]) == {
        "fig4",
        "fig6",
    }

    # each run is run_once with its run_seed(seed, experiment, run), whatever the jobs
    # (blocks.csv holds every column but the run's instrument summary, kept in instruments.json)
    rows = read_rows(tmp_path / "two" / "blocks.csv")
    expected = run_once("fig6", seed=run_seed(7, "fig6", 1), games=200, run=1)
    summary = json.loads(expected[-1]["instruments"])
    assert [
        {name: value for name, value in row.items() if name != "instruments"}
        for row in rows
        if row["experiment"] == "fig6" and row["run"] == 1
    ] == [{name: value for name, value in row.items() if name != "instruments"} for row in expected]
    per_run = json.loads((tmp_path / "two" / "instruments.json").read_text())
    (run_1,) = [entry for entry in per_run["fig6"] if entry["run"] == 1]
    assert {name: value for name, value in run_1.items() if name not in ("run", "seed")} == summary

    # a restart reuses every finished run and plays nothing
    def fail(parameters, seed):
        raise AssertionError("a finished run was played again")

    monkeypatch.setattr(runner, "play_run", fail)
    assert reproduce(["fig4", "fig6"], tmp_path / "one", jobs=1, **kwargs) == one
    # another setting is another run: its key differs (the failure is recorded, nothing written)
    with pytest.raises(RuntimeError, match="played again"):
        reproduce(["fig6"], tmp_path / "one", jobs=1, **{**kwargs, "games": 300})
    assert len(RunStore(tmp_path / "one").failures()) == 2
    assert set(json.loads((tmp_path / "one" / "summary.json").read_text())["experiments"]) == {
        "fig4",
        "fig6",
    }

    # an interrupted reproduction resumes: only the missing run is played
    played = []

    def count(parameters, seed):
        played.append((parameters["experiment"]["name"], parameters["run"]))
        return play_run(parameters, seed)

    monkeypatch.setattr(runner, "play_run", count)
    store = RunStore(tmp_path / "two")
    (victim,) = [r for r in store.records() if r["point"] == {"experiment": "fig2", "run": 1}]
    store.path(victim["key"]).unlink()
    assert reproduce(["fig4", "fig6"], tmp_path / "two", jobs=2, **kwargs) == one
    assert played == [("fig2", 1)]
    assert (tmp_path / "two" / "blocks.csv").read_text() == (
        tmp_path / "one" / "blocks.csv"
    ).read_text()

    # one process writes into an output directory at a time
    with store.lock(), pytest.raises(SweepLocked):
        reproduce(["fig6"], tmp_path / "two", jobs=1, **kwargs)


def test_console_script_writes_outputs_and_prints_the_table(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(
        ["reproduce", "--experiments", "fig2,fig4", "--runs", "1", "--games", "200", "--out", str(out),
         "--jobs", "1", "--no-progress", "--set", "num_samples=20"]
    )  # fmt: skip
    assert status == 0
    printed = capsys.readouterr().out
    assert "345.46 +- 2.34" in printed
    assert "CV < ECV" in printed
    for name in ("blocks.csv", "summary.json", "fig2.png", "fig4.png"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["parameters"]["num_samples"] == 20
    assert summary["experiments"]["fig2"]["categories_std"] is None  # one run
    assert main(["reproduce", "--set", "colour=red"]) == 2


def test_console_script_reports_failed_runs(tmp_path, capsys, monkeypatch):
    def fail(parameters, seed):
        raise ValueError("no such luck")

    monkeypatch.setattr(runner, "play_run", fail)
    out = tmp_path / "out"
    status = main(
        ["reproduce", "--experiments", "fig6", "--runs", "1", "--games", "100", "--out", str(out),
         "--no-progress", "--no-figures"]
    )  # fmt: skip
    assert status == 1
    assert "1 of 1 runs failed" in capsys.readouterr().err
    assert len(RunStore(out).failures()) == 1
    assert not (out / "blocks.csv").exists()


@pytest.mark.parametrize(
    "switch", [{"failure_rule": "always_shift"}, {"imitator_random_add": False}]
)
def test_initiator_only_switches_are_refused_for_the_imitator_learner(switch):
    with pytest.raises(ValueError, match="initiator learner"):
        replace(EXPERIMENTS["fig2"], **switch)
    replace(EXPERIMENTS["fig6"], **switch)  # where they apply
