"""Regression tests of the hardening audit: untrusted sweep directories, specs, options and
checkpoints are refused or made harmless, and nothing is written outside the chosen directory."""

from __future__ import annotations

import functools
import json
import multiprocessing
import os
import signal
import threading
import time
import warnings
from pathlib import Path

import pytest

from baselines import cli
from baselines.reproduction.runs import ROW_SCHEMA, default_schema
from baselines.sweep import backends, spec, store
from baselines.sweep.store import InvalidRecordWarning, RunStore


def block_row(block: int, **changes) -> dict:
    row = {
        "experiment": "fig2", "run": 0, "seed": 0, "block": block, "games": 100 * (block + 1),
        "success": 0.5, "categories": 3.0, "distance": 0.1, "cv": None, "ecv": None,
    }  # fmt: skip
    row.update(changes)
    return row


def write_records(directory: Path, parameter_sets, rows=None, **fields) -> list[str]:
    """Store one record per parameter set, keyed as the CLI's sweeps are; return the keys."""
    key_of = functools.partial(spec.record_key, defaults=default_schema().defaults())
    runs = RunStore(directory)
    runs.create()
    keys = []
    for parameters in parameter_sets:
        record = {
            "seed": 0, "run_seed": 1, "parameters": parameters, "resolved": None,
            "rows": rows or [block_row(0), block_row(1)], **fields,
        }  # fmt: skip
        record["key"] = key_of(record)
        runs.write(record)
        keys.append(record["key"])
    return keys


def run_cli(argv, capsys) -> tuple[int, list[str]]:
    status = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return status, err.splitlines()


def refused(argv, capsys, *fragments: str) -> str:
    status, lines = run_cli(argv, capsys)
    assert status == 2, lines
    assert len(lines) == 1, lines
    for fragment in fragments:
        assert fragment in lines[0]
    return lines[0]


def snapshot(directory: Path) -> dict[str, bytes | str]:
    """Every path under ``directory`` (links not followed) and its content or link target."""
    result: dict[str, bytes | str] = {}
    for root, dirs, files in os.walk(directory):
        for name in dirs + files:
            path = Path(root) / name
            relative = str(path.relative_to(directory))
            if path.is_symlink():
                result[relative] = "-> " + os.readlink(path)
            elif path.is_file():
                result[relative] = path.read_bytes()
            else:
                result[relative] = "dir"
    return result


# -- sweep-report writes only inside its directory ---------------------------------------------


@pytest.fixture
def sweep(tmp_path) -> Path:
    directory = tmp_path / "sweep"
    write_records(directory, [{"experiment": "fig2", "noise": v} for v in (0.0, 0.1)])
    return directory


def test_records_stored_under_earlier_names_stay_valid_and_report_under_todays(sweep, capsys):
    # the fixture's records name "noise", as sweeps stored before it became the two levels
    status = cli.main(["sweep-report", str(sweep), "--x", "execution_noise"])
    printed = capsys.readouterr()
    assert status == 0, printed.err
    assert "| execution_noise | runs |" in printed.out
    assert "invalid" not in printed.err


def test_report_replaces_a_planted_symlink_and_leaves_its_target(sweep, capsys):
    victim = sweep.parent / "victim.txt"
    victim.write_text("precious")
    (sweep / "report").mkdir()
    for name in ("summary.md", "summary.csv", "curves_success.png"):
        (sweep / "report" / name).symlink_to(victim)
    status, _ = run_cli(["sweep-report", sweep], capsys)
    assert status == 0
    assert victim.read_text() == "precious"
    for name in ("summary.md", "summary.csv", "curves_success.png"):
        path = sweep / "report" / name
        assert path.is_file()
        assert not path.is_symlink()


def test_report_refuses_a_report_directory_that_is_a_symlink(sweep, capsys):
    elsewhere = sweep.parent / "elsewhere"
    elsewhere.mkdir()
    (sweep / "report").symlink_to(elsewhere)
    refused(["sweep-report", sweep], capsys, "symbolic link")
    assert list(elsewhere.iterdir()) == []


def test_names_from_records_never_lead_out_of_the_report_directory(tmp_path, capsys):
    directory = tmp_path / "a" / "b" / "sweep"
    name = "/../../../ESCAPED"
    measure = "../../../MEASURE"
    rows = [block_row(0, **{measure: 1.0}), block_row(1, **{measure: 2.0})]
    write_records(directory, [{"experiment": "fig2", name: v} for v in (1, 2)], rows=rows)
    before = snapshot(tmp_path)
    status, _ = run_cli(["sweep-report", directory, "--metric", measure], capsys)
    assert status == 0
    after = snapshot(tmp_path)
    assert {path: after[path] for path in before} == before
    new = [path for path in after if path not in before]
    report = "a/b/sweep/report"
    assert report in new
    outputs = [path[len(report) + 1 :] for path in new if path != report]
    assert all(path.startswith(report + "/") for path in new if path != report), new
    assert outputs
    assert all("/" not in name for name in outputs), outputs
    assert sum(name.endswith(".png") for name in outputs) == 2


