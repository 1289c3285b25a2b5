"""Repertoire maps and the figure-6 readings table, on small runs."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.cli import main
from baselines.reproduction.experiments import run_once
from baselines.reproduction.maps import animate, draw, record
from baselines.reproduction.readings import READINGS, SWITCHES, tabulate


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
        ["sweep", "--set", "experiment=fig6", "--set", "games=200", "--seeds", "2", "--grid",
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
