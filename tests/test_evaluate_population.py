"""Held-out evaluation of any trained population (``evaluate_population``) and its command.

A hand-written actor (a numpy lambda) stands for a trained policy: a constant motion is one
motion and 0 bits, beside the reference rows on the same seeds; bad input (overlapping seeds,
wrong shapes, a seat that is no actor, a missing file, a file of another kind) is refused before
anything is played.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from baselines import cli
from baselines.rl.evaluation import REFERENCES, evaluate_population, population_table

SMALL = {"seeds": [1000], "num_games": 30, "last": 20, "num_samples": 10}
FLAT = 14 + 3 * 10  # the flat observation at T = 10
MOTION = np.array([0.2, 0.1, -0.5, -0.3, 0.4, -0.6, 1.0], dtype=np.float32)


def test_a_constant_actor_is_one_motion_and_no_bits_beside_the_reference_rows() -> None:
    table = evaluate_population(lambda agent: lambda observation: MOTION, **SMALL)
    assert list(table) == ["learned", *REFERENCES]
    learned = table["learned"]
    assert learned["seeds"] == [1000]
    assert learned["mean"]["bits"] == 0.0
    assert learned["mean"]["motions"] == 1
    assert learned["mean"]["judged_success"] == 1.0  # its verdict component is always > 0
    assert table["paper's agents"]["mean"]["bits"] > 0
    assert table["random"]["mean"]["motions"] <= table["paper's agents"]["mean"]["motions"]
    text = population_table(table, name="constant")
    assert text.splitlines()[2].startswith("| constant | 0.00 ± 0.00 |")
    assert "| paper's agents, judge always success |" in text


def test_the_actor_gets_the_flat_observation_with_its_intents() -> None:
    shapes = set()

    def actor(observation: np.ndarray) -> np.ndarray:
        shapes.add((observation.shape, observation.dtype))
        return MOTION

    table = evaluate_population(
        {"agent_0": actor, "agent_1": actor}, intents=3, references=False, **SMALL
    )
    assert list(table) == ["learned"]
    assert shapes == {((FLAT + 3,), np.dtype(np.float32))}


def test_held_out_seeds_must_not_be_training_seeds() -> None:
    with pytest.raises(ValueError, match=r"held-out seeds \[1000\] are training seeds"):
        evaluate_population(lambda agent: lambda obs: MOTION, training_seeds=[0, 1000], **SMALL)
    with pytest.raises(ValueError, match="at least one"):
        evaluate_population(lambda agent: lambda obs: MOTION, seeds=[])


def test_an_actor_of_the_wrong_shapes_or_no_actor_is_refused_before_playing() -> None:
    with pytest.raises(ValueError, match=r"returned shape \(6,\).*expected a flat action \(7,\)"):
        evaluate_population(lambda agent: lambda obs: MOTION[:6], **SMALL)

    def trained_on_intents(observation: np.ndarray) -> np.ndarray:
        return np.ones((7, FLAT + 8)) @ observation  # as a network with 8 intents

    with pytest.raises(ValueError, match=r"fails on a flat observation of shape \(44,\).*intents"):
        evaluate_population(lambda agent: trained_on_intents, **SMALL)
    with pytest.raises(TypeError, match="must be callable"):
        evaluate_population(lambda agent: "not an actor", **SMALL)
    with pytest.raises(ValueError, match=r"no actor for \['agent_1'\]"):
        evaluate_population({"agent_0": lambda obs: MOTION}, **SMALL)
    with pytest.raises(TypeError, match="unknown"):
        evaluate_population(lambda agent: lambda obs: MOTION, **SMALL, num_sample=3)


def test_a_torch_module_is_an_actor() -> None:
    torch = pytest.importorskip("torch")
    torch.manual_seed(0)
    module = torch.nn.Sequential(torch.nn.Linear(FLAT, 7), torch.nn.Tanh())
    table = evaluate_population(lambda agent: module, references=False, **SMALL)
    assert table["learned"]["mean"]["motions"] >= 1  # a fixed network: demonstrations repeat


def _exported(path: Path, inputs: int) -> Path:
    torch = pytest.importorskip("torch")
    torch.manual_seed(0)
    program = torch.export.export(torch.nn.Linear(inputs, 7), (torch.zeros(1, inputs),))
    torch.export.save(program, str(path))
    return path


CLI_SMALL = ["--seeds", "1000", "--games", "30", "--last", "20"]


def test_the_command_prints_the_learned_row_beside_the_references(tmp_path, capsys) -> None:
    path = _exported(tmp_path / "actor.pt2", FLAT + 2)
    argv = ["evaluate-population", str(path), "--kind", "torch-export", *CLI_SMALL]
    assert cli.main([*argv, "--num-samples", "10", "--intents", "2"]) == 0
    out = capsys.readouterr().out
    assert "held-out seeds [1000], 30 games each, last 20" in out
    assert "| actor.pt2 |" in out
    for name in REFERENCES:
        assert f"| {name} |" in out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--kind", "marl"], "not a marl checkpoint"),
        (["--kind", "sb3"], "not a Stable-Baselines3 PPO zip"),
        (["--kind", "torch-export", "--training-seeds", "1000"], "are training seeds"),
        (["--kind", "torch-export"], "fails on a flat observation of shape (164,)"),
        (["--kind", "torch-export", "--identity"], "--identity applies to --kind sb3"),
    ],
)
def test_the_command_refuses_bad_input_with_exit_status_2(
    tmp_path, capsys, extra: list[str], message: str
) -> None:
    path = _exported(tmp_path / "actor.pt2", FLAT)  # T = 10, but the default T is 50
    assert cli.main(["evaluate-population", str(path), *extra, *CLI_SMALL]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]  # after any loader's warning
    assert err.startswith("imitation-game evaluate-population: error: ")
    assert message in err


def test_the_command_refuses_a_missing_file_and_an_unknown_kind(tmp_path, capsys) -> None:
    missing = str(tmp_path / "nothing.zip")
    assert cli.main(["evaluate-population", missing, "--kind", "sb3"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert cli.main(["evaluate-population", missing, "--kind", "onnx"]) == 2
    assert "invalid choice" in capsys.readouterr().err
    text = tmp_path / "notes.txt"
    text.write_text("not a program")
    pytest.importorskip("torch")
    assert cli.main(["evaluate-population", str(text), "--kind", "torch-export"]) == 2
    assert "not a torch.export program" in capsys.readouterr().err


def test_the_command_reads_a_marl_checkpoint_and_its_settings(tmp_path, capsys) -> None:
    pytest.importorskip("torchrl")
    from baselines.rl.marl import MarlConfig, build_modules, save

    config = MarlConfig(num_samples=10, intents=2, seed=1000)
    actor, critic = build_modules(config, FLAT + 2)  # untrained: the file's format is the point
    path = save(tmp_path / "model.pt", actor, critic, config)
    argv = ["evaluate-population", str(path), "--kind", "marl", *CLI_SMALL]
    assert cli.main(argv) == 2  # its training seed is 1000
    assert "held-out seeds [1000] are training seeds" in capsys.readouterr().err
    assert cli.main([*argv[:-6], "--seeds", "1001", "--games", "30", "--last", "20"]) == 0
    assert "| model.pt |" in capsys.readouterr().out
    assert cli.main([*argv, "--agents", "3"]) == 2
    assert "the checkpoint's population has 2" in capsys.readouterr().err