def test_markdown_cells_cannot_break_the_table(tmp_path, capsys):
    directory = tmp_path / "sweep"
    values = ["a|b", "line\nbreak | x", "back\\slash`*", "<b>bold</b>\x00"]
    write_records(directory, [{"experiment": "fig2", "label": v} for v in values])
    status, _ = run_cli(["sweep-report", directory], capsys)
    assert status == 0
    lines = (directory / "report" / "summary.md").read_text().splitlines()
    assert len(lines) == 2 + len(values)  # header, rule, one line per value
    for line in lines:
        unescaped = line.replace("\\\\", "").replace("\\|", "")
        assert unescaped.count("|") == lines[0].count("|"), line
    assert "<b>" not in "".join(lines)


def test_safe_name_keeps_plain_names_and_makes_others_distinct_and_harmless():
    assert store.safe_name("success_final_vs_noise") == "success_final_vs_noise"
    names = ["../x", "..x", "/x", "x\x00", "x" * 300, ".hidden", "", "ü", "_x", "a/b", "a_b"]
    made = [store.safe_name(name) for name in names]
    assert len(set(made)) == len(made)  # "a/b" and "a_b" included
    for name in made:
        assert name
        assert not name.startswith(".")
        assert len(name) <= store.SAFE_NAME_LENGTH
        assert all(c.isascii() and (c.isalnum() or c in "_.-") for c in name)


# -- one bad record never blocks a sweep -------------------------------------------------------


def fake_run(parameters, seed):
    return [block_row(0, success=parameters["x"]), block_row(1)]


SCHEMA = spec.Schema({"x": spec.Parameter("x", float, 0.0)})


def play_grid(directory: Path) -> backends.SweepSummary:
    grid = spec.build_spec({"sweep": {"seeds": 1}, "grid": {"x": [0.0, 0.25]}}, SCHEMA)
    return backends.run_sweep(grid, directory, fake_run, "serial", progress=False, rows=ROW_SCHEMA)


def stored_x(directory: Path) -> list[float]:
    records = RunStore(directory, ROW_SCHEMA).records()
    return sorted(record["parameters"]["x"] for record in records)


def test_a_deeply_nested_record_is_moved_aside_and_replayed(tmp_path, capsys):
    assert play_grid(tmp_path).finished == 2
    victim = sorted((tmp_path / "runs").iterdir())[0]
    victim.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.warns(InvalidRecordWarning, match="nested too deeply"):
        again = play_grid(tmp_path)
    assert (again.cleaned, again.finished) == ((0, 1), 1)
    assert (tmp_path / "invalid" / victim.name).exists()
    assert stored_x(tmp_path) == [0.0, 0.25]


def test_a_deeply_nested_record_does_not_stop_a_report(sweep, capsys):
    (sweep / "runs" / "deadbeef.json").write_text("[" * 100_000 + "]" * 100_000)
    status, lines = run_cli(["sweep-report", sweep], capsys)
    assert status == 0
    assert any("invalid run record" in line for line in lines)


def test_a_hand_edited_parameter_is_invalid_and_its_run_replayed(tmp_path):
    assert play_grid(tmp_path).finished == 2
    for path in (tmp_path / "runs").iterdir():
        data = json.loads(path.read_text())
        if data["parameters"]["x"] == 0.0:
            data["parameters"]["x"] = 0.77  # the key is left as it was
            path.write_text(json.dumps(data))
    with pytest.warns(InvalidRecordWarning, match="edited by hand"):
        again = play_grid(tmp_path)
    assert (again.cleaned, again.finished) == ((0, 1), 1)
    assert stored_x(tmp_path) == [0.0, 0.25]  # the real run, not a new grid point 0.77


def test_resolved_that_is_not_an_object_is_invalid(sweep, capsys):
    path = next((sweep / "runs").iterdir())
    data = json.loads(path.read_text())
    data["resolved"] = "oops"
    path.write_text(json.dumps(data))
    assert "resolved must be an object" in store.record_problem(data, path.stem, ROW_SCHEMA)
    status, lines = run_cli(["sweep-report", sweep], capsys)
    assert status == 0  # the other record still makes a report
    assert any("resolved must be an object" in line for line in lines)


def fig6_rows() -> list[dict]:
    return [block_row(b, experiment="fig6", categories=2.0 + b) for b in range(3)]


def test_fig6_readings_reads_records_without_resolved(tmp_path, capsys):
    directory = tmp_path / "sweep"
    write_records(directory, [{"experiment": "fig6"}], rows=fig6_rows())
    del_resolved = next((directory / "runs").iterdir())
    data = json.loads(del_resolved.read_text())
    del data["resolved"]
    del_resolved.write_text(json.dumps(data))
    status, _ = run_cli(["fig6-readings", directory, "--out", tmp_path / "out"], capsys)
    assert status == 0
    assert (tmp_path / "out" / "fig6_readings.md").read_text().count("| default |") == 1


