"""Regression tests of the hardening audit: no invalid run record is trusted, none is deleted."""

from __future__ import annotations

import json
import math
import warnings

import pytest

from baselines.reproduction.runs import ROW_SCHEMA
from baselines.sweep import backends, report, spec, store
from baselines.sweep.store import InvalidRecordWarning, RunStore


def block_row(seed: int, block: int = 0, **changes) -> dict:
    row = {
        "experiment": "fig2", "run": 0, "seed": seed, "block": block, "games": 100 * (block + 1),
        "success": 0.5, "categories": 3.0, "distance": 0.1, "cv": None, "ecv": None,
    }  # fmt: skip
    row.update(changes)
    return row


def fake_run(parameters, seed):
    """A fast run function with the reproduction's rows (two blocks)."""
    return [block_row(seed, 0, success=parameters["x"]), block_row(seed, 1)]


RUNS = [spec.Run({"x": x}, 7, f"run{i}", 100 + i, (("x", x),)) for i, x in enumerate((0.25, 0.75))]


def play(directory, **kwargs) -> backends.SweepSummary:
    return backends.play_runs(
        RUNS, directory, fake_run, "serial", progress=False, rows=ROW_SCHEMA, **kwargs
    )


def stored(directory) -> dict:
    return {r["key"]: r["rows"] for r in RunStore(directory, ROW_SCHEMA).records()}


@pytest.fixture
def played(tmp_path):
    assert play(tmp_path).complete
    return tmp_path


def tamper(directory, key, change) -> None:
    path = directory / "runs" / f"{key}.json"
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


BAD_RECORDS = {
    "no rows": lambda d: d.update(rows=[]),
    "junk row": lambda d: d["rows"].append({"junk": 1}),
    "row without a column": lambda d: [row.pop("distance") for row in d["rows"]],
    "success out of range": lambda d: d["rows"][0].update(success=123.0),
    "categories not a number": lambda d: d["rows"][0].update(categories="lots"),
    "negative distance": lambda d: d["rows"][1].update(distance=-1.0),
    "bool as an integer": lambda d: d["rows"][0].update(block=True),
    "null success": lambda d: d["rows"][0].update(success=None),
    "nested value": lambda d: d["rows"][0].update(cv=[1.0]),
    "rows not a list": lambda d: d.update(rows={"0": {}}),
    "seed negative": lambda d: d.update(seed=-1),
    "seed a bool": lambda d: d.update(run_seed=True),
    "parameters not an object": lambda d: d.update(parameters=[1]),
    "key not the file's": lambda d: d.update(key="other"),
    "missing rows": lambda d: d.pop("rows"),
}


@pytest.mark.parametrize("name", list(BAD_RECORDS))
def test_an_invalid_record_does_not_count_is_moved_aside_and_replayed(played, name):
    reference = stored(played)
    tamper(played, "run0", BAD_RECORDS[name])
    with pytest.warns(InvalidRecordWarning, match="run0"):
        assert set(stored(played)) == {"run1"}  # not counted
    assert RunStore(played, ROW_SCHEMA).finished() == {"run1"}
    with pytest.warns(InvalidRecordWarning, match="moved to"):
        again = play(played)
    assert again.cleaned == (0, 1)
    assert again.finished == 1  # replayed
    assert stored(played) == reference
    assert [p.name for p in (played / "invalid").iterdir()] == ["run0.json"]  # kept, not deleted


def test_invalid_rows_do_not_reach_the_report(played):
    tamper(played, "run0", BAD_RECORDS["success out of range"])
    tamper(played, "run1", BAD_RECORDS["categories not a number"])
    with pytest.warns(InvalidRecordWarning), pytest.raises(ValueError, match="no finished runs"):
        report.build_report(played, ROW_SCHEMA)


def test_junk_rows_without_a_schema_are_still_refused(played):
    """Without a row schema, rows must still share their names and hold finite JSON scalars."""
    tamper(played, "run0", BAD_RECORDS["junk row"])
    tamper(played, "run1", lambda d: d.update(rows=[]))
    with pytest.warns(InvalidRecordWarning):
        assert RunStore(played).records() == []


def test_a_directory_named_like_a_record_is_moved_aside(played):
    (played / "runs" / "run0.json").unlink()
    (played / "runs" / "run0.json").mkdir()
    (played / "runs" / "run0.json" / "inside").write_text("x")
    with pytest.warns(InvalidRecordWarning, match="not a regular file"):
        again = play(played)  # used to crash RunStore.clean with IsADirectoryError
    assert again.finished == 1
    assert (played / "invalid" / "run0.json" / "inside").read_text() == "x"


def test_a_second_invalid_copy_does_not_overwrite_the_first(played):
    for attempt in range(2):
        tamper(played, "run0", lambda d, attempt=attempt: d.update(rows=[], note=attempt))
        with pytest.warns(InvalidRecordWarning):
            play(played)
    kept = sorted(p.name for p in (played / "invalid").iterdir())
    assert kept == ["run0.1.json", "run0.json"]


def test_a_run_function_returning_invalid_rows_fails_its_run(tmp_path):
    def bad(parameters, seed):
        return [block_row(seed, success=math.nan)]  # stored as null: not a success ratio

    summary = backends.play_runs(RUNS, tmp_path, bad, "serial", progress=False, rows=ROW_SCHEMA)
    assert summary.finished == 0
    assert len(summary.failed) == 2
    assert all("invalid record" in error for error in summary.failed.values())
    assert not list((tmp_path / "runs").iterdir())


def test_write_refuses_records_with_empty_rows(tmp_path):
    with pytest.raises(ValueError, match="non-empty"):
        RunStore(tmp_path).write(
            {"key": "k", "seed": 0, "run_seed": 0, "parameters": {}, "rows": []}
        )


def test_valid_records_give_no_warning(played):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(stored(played)) == 2
        assert play(played).skipped == 2


def test_record_problem_names_the_field():
    record = {"key": "k", "seed": 0, "run_seed": 0, "parameters": {}, "rows": [block_row(0)]}
    assert store.record_problem(record, "k", ROW_SCHEMA) is None
    record["rows"][0]["success"] = 2.0
    assert "rows[0].success must be <= 1.0" in store.record_problem(record, "k", ROW_SCHEMA)
