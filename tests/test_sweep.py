"""Sweeps: spec validation, identical results on every backend, kill -9 and resume, the report."""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from processes import live_members, sweep_process

from baselines.agents.parameters import GameParameters
from baselines.cli import main as sweep_main
from baselines.reproduction import runs
from baselines.sweep import backends, report, spec, store
from baselines.sweep.spec import SpecError, build_spec, load_spec, spec_from_flags

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = runs.default_schema()

# The small real sweep every backend plays: 2 x 2 grid points x 2 seeds, 200 games a run.
SMALL = {
    "sweep": {"name": "small", "seeds": 2},
    "fixed": {"experiment": "fig2", "num_games": 200},
    "grid": {"execution_noise": [0.0, 0.1], "num_agents": [2, 3]},
}


def small_spec() -> spec.SweepSpec:
    return build_spec(SMALL, SCHEMA)


def rows_by_key(directory: Path) -> dict[str, list[dict]]:
    return {record["key"]: record["rows"] for record in store.RunStore(directory).records()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The small sweep played serially in this process (also warms numba's cache for workers)."""
    directory = tmp_path_factory.mktemp("reference")
    summary = backends.run_sweep(
        small_spec(), directory, runs.run_experiment, backend="serial", progress=False
    )
    assert summary.complete
    assert summary.finished == 8
    return directory


# -- the spec --------------------------------------------------------------------------------


def with_(table: str, **entries) -> dict:
    data = {name: dict(value) for name, value in SMALL.items()}
    data[table].update(entries)
    return data


BAD_SPECS = [
    pytest.param(with_("fixed", noize=0.1), "fixed.noize", id="unknown-parameter"),
    pytest.param(with_("grid", num_agents=[2, "three"]), "grid.num_agents[1]", id="wrong-type"),
    pytest.param(with_("fixed", num_agents=True), "fixed.num_agents", id="bool-for-int"),
    pytest.param(with_("fixed", shift_rate="fast"), "fixed.shift_rate", id="str-for-float"),
    pytest.param(with_("grid", execution_noise=[]), "grid.execution_noise", id="empty-grid"),
    pytest.param(with_("grid", execution_noise=0.1), "grid.execution_noise", id="grid-not-a-list"),
    pytest.param(
        with_("grid", execution_noise=[0.1, 0.1]), "grid.execution_noise[1]", id="duplicate-value"
    ),
    pytest.param(with_("fixed", selection="best"), "fixed.selection", id="not-a-choice"),
    pytest.param(with_("fixed", experiment="fig9"), "fixed.experiment", id="unknown-experiment"),
    pytest.param(with_("fixed", execution_noise=0.2), "grid.execution_noise", id="fixed-and-grid"),
    pytest.param(with_("sweep", seeds=-1), "sweep.seeds", id="negative-count"),
    pytest.param(with_("sweep", seeds=[]), "sweep.seeds", id="no-seeds"),
    pytest.param(with_("sweep", seeds=[3, 3]), "sweep.seeds", id="duplicate-seeds"),
    pytest.param(with_("sweep", seeds=[0, 1.5]), "sweep.seeds[1]", id="float-seed"),
    pytest.param(with_("sweep", seeds=[2**63]), "sweep.seeds[0]", id="huge-seed"),
    pytest.param(with_("sweep", seeds=True), "sweep.seeds", id="bool-seeds"),
    pytest.param(with_("sweep", seeds={"start": 4}), "sweep.seeds", id="range-without-count"),
    pytest.param(with_("sweep", seed=3), "sweep.seed", id="unknown-sweep-key"),
    pytest.param({**SMALL, "grids": {}}, "[grids]", id="unknown-table"),
    pytest.param({"fixed": {"experiment": "fig2"}}, "sweep.seeds", id="seeds-missing"),
    pytest.param({"sweep": {"seeds": 1}}, "fixed.experiment", id="experiment-missing"),
    pytest.param(with_("fixed", reward="discrimination"), "verdict", id="env-argument-not-swept"),
    pytest.param(with_("grid", shift_rate=[0.2, 0.0]), "shift_rate", id="refused-by-parameters"),
    pytest.param(with_("fixed", failure_rule="sometimes"), "fixed.failure_rule", id="bad-rule"),
    pytest.param(with_("fixed", num_agents=1), "num_agents", id="refused-by-experiment"),
]


@pytest.mark.parametrize(("data", "field"), BAD_SPECS)
def test_bad_specs_are_refused_naming_the_field(data, field):
    with pytest.raises(SpecError) as caught:
        build_spec(data, SCHEMA)
    assert field in str(caught.value)


def test_unknown_parameter_suggests_known_names():
    with pytest.raises(SpecError, match=r"did you mean noise_mode"):
        build_spec(with_("fixed", noise_mod="range"), SCHEMA)


def test_a_tied_parameter_takes_its_sources_value_in_every_run():
    data = {**with_("grid"), "tie": {"observation_noise": "execution_noise"}}
    runs_ = build_spec(data, SCHEMA).runs()
    assert {
        (r.parameters["execution_noise"], r.parameters["observation_noise"]) for r in runs_
    } == {
        (0.0, 0.0),
        (0.1, 0.1),
    }
    assert all(r.resolved["observation_noise"] == r.parameters["execution_noise"] for r in runs_)
    for tie, field in [
        ({"observation_noise": "shift_rate"}, "not a fixed or grid parameter"),
        ({"execution_noise": "num_agents"}, "fixed or in the grid"),
        ({"num_samples": "execution_noise"}, "cannot follow"),
        ({"observation_noise": 3}, "names the parameter"),
        ({"nois": "execution_noise"}, "tie.nois"),
    ]:
        with pytest.raises(SpecError, match=field):
            build_spec({**data, "tie": tie}, SCHEMA)
    # a flag that sets the tied parameter unties it
    untied = spec.merge(data, spec.flag_overrides(sets=["observation_noise=0.2"]))
    assert {r.parameters["observation_noise"] for r in build_spec(untied, SCHEMA).runs()} == {0.2}


def test_renamed_parameters_keep_their_runs_keys_and_seeds_and_name_the_new_names():
    # the keys runs had before games became num_games and noise the two noise levels
    data = {
        "sweep": {"seeds": [0, 1]},
        "fixed": {"experiment": "fig2", "num_games": 3000},
        "grid": {"execution_noise": [0.05, 0.1]},
        "tie": {"observation_noise": "execution_noise"},
    }
    runs_ = build_spec(data, SCHEMA).runs()
    earlier = [
        spec.run_key(dict(sorted(p.items())), seed)
        for p in ({"experiment": "fig2", "games": 3000},
                  {"experiment": "fig2", "games": 3000, "noise": 0.1})
        for seed in (0, 1)
    ]  # fmt: skip
    assert [r.key for r in runs_] == earlier
    stored = {"parameters": {"experiment": "fig2", "games": 3000, "noise": 0.1}, "seed": 1}
    assert spec.record_key(stored, SCHEMA.defaults(), SCHEMA.renamed) == runs_[3].key
    assert runs.upgrade(stored["parameters"]) == {
        "experiment": "fig2",
        "num_games": 3000,
        "execution_noise": 0.1,
        "observation_noise": 0.1,
    }
    # different levels were never one "noise": their key is new
    apart = {**data, "tie": {}, "fixed": {**data["fixed"], "observation_noise": 0.2}}
    assert {r.key for r in build_spec(apart, SCHEMA).runs()}.isdisjoint(earlier)
    for name, new in [("games", "num_games"), ("noise", "tie")]:
        with pytest.raises(SpecError, match=new):
            build_spec(with_("fixed", **{name: 1}), SCHEMA)


def test_refused_grid_point_is_named():
    with pytest.raises(
        SpecError, match=r"grid point execution_noise=0\.0, num_agents=2, shift_rate=0\.0"
    ):
        build_spec(with_("grid", shift_rate=[0.0]), SCHEMA)


def test_schema_is_introspected_from_the_environment_and_parameters():
    import dataclasses
    import inspect

    from baselines.agents.parameters import GameParameters
    from imitation_env.imitation_game_v0 import raw_env

    known = SCHEMA.parameters
    assert {f.name for f in dataclasses.fields(GameParameters)} <= set(known)
    for name in inspect.signature(raw_env.__init__).parameters:
        if name not in ("self", "render_mode"):
            assert name in known or name in runs.ENV_NOT_SWEPT, name
    assert known["execution_noise"].kind is float
    assert known["num_agents"].kind is int
    assert known["feedback"].kind is bool
    assert set(known["selection"].choices) == {"random", "least_successful", "most_successful"}
    assert set(known["layout"].choices) == {"shared", "facing"}


def test_name_value_assignments_are_read_as_toml_and_checked():
    fields = spec.parameters_from_dataclass(GameParameters, "GameParameters")
    values = spec.parse_assignments(
        ["execution_noise=0", "noise_mode=range", "num_samples=20", "shift_rate = 0.3"],
        fields,
        "--set",
    )
    assert values == {
        "execution_noise": 0.0,
        "noise_mode": "range",
        "num_samples": 20,
        "shift_rate": 0.3,
    }
    assert type(values["execution_noise"]) is float
    for bad, match in [
        ("colour=red", "NAME must be one of"),
        ("execution_noise", "expected NAME=VALUE"),
        ("num_samples=2.5", "num_samples must be of type int"),
        ("execution_noise=nan", "finite"),
    ]:
        with pytest.raises(SpecError, match=match):
            spec.parse_assignments([bad], fields, "--set")


def test_toml_file_flags_and_keys(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(
        '[sweep]\nseeds = {start = 5, count = 2}\n[fixed]\nexperiment = "fig6"\nnum_games = 200\n'
        "[grid]\nexecution_noise = [0, 0.1]\n"
    )
    loaded = load_spec(path, SCHEMA)
    assert loaded.seeds == [5, 6]
    assert loaded.grid == {"execution_noise": [0.0, 0.1]}
    flags = spec_from_flags(
        SCHEMA,
        seeds="5-6",
        sets=["experiment=fig6", "num_games=200"],
        grids=["execution_noise=0.0,0.1"],
    )
    assert [r.key for r in flags.runs()] == [r.key for r in loaded.runs()]
    # flags override the file; spelling out a default does not make a new run
    overridden = load_spec(path, SCHEMA, spec.flag_overrides(sets=["execution_noise=0.05"]))
    plain = build_spec(
        {"sweep": {"seeds": [5]}, "fixed": {"experiment": "fig6", "num_games": 200}}, SCHEMA
    )
    assert overridden.runs()[0].key == plain.runs()[0].key
    # keys are stable across versions of this code (changing them orphans stored sweeps)
    assert spec.run_key({"experiment": "fig2", "noise": 0.1}, 3) == spec.run_key(
        {"noise": 0.1, "experiment": "fig2"}, 3
    )
    assert spec.run_key({"experiment": "fig2"}, 0) == "e2877fc97dc318a3d5349a51"
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep\nseeds = 1\n")
    with pytest.raises(SpecError, match=r"bad\.toml"):
        load_spec(bad, SCHEMA)


@pytest.mark.parametrize("path", sorted((ROOT / "sweeps").glob("*.toml")), ids=lambda p: p.stem)
def test_shipped_sweep_specs_are_valid(path):
    loaded = load_spec(path, SCHEMA)
    runs = loaded.runs()
    assert runs, f"{path} expands to no run"
    assert len({run.key for run in runs}) == len(runs), f"{path} repeats a run"


# -- backends ---------------------------------------------------------------------------------


def test_local_processes_give_the_serial_results(reference, tmp_path):
    summary = backends.run_sweep(
        small_spec(), tmp_path, runs.run_experiment, backend="local", jobs=2, progress=False
    )
    assert summary.complete
    assert summary.finished == 8
    assert rows_by_key(tmp_path) == rows_by_key(reference)


def test_ray_gives_the_same_results(reference, tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"PYTHONPATH": os.pathsep.join([str(ROOT), *sys.path])}},
    )
    try:
        summary = backends.run_sweep(
            small_spec(), tmp_path, runs.run_experiment, backend="ray", progress=False
        )
    finally:
        ray.shutdown()
    assert summary.complete
    assert summary.finished == 8
    assert rows_by_key(tmp_path) == rows_by_key(reference)


def flaky(parameters, seed):
    """A fake run function that fails for execution noise 0.1 unless told otherwise."""
    if parameters["execution_noise"] == 0.1 and not os.environ.get("SWEEP_TEST_HEALED"):
        raise RuntimeError("boom")
    return [{"block": 0, "games": 100, "success": parameters["execution_noise"], "seed": seed}]


def test_failed_runs_are_recorded_and_retried(tmp_path, monkeypatch):
    first = backends.run_sweep(small_spec(), tmp_path, flaky, backend="serial", progress=False)
    assert first.finished == 4
    assert len(first.failed) == 4
    assert not first.complete
    failures = store.RunStore(tmp_path).failures()
    assert len(failures) == 4
    assert all("boom" in f["error"] for f in failures)
    monkeypatch.setenv("SWEEP_TEST_HEALED", "1")
    second = backends.run_sweep(small_spec(), tmp_path, flaky, backend="serial", progress=False)
    assert second.skipped == 4
    assert second.finished == 4
    assert second.complete
    assert store.RunStore(tmp_path).failures() == []


def dying(parameters, seed):
    """A fake run function whose worker dies at one grid point (as if killed for memory)."""
    if (
        parameters["execution_noise"] == 0.1
        and parameters["num_agents"] == 3
        and not os.environ.get("SWEEP_TEST_HEALED")
    ):
        os._exit(3)
    return [{"block": 0, "games": 100, "success": parameters["execution_noise"], "seed": seed}]


def test_a_dead_worker_fails_its_runs_only(tmp_path, monkeypatch):
    first = backends.run_sweep(
        small_spec(), tmp_path, dying, backend="local", jobs=2, progress=False
    )
    # the two runs of that point fail, and perhaps the run in flight beside one of them
    assert 2 <= len(first.failed) <= 4
    assert first.finished + len(first.failed) == 8
    assert any("worker process died" in error for error in first.failed.values())
    monkeypatch.setenv("SWEEP_TEST_HEALED", "1")
    second = backends.run_sweep(
        small_spec(), tmp_path, dying, backend="local", jobs=2, progress=False
    )
    assert second.complete
    assert second.finished == len(first.failed)


def test_runs_with_their_own_seeds(tmp_path):
    """play_runs plays any runs (reproduce's too): each gets its own seed; no spec is stored."""
    made = [
        spec.Run({"execution_noise": 0.0, "n": i}, 5, f"k{i}", 1000 + i, (("n", i),))
        for i in range(3)
    ]
    summary = backends.play_runs(
        made, tmp_path, flaky, backend="serial", name="own", size=lambda run: 10, unit="game"
    )
    assert summary.complete
    assert summary.finished == 3
    stored = store.RunStore(tmp_path).records()
    assert [(r["key"], r["run_seed"], r["rows"][0]["seed"]) for r in stored] == [
        (f"k{i}", 1000 + i, 1000 + i) for i in range(3)
    ]
    assert not (tmp_path / "sweep.json").exists()
    again = backends.play_runs(made, tmp_path, flaky, backend="serial", progress=False)
    assert again.skipped == 3
    assert again.finished == 0


def stepping(parameters, seed):
    """A fake run function that reports its 10 units of progress in steps of 4, 4 and 2."""
    for units in (4, 4, 2):
        backends.report_progress(units)
    return [{"block": 0, "games": 10, "success": 1.0, "seed": seed}]


class RecordingBar:
    def __init__(self) -> None:
        self.updates: list[int] = []

    def update(self, n: int) -> None:
        self.updates.append(n)

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.mark.parametrize("backend", ["serial", "local"])
def test_progress_within_runs_and_one_warm_up_before_them(tmp_path, monkeypatch, backend):
    bar = RecordingBar()
    monkeypatch.setattr(backends, "_progress", lambda *args, **kwargs: bar)
    warmed: list[int] = []
    made = [spec.Run({"n": i}, 5, f"k{i}", 1000 + i, (("n", i),)) for i in range(4)]
    summary = backends.play_runs(
        made, tmp_path, stepping, backend=backend, jobs=2, size=lambda run: 10, unit="game",
        warm_up=lambda: warmed.append(len(bar.updates)),
    )  # fmt: skip
    assert summary.complete
    assert warmed == [0]  # once, before any run
    assert sum(bar.updates) == 40  # every unit once: reported ones plus the rest at the end
    assert all(n >= 0 for n in bar.updates)
    if backend == "serial":  # in-process: every report reaches the bar while its run plays
        assert bar.updates == [4, 4, 2, 0] * 4
    again = backends.play_runs(made, tmp_path, stepping, backend=backend, warm_up=warmed.clear)
    assert again.skipped == 4
    assert warmed == [0]  # nothing to play: no warm-up


def test_report_progress_outside_a_sweep_does_nothing():
    backends.report_progress(3)


def test_one_sweep_per_directory(tmp_path):
    with store.RunStore(tmp_path).lock(), pytest.raises(store.SweepLocked):
        backends.run_sweep(small_spec(), tmp_path, flaky, backend="serial", progress=False)


def records(directory: Path) -> list[Path]:
    """Return the run records in a sweep directory (not the temporary files)."""
    return [p for p in (directory / "runs").glob("*.json") if not p.name.startswith(".tmp-")]


def test_kill_minus_nine_then_resume(reference, tmp_path, capsys):
    out = tmp_path / "sweep"
    arguments = [
        "--out", str(out), "--jobs", "2", "--no-progress", "--seeds", "2",
        "--set", "experiment=fig2", "--set", "num_games=200",
        "--grid", "execution_noise=0.0,0.1", "--grid", "num_agents=2,3", "--name", "small",
    ]  # fmt: skip
    with sweep_process(arguments) as process:
        deadline = time.monotonic() + 60
        while len(records(out)) < 2:
            assert process.poll() is None, process.stderr.read().decode()
            assert time.monotonic() < deadline, "no run finished in 60 s"
            time.sleep(0.01)
        process.kill()  # SIGKILL, the driver only: its workers must notice and exit
        process.wait()
        for _ in range(100):  # the workers poll for their parent twice a second
            if not live_members(process.pid):
                break
            time.sleep(0.05)
        else:
            pytest.fail(f"worker processes {live_members(process.pid)} outlived the killed sweep")
    stored = records(out)
    assert 2 <= len(stored) < 8, "the sweep was killed before it finished"
    # what a kill between write and rename, or a damaged file, leaves behind
    (out / "runs" / ".tmp-halfway.json").write_text('{"key": "trunc')
    (out / "runs" / "0123456789abcdef01234567.json").write_text("not json")
    # The kill itself may land between a record's write and its rename: count what is there.
    temporary = len(list((out / "runs").glob(".tmp-*")))

    # restart: the same command line, in this process and serially (spawning is slow on 2 cores)
    assert sweep_main(["sweep", *arguments, "--backend", "serial"]) == 0
    printed = capsys.readouterr().out
    assert f"({8 - len(stored)} now, {len(stored)} already)" in printed
    assert f"cleaned {temporary} temporary file(s); moved 1 invalid record(s)" in printed
    assert [p.name for p in (out / "invalid").iterdir()] == ["0123456789abcdef01234567.json"]
    files = sorted(p.name for p in (out / "runs").iterdir())
    assert len(files) == 8
    assert all(not name.startswith(".tmp-") for name in files)
    assert rows_by_key(out) == rows_by_key(reference)


# -- the report ------------------------------------------------------------------------------


def test_report_table_and_plots(reference, tmp_path, capsys):
    built, written = report.write_report(reference, out=tmp_path)
    assert built.parameters == ["execution_noise", "num_agents"]
    with (tmp_path / "summary.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 4
    assert all(row["runs"] == "2" for row in table)
    records = store.RunStore(reference).records()
    for row in table:
        point = [
            r for r in records
            if r["resolved"]["execution_noise"] == float(row["execution_noise"])
            and r["resolved"]["num_agents"] == int(row["num_agents"])
        ]  # fmt: skip
        finals = [r["rows"][-1]["categories"] for r in point]
        overall = [np.mean([b["success"] for b in r["rows"]]) for r in point]
        assert float(row["categories_final_mean"]) == pytest.approx(np.mean(finals))
        assert float(row["categories_final_std"]) == pytest.approx(np.std(finals, ddof=1))
        assert float(row["success_overall_mean"]) == pytest.approx(np.mean(overall))
    names = {path.name for path in written}
    assert {
        "summary.md", "success_final_vs_execution_noise_by_num_agents.png", "curves_categories.png"
    } <= names  # fmt: skip
    assert all(path.stat().st_size > 0 for path in written)
    with pytest.raises(ValueError, match="--x 'shift_rate'"):
        report.write_report(reference, out=tmp_path, x="shift_rate")
    with pytest.raises(ValueError, match="unknown metric"):
        report.write_report(reference, out=tmp_path, metric="happiness")

    status = sweep_main(
        ["sweep-report", str(reference), "--out", str(tmp_path / "cli"), "--x", "num_agents",
         "--hue", "execution_noise", "--metric", "cv"]
    )  # fmt: skip
    printed = capsys.readouterr().out
    assert status == 0
    assert "| execution_noise | num_agents | runs |" in printed
    assert "cv_final" in printed
    assert (tmp_path / "cli" / "cv_final_vs_num_agents_by_execution_noise.png").exists()
    assert json.loads((reference / "sweep.json").read_text())["runs"] == 8


def test_sample_stats_take_the_finite_values_only():
    stats = report.sample_stats([1.0, None, 3.0, math.nan, 5.0, math.inf])
    assert stats.n == 3
    assert stats.mean == 3.0
    assert stats.sd == 2.0  # ddof = 1
    assert stats.sem == pytest.approx(2.0 / math.sqrt(3))
    assert report.sample_stats([4.0, None]) == report.SampleStats(4.0, None, None, 1)
    assert report.sample_stats([None, math.nan]) == report.SampleStats(None, None, None, 0)
    assert report.sample_stats(np.array([2.0, 4.0])).sd == pytest.approx(math.sqrt(2.0))