def test_fig6_readings_validates_rows_and_keys(tmp_path, capsys):
    directory = tmp_path / "sweep"
    (key,) = write_records(directory, [{"experiment": "fig6"}], rows=fig6_rows())
    path = directory / "runs" / f"{key}.json"
    data = json.loads(path.read_text())
    data["parameters"]["noise"] = 0.77
    path.write_text(json.dumps(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        refused(["fig6-readings", directory, "--out", tmp_path / "out"], capsys, "no runs of fig6")
    assert not (tmp_path / "out").exists()  # refused before creating anything


# -- specs and options are capped before anything is expanded ---------------------------------


@pytest.mark.parametrize(
    ("seeds", "field"),
    [("1000000000000", "sweep.seeds"), ("{start = 0, count = 10000000000}", "sweep.seeds.count")],
)
def test_huge_seed_counts_are_refused_in_one_line(tmp_path, capsys, seeds, field):
    path = tmp_path / "spec.toml"
    path.write_text(f'[sweep]\nseeds = {seeds}\n[fixed]\nexperiment = "fig2"\n')
    refused(["sweep", path, "--out", tmp_path / "out", "--dry-run"], capsys, field, "MAX_SEEDS")


def test_a_huge_seed_range_from_flags_is_refused(tmp_path, capsys):
    argv = ["sweep", "--seeds", "0-999999999999", "--set", "experiment=fig2", "--dry-run"]
    refused([*argv, "--out", tmp_path / "out"], capsys, "MAX_SEEDS")


def test_a_grid_larger_than_max_runs_is_refused_before_it_is_expanded(tmp_path, capsys):
    values = ",".join(str(v) for v in range(1000))
    argv = ["sweep", "--seeds", "10", "--set", "experiment=fig2", "--grid", f"num_games={values}"]
    argv += ["--grid", f"num_agents={','.join(str(v) for v in range(2, 202))}"]
    refused([*argv, "--dry-run", "--out", tmp_path / "out"], capsys, "MAX_RUNS")


def test_each_grid_value_is_checked_once_not_each_grid_point():
    calls = []

    def check(parameters):
        calls.append(dict(parameters))
        if parameters["b"] == 39:
            raise ValueError("b 39 refused")

    parameters = {name: spec.Parameter(name, int, 0) for name in "abc"}
    schema = spec.Schema(parameters, check=check)
    grid = {"sweep": {"seeds": 1}, "grid": {n: list(range(40)) for n in "abc"}}
    with pytest.raises(spec.SpecError, match="b=39"):
        spec.build_spec(grid, schema)
    calls.clear()
    grid["grid"]["b"] = list(range(39))
    assert len(spec.build_spec(grid, schema).points()) == 40 * 39 * 40
    assert len(calls) == 1 + 39 + 38 + 39
    for name in "abc":
        assert {call[name] for call in calls} == set(grid["grid"][name])


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["reproduce", "--runs", "0"], "--runs"),
        (["reproduce", "--games", "-5"], "--games"),
        (["reproduce", "--games", str(10**20)], "1000000"),
        (["reproduce", "--runs", str(10**9)], "10000"),
        (["reproduce", "--jobs", "0"], "--jobs"),
        (["reproduce", "--seed", "-1"], "--seed"),
        (["reproduce", "--experiments", ""], "no experiment"),
        (["reproduce", "--experiments", " , "], "no experiment"),
        (["reproduce", "--address", "1.2.3.4:5"], "--address"),
        (["repertoire-map", "--seed", "-1", "--at", "100"], "--seed"),
        (["repertoire-map", "--games", str(10**9), "--at", "100"], "--games"),
        (["repertoire-map", "--games", "200", "--at", "150"], "--at"),
    ],
)
def test_a_refused_command_creates_nothing(tmp_path, capsys, argv, fragment):
    out = tmp_path / "out"
    refused([*argv, "--out", out], capsys, fragment)
    assert not out.exists()


def test_a_report_with_no_runs_creates_no_out(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    refused(["sweep-report", tmp_path / "empty", "--out", tmp_path / "out"], capsys, "no finished")
    assert not (tmp_path / "out").exists()


def test_a_spec_that_is_not_utf8_is_named(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes('[sweep]\nname = "café"\n'.encode("latin-1"))
    refused(["sweep", path, "--out", tmp_path / "out", "--dry-run"], capsys, str(path), "UTF-8")


def test_a_worker_is_born_blocking_sigint():
    """A Ctrl-C while a worker still imports must not kill it with a traceback."""
    context = multiprocessing.get_context("spawn")
    process = context.Process(target=time.sleep, args=(1.0,))
    before = signal.pthread_sigmask(signal.SIG_BLOCK, set()), signal.getsignal(signal.SIGINT)
    backends.start_without_sigint(process)
    after = signal.pthread_sigmask(signal.SIG_BLOCK, set()), signal.getsignal(signal.SIGINT)
    assert after == before  # the driver's mask and handler are back
    os.kill(process.pid, signal.SIGINT)  # during the child's start-up
    process.join(30)
    assert process.exitcode == 0


def test_a_ctrl_c_while_a_worker_starts_reaches_the_driver():
    class Interrupted:
        """A process whose start is interrupted by a Ctrl-C to the driver."""

        def start(self) -> None:
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            backends.start_without_sigint(Interrupted())
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, handler)
