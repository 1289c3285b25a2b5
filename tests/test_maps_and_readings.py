"""Repertoire maps and the figure-6 readings table, on small runs."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.cli import main
from baselines.reproduction.experiments import run_once
from baselines.reproduction.maps import animate, draw, record
from baselines.reproduction.readings import READINGS, SWITCHES, growth, tabulate


def test_record_keeps_the_categories_the_run_has() -> None:
    snapshots = record("fig2", 3, 300, [100, 300])
    assert sorted(snapshots) == [100, 300]
    rows = run_once("fig2", seed=3, games=300, instruments=False)
    assert [len(s) for s in snapshots[300]] != []
    assert np.mean([len(s) for s in snapshots[300]]) == rows[-1]["categories"]
    assert all(s.shape[1] == 6 for s in snapshots[300])


def test_record_refuses_games_that_are_not_block_ends() -> None:
    with pytest.raises(ValueError, match="block ends"):
        record("fig2", 0, 300, [150])


def test_draw_and_animate_write_images(tmp_path) -> None:
    snapshots = record("fig6", 1, 200, [100, 200])
    png = draw(snapshots[200], tmp_path / "map.png", "test")
    gif = animate(snapshots, tmp_path / "map.gif", "test")
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert gif.read_bytes()[:3] == b"GIF"


def test_every_switch_has_its_default_among_its_readings_with_a_text() -> None:
    assert set(READINGS) == set(SWITCHES)
    for choice in READINGS.values():
        assert choice["default"] in choice["values"]
        assert all(isinstance(text, str) and len(text) > 20 for text in choice["values"].values())


def test_tabulate_groups_a_sweep_by_reading(tmp_path) -> None:
    out = tmp_path / "sweep"
    status = main(
        ["sweep", "--set", "experiment=fig6", "--set", "num_games=200", "--seeds", "2", "--grid",
         "success_rule=none,shift_observation", "--out", str(out), "--jobs", "1", "--no-progress"]
    )  # fmt: skip
    assert status == 0
    entries = tabulate([out])
    assert [e["label"] for e in entries] == ["default", "success_rule=shift_observation"]
    assert all(e["runs"] == {"200": 2} for e in entries)
    assert entries[0]["at_10000"] is None  # too short for the paper's comparison
    assert len(entries[0]["curve"]["games"]) == 2
    assert main(["fig6-readings", str(out), "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "fig6_readings.png").exists()


def _rows(categories_at: dict[int, float]) -> list[dict[str, float]]:
    return [{"games": games, "categories": value} for games, value in sorted(categories_at.items())]


def test_growth_is_the_rate_over_the_last_span_with_its_t_against_none() -> None:
    runs = [
        _rows({10: 1.0, 20: 3.0, 30: 5.0, 40: 7.0}),  # 4 categories in the last 20 games
        _rows({10: 1.0, 20: 2.0, 30: 2.0, 40: 8.0}),  # 6
        _rows({10: 0.0, 20: 0.0, 30: 4.0, 40: 5.0}),  # 5
    ]
    rate = growth(runs, span=20)
    # per 1000 games: 4, 6, 5 categories per 20 games -> 200, 300, 250
    assert (rate["from"], rate["to"], rate["runs"]) == (20, 40, 3)
    assert rate["mean"] == pytest.approx(250.0)
    assert rate["sd"] == pytest.approx(50.0)
    assert rate["t"] == pytest.approx(250.0 / (50.0 / np.sqrt(3)))
    assert rate["p"] == pytest.approx(1 - rate["t"] / np.sqrt(2 + rate["t"] ** 2))  # df 2


def test_growth_of_a_settled_repertoire_is_zero_and_short_runs_give_none() -> None:
    settled = [_rows({10: 4.0, 20: 4.0, 30: 4.0}), _rows({10: 7.0, 20: 7.0, 30: 7.0})]
    rate = growth(settled, span=10)
    assert rate["mean"] == 0.0
    assert rate["t"] is None  # no spread: no t
    assert growth(settled, span=20) is None  # 30 games are shorter than twice the span
    assert growth([], span=10) is None


def test_growth_refuses_runs_of_different_lengths_and_a_bad_span() -> None:
    with pytest.raises(ValueError, match="different lengths"):
        growth([_rows({10: 1.0, 20: 2.0}), _rows({10: 1.0})], span=10)
    with pytest.raises(ValueError, match="span"):
        growth([_rows({10: 1.0, 20: 2.0})], span=0)
    with pytest.raises(ValueError, match="no block ending"):
        growth([_rows({10: 1.0, 30: 2.0, 40: 3.0})], span=20)
