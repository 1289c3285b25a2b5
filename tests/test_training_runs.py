"""Training sweeps: ``imitation-game train-sweep`` over :mod:`baselines.rl.training_runs`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from baselines.cli import main
from baselines.rl import training_runs
from baselines.rl.evaluation import HELD_OUT_SEEDS
from baselines.sweep.spec import SpecError, build_spec, load_spec

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = training_runs.training_schema()
TINY = {
    "library": "torchrl",
    "frames": 400,
    "frames_per_batch": 200,
    "minibatch": 100,
    "epochs": 1,
    "num_samples": 10,
    "num_games": 10,
    "intent_init": True,
    "held_out": 1,
    "eval_games": 20,
    "eval_last": 10,
}


def spec_file(tmp_path: Path, seeds: int = 1, **fixed) -> Path:
    lines = ["[sweep]", 'name = "tiny"', f"seeds = {seeds}", "[fixed]"]
    lines += [f"{name} = {json.dumps(value)}" for name, value in {**TINY, **fixed}.items()]
    path = tmp_path / "spec.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_the_schema_is_marl_configs_fields_and_the_evaluation():
    names = set(SCHEMA.parameters)
    assert {"library", "num_agents", "intents", "intent_init", "similarity", "frames"} <= names
    assert {"held_out", "eval_games", "eval_last"} <= names
    assert not {"seed", "log_dir"} & names


@pytest.mark.parametrize(
    ("fixed", "match"),
    [
        ({"seed": 3}, "run's seed is the sweep's"),
        ({"num_agents": 1}, "num_agents"),
        ({"library": "jax"}, "library"),
        ({"held_out": 6}, "held_out"),
        ({"eval_last": 30}, "eval_last"),
        ({"frames_per_batch": 250}, "multiple of minibatch"),
    ],
)
def test_bad_training_specs_are_refused_before_anything_runs(fixed, match):
    data = {"sweep": {"seeds": 2}, "fixed": {**TINY, **fixed}}
    with pytest.raises(SpecError, match=match):
        build_spec(data, SCHEMA)


def test_a_refused_spec_exits_2_and_creates_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["train-sweep", str(spec_file(tmp_path, num_agents=1)), "--out", str(out)])
    assert status == 2
    assert "num_agents" in capsys.readouterr().err
    assert not out.exists()


def test_dry_run_counts_the_runs(tmp_path, capsys):
    path = spec_file(tmp_path, seeds=3)
    assert main(["train-sweep", str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 0
    assert "3 runs; 0 already" in capsys.readouterr().out


@pytest.mark.parametrize("path", sorted((ROOT / "sweeps" / "training").glob("*.toml")), ids=str)
def test_shipped_training_specs_are_valid(path):
    runs = load_spec(path, SCHEMA).runs()
    assert runs
    assert len({run.key for run in runs}) == len(runs)
    assert all(run.run_seed not in HELD_OUT_SEEDS for run in runs)


def test_a_training_seed_among_the_held_out_seeds_is_refused():
    with pytest.raises(ValueError, match="held-out seeds"):
        training_runs.train_run(TINY, HELD_OUT_SEEDS[0])


@pytest.mark.slow
def test_a_training_sweep_trains_measures_resumes_and_reports(tmp_path, capsys):
    path, out = spec_file(tmp_path), tmp_path / "out"
    argv = ["train-sweep", str(path), "--out", str(out), "--backend", "serial", "--no-progress"]
    assert main(argv) == 0
    (record,) = (out / "runs").glob("*.json")
    (row,) = json.loads(record.read_text())["rows"]
    assert row["frames"] == 400
    assert 0.0 <= row["ground_truth_success"] <= 1.0
    assert row["motions"] >= 1  # the warm start's intents demonstrate distinct motions
    assert row["intent_motions_start"] >= 2
    assert row["intent_motions_end"] >= 1
    assert row["redrawn"] == 0  # invent_every is 0
    capsys.readouterr()
    assert main(argv) == 0  # stored: nothing is trained again
    assert "(0 now, 1 already)" in capsys.readouterr().out
    assert main(["sweep-report", str(out)]) == 0
    table = capsys.readouterr().out
    assert "bits_final" in table
    assert "motions_final" in table
    assert not (out / "invalid").exists()  # the report read the training rows as valid


def test_the_threads_leave_a_runs_key_seed_and_record_unchanged():
    # The vector env's threads change no value: a run's key, derived seed and stored record are
    # those of the same run on one thread, so a sweep resumed with other threads keeps its runs.
    vector = {**TINY, "num_envs": 4}
    one = build_spec({"sweep": {"seeds": 2}, "fixed": vector}, SCHEMA).runs()
    two = build_spec({"sweep": {"seeds": 2}, "fixed": {**vector, "num_threads": 2}}, SCHEMA)
    assert [(r.key, r.run_seed) for r in two.runs()] == [(r.key, r.run_seed) for r in one]
    stored = {"parameters": two.runs()[1].parameters, "seed": two.runs()[1].seed}
    assert stored["parameters"]["num_threads"] == 2
    assert two.record_key(stored) == one[1].key
    # a setting that changes what a run computes still makes a new run
    other = build_spec({"sweep": {"seeds": 2}, "fixed": {**vector, "num_envs": 8}}, SCHEMA)
    assert other.runs()[0].key != one[0].key
