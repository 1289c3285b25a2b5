"""Differences between grid points and the CV at matched repertoire size, on hand-made reports."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.reproduction.compare import at_size, differences, main, markdown, t_difference
from baselines.sweep.report import GridPoint, Report


def _point(values: tuple, success: list[float], categories=None, cv=None, ecv=None) -> GridPoint:
    runs = [{"success_overall": s} for s in success]
    curves = {}
    if categories is not None:
        curves = {"categories": np.array(categories, float), "cv": np.array(cv, float),
                  "ecv": np.array(ecv, float)}  # fmt: skip
    return GridPoint(values, runs, curves, np.array([100, 200, 300]))


def test_t_difference_is_the_difference_over_its_standard_error() -> None:
    a, b = [1.0, 2.0, 3.0], [0.0, 0.0, 3.0]
    se = math.sqrt(np.var(a, ddof=1) / 3 + np.var(b, ddof=1) / 3)
    test = t_difference(a, b)
    assert test is not None
    assert test.t == pytest.approx((2.0 - 1.0) / se)
    assert t_difference([1.0], b) is None  # one run: no spread to measure
    assert t_difference([1.0, 1.0], [2.0, 2.0]) is None  # no spread at all
    nan_left_out = t_difference([1.0, 2.0, math.nan], [0.0, 1.0])
    assert nan_left_out is not None
    assert nan_left_out.t == pytest.approx(math.sqrt(2.0))
    assert nan_left_out.df == pytest.approx(2.0)  # two samples of 2, equal spread: 1 + 1


def test_differences_compare_each_value_with_the_previous_one_where_the_rest_is_fixed() -> None:
    report = Report(
        ["num_agents", "selection"],
        [
            _point((2, "random"), [0.9, 0.8]),
            _point((2, "most_successful"), [0.1, 0.1]),
            _point((5, "random"), [0.6, 0.5]),
        ],
        ["success"],
        ["0"],
    )
    entries = differences(report, "num_agents", "success_overall", {"selection": "random"})
    assert [e["value"] for e in entries] == [2, 5]
    assert entries[0]["t"] is None
    assert entries[1]["mean"] == pytest.approx(0.55)
    test = t_difference([0.6, 0.5], [0.9, 0.8])
    assert test is not None
    assert (entries[1]["t"], entries[1]["p"]) == pytest.approx((test.t, test.p))
    with pytest.raises(ValueError, match="several grid points"):
        differences(report, "num_agents", "success_overall")
    with pytest.raises(ValueError, match="not a parameter"):
        differences(report, "noise", "success_overall")
    with pytest.raises(ValueError, match="no grid point"):
        differences(report, "num_agents", "success_overall", {"selection": "none"})


def test_at_size_reads_the_first_block_that_reaches_the_size_in_every_run() -> None:
    small = _point(
        (2,), [0.9, 0.9],
        categories=[[10, 20, 40], [30, 40, 50]],
        cv=[[0.5, 0.2, 0.1], [0.3, 0.2, 0.1]],
        ecv=[[1.0, 1.0, 0.5], [1.0, 0.8, 0.5]],
    )  # fmt: skip
    large = _point(
        (5,), [0.5, 0.5],
        categories=[[5, 10, 20], [5, 30, 30]],
        cv=[[0.9, 0.8, 0.6], [0.9, 0.6, 0.6]],
        ecv=[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]],
    )  # fmt: skip
    report = Report(["num_agents"], [small, large], ["success", "categories", "cv", "ecv"], ["0"])
    first, second = at_size(report, "num_agents", 20)
    # num_agents 2: run 0 reaches 20 at block 1 (cv 0.2, ecv 1.0), run 1 at block 0 (0.3, 1.0)
    assert first["reached"] == 2
    assert first["games"]["mean"] == pytest.approx(150.0)
    assert first["ratio"]["mean"] == pytest.approx(0.25)
    assert first["t"] is None
    # num_agents 5: run 0 at block 2 (0.6), run 1 at block 1 (0.6)
    assert second["ratio"]["mean"] == pytest.approx(0.6)
    test = t_difference([0.6, 0.6], [0.2, 0.3])
    assert test is not None
    assert second["t"] == pytest.approx(test.t)
    (_, unreached) = at_size(report, "num_agents", 35)
    assert unreached["reached"] == 0
    assert unreached["ratio"]["mean"] is None
    assert "0 of 2" in markdown("num_agents", {}, {35: at_size(report, "num_agents", 35)})
    with pytest.raises(ValueError, match="size"):
        at_size(report, "num_agents", 0)


def test_at_size_needs_the_cv() -> None:
    report = Report(["num_agents"], [_point((2,), [0.9, 0.8])], ["success"], ["0"])
    with pytest.raises(ValueError, match="CV"):
        at_size(report, "num_agents", 10)


def test_the_command_prints_both_tables_of_a_sweep(tmp_path, capsys) -> None:
    from baselines.cli import main as cli

    out = tmp_path / "sweep"
    argv = ["sweep", "--set", "experiment=fig2", "--set", "num_games=300", "--seeds", "2",
            "--grid", "num_agents=2,3", "--out", str(out), "--jobs", "1", "--no-progress"]  # fmt: skip
    assert cli(argv) == 0
    capsys.readouterr()
    assert main([str(out), "--by", "num_agents", "--metric", "success_overall", "--size", "2"]) == 0
    text = capsys.readouterr().out
    assert "success_overall:" in text
    assert "| 3 | 2 |" in text
    assert "at a mean repertoire size of 2 categories:" in text
    with pytest.raises(SystemExit):
        main([str(out), "--by", "num_agents", "--where", "oops"])
