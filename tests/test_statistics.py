"""Tests of the comparison with the paper's numbers (baselines.reproduction.summary)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.reproduction.summary import compare_to_paper, summarise


def test_compare_to_paper_by_hand() -> None:
    values = [10.0, 12.0, 14.0, 16.0]  # mean 13, sd sqrt(20/3), SEM sqrt(20/3) / 2
    out = compare_to_paper(values, 9.0, 0.9, 100)
    sd = math.sqrt(20 / 3)
    assert out["ours_mean"] == 13.0
    assert out["ours_sd"] == pytest.approx(sd)
    assert out["ours_sem"] == pytest.approx(sd / 2)
    assert out["difference"] == 4.0
    assert out["z_if_pm_is_sd"] == pytest.approx(4.0 / math.hypot(sd / 2, 0.09))
    assert out["z_if_pm_is_sem"] == pytest.approx(4.0 / math.hypot(sd / 2, 0.9))
    assert out["p_if_pm_is_sem"] == pytest.approx(math.erfc(out["z_if_pm_is_sem"] / math.sqrt(2)))
    assert out["consistent_if_pm_is_sd"] is False


def test_compare_to_paper_without_a_paper_spread_treats_it_as_exact() -> None:
    out = compare_to_paper([0.80, 0.81, 0.79], 0.80, None, 10)
    assert out["z_if_exact"] == pytest.approx(0.0, abs=1e-12)
    assert out["consistent_if_exact"] is True
    assert "z_if_pm_is_sd" not in out


def test_compare_to_paper_with_one_run_has_no_z() -> None:
    out = compare_to_paper([1.0], 2.0, 0.1, 10)
    assert out["ours_sd"] is None
    assert out["z_if_pm_is_sd"] is None
    assert out["consistent_if_pm_is_sem"] is None


@pytest.mark.parametrize(
    ("values", "runs"), [([], 10), ([np.nan], 10), ([1.0, 2.0], 0), ([1.0], True)]
)
def test_compare_to_paper_refuses_bad_input(values: list[float], runs: int) -> None:
    with pytest.raises(ValueError, match=r"values|paper_runs"):
        compare_to_paper(values, 1.0, 0.1, runs)


def test_summary_holds_the_comparison_and_the_categories_over_time() -> None:
    rows = [
        {"experiment": "fig6", "run": run, "block": block, "games": 5000 * (block + 1),
         "success": 0.8, "categories": float(run + block), "cv": None, "ecv": None}
        for run in range(3) for block in range(2)
    ]  # fmt: skip
    fig6 = summarise(rows, ["fig6"])["fig6"]
    assert fig6["comparison"]["categories"]["ours_mean"] == 2.0
    assert fig6["comparison"]["categories"]["paper"] == 9.04
    assert fig6["categories_by_games"]["5000"]["mean"] == 1.0
    assert fig6["categories_by_games"]["10000"]["mean"] == 2.0
