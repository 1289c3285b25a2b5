"""The precision table: every headline number from a sweep of the experiments, against the paper."""

from __future__ import annotations

import json

import pytest

from baselines.reproduction.precision import main, tabulate


def _sweep(out, *flags: str) -> None:
    from baselines.cli import main as cli

    argv = ["sweep", "--set", "num_games=300", "--seeds", "3", "--set",
            "category_variance_every_block=false", "--out", str(out), "--jobs", "1",
            "--no-progress", *flags]  # fmt: skip
    assert cli(argv) == 0


def test_the_table_compares_each_count_the_text_supports(tmp_path, capsys) -> None:
    out = tmp_path / "sweep"
    _sweep(out, "--grid", "experiment=fig3,fig6")
    table = tabulate(out)
    assert list(table) == ["fig3", "fig6"]
    fig6 = table["fig6"]["measures"]
    assert fig6["categories"]["runs"] == 3
    # figure 6's 9.04 under both counts, each with its textual grounds
    for count in ("categories", "categories_overall"):
        comparison = fig6[count]["comparison"]
        assert comparison["paper_interval"] == [9.035, 9.045]
        assert comparison["ours_mean"] == pytest.approx(fig6[count]["mean"])
        assert comparison["text"]
    low, high = fig6["categories"]["sd_interval"]
    assert low < fig6["categories"]["sd"] < high
    fig3 = table["fig3"]["measures"]
    assert "comparison" not in fig3["categories"]  # the paper gives no count for figure 3
    assert fig3["categories_overall"]["mean"] < fig3["categories"]["mean"]  # it grows
    assert fig3["success"]["comparison"]["paper_interval"] == [0.795, 0.805]  # "0.80"
    assert "t_if_exact" in fig3["success"]["comparison"]
    assert main([str(out), "--out", str(tmp_path / "p")]) == 0
    text = capsys.readouterr().out
    assert "| fig6 | categories averaged over the run | 9.04 +- 0.89 ([9.035, 9.045])" in text
    saved = json.loads((tmp_path / "p" / "precision.json").read_text())
    assert saved["fig6"]["measures"]["success"]["comparison"]["paper"] == 0.82


def test_the_table_takes_the_experiments_defaults_only(tmp_path) -> None:
    out = tmp_path / "sweep"
    _sweep(out, "--set", "experiment=fig6", "--grid", "shift_rate=0.1,0.2")
    with pytest.raises(ValueError, match="experiment only"):
        tabulate(out)
    with pytest.raises(SystemExit):
        main([str(out), "--out", str(tmp_path / "p")])
