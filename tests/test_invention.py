"""The intent repertoire of a learned initiator, and its regrowth (invent_every)."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.rl.marl import MarlConfig, intent_motions
from baselines.sweep.store import Column, record_problem


def test_initial_motions_start_the_intents_on_fewer_motions_from_the_same_stream():
    full = intent_motions(MarlConfig(intents=6, seed=5))
    np.testing.assert_array_equal(
        intent_motions(MarlConfig(intents=6, intent_init=True, initial_motions=6, seed=5)), full
    )
    shared = intent_motions(MarlConfig(intents=6, intent_init=True, initial_motions=3, seed=5))
    np.testing.assert_array_equal(shared[:, :3], intent_motions(MarlConfig(intents=3, seed=5)))
    np.testing.assert_array_equal(shared[:, 3:], shared[:, :3])  # intent k at motion k mod 3


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"intents": 4, "initial_motions": 2}, ValueError, "set intent_init"),
        ({"intents": 4, "intent_init": True, "initial_motions": 5}, ValueError, "initial_motions"),
        ({"intents": 4, "intent_init": True, "initial_motions": 0}, ValueError, "initial_motions"),
        ({"intents": 4, "intent_init": True, "initial_motions": 2.0}, TypeError, "initial_motions"),
        ({"invent_every": -1}, ValueError, "invent_every"),
        ({"invent_every": True}, TypeError, "invent_every"),
        ({"intents": 1, "invent_every": 100}, ValueError, "invent_every"),
    ],
)
def test_bad_repertoire_settings_are_refused(kwargs, error, match):
    with pytest.raises(error, match=match):
        MarlConfig(**kwargs)


def _linear_actor(config: MarlConfig, targets: np.ndarray):
    """A torch actor whose DEMONSTRATE motion for intent k is ``targets[k]`` (normalised), read
    off the intent components at the end of the flat observation."""
    import torch

    weight = torch.zeros(config.intents, 7)
    weight[:, :6] = torch.as_tensor(targets)
    weight.requires_grad_(True)

    def mean(observations):
        return (observations[:, -config.intents :] @ weight).unsqueeze(1)

    return mean, [weight]


def _invention(**changes):
    """An Invention over the linear actor of its config's initial motions (4 intents, T = 10)."""
    pytest.importorskip("torch")
    from baselines.rl.invention import Invention

    settings = {"intents": 4, "intent_init": True, "num_samples": 10, "num_games": 10, **changes}
    config = MarlConfig(**settings)
    return Invention(config, *_linear_actor(config, intent_motions(config)[0]))


def test_the_repertoire_counts_merged_intents_once_and_regrows_them():
    invention = _invention(initial_motions=2, invent_every=1000, frames=3000, seed=2)
    assert (invention.start, invention.current) == (2, 2)
    assert invention.distinct() == 2  # intents 0 and 2, 1 and 3 demonstrate one motion each
    np.testing.assert_array_equal(invention.labels(invention.motions()), [[0, 1, 0, 1]])
    assert invention.after(999) == 0  # not due
    assert invention.after(1000) == 2  # intents 2 and 3 get motions of their own
    assert (invention.distinct(), invention.redrawn) == (4, 2)
    assert invention.after(1999) == 0
    assert invention.after(2000) == 0  # due, and nothing merged: nothing drawn
    assert invention.redrawn == 2
    assert invention.update(3000) == 4  # the end of training: nothing invented, 4 motions read
    assert (invention.start, invention.current, invention.redrawn) == (2, 4, 2)


def test_nothing_is_invented_at_the_end_of_training():
    invention = _invention(initial_motions=2, invent_every=1000, frames=1000, seed=2)
    assert invention.after(1000) == 0  # its motions would go untrained
    assert invention.distinct() == 2


def test_the_same_seed_invents_the_same_motions():
    runs = []
    for _ in range(2):
        invention = _invention(initial_motions=1, invent_every=10, seed=7)
        assert invention.after(10) == 3
        runs.append(invention.motions())
    np.testing.assert_array_equal(runs[0], runs[1])
    assert invention.distinct() == 4


def test_an_actor_without_intents_has_no_repertoire():
    pytest.importorskip("torch")
    from baselines.rl.invention import Invention

    with pytest.raises(ValueError, match="intents >= 1"):
        Invention(MarlConfig(intents=0), lambda observations: observations, [])


def test_an_optional_column_may_be_absent_from_an_older_record():
    record = {"key": "k", "seed": 0, "run_seed": 0, "parameters": {}, "rows": [{"x": 1.0}]}
    assert (
        record_problem(record, "k", {"x": Column(float), "y": Column(int, optional=True)}) is None
    )
    problem = record_problem(record, "k", {"x": Column(float), "y": Column(int)})
    assert problem == "rows[0] has no 'y'"


_REPERTOIRE_NEXT_TO_TORCH = """
import sys
import torch
torch.set_num_threads(1)
torch.ones(1024, 1024).sum()  # a training has run torch's own parallel kernels by then
sys.path.insert(0, sys.argv[1])
from test_invention import _linear_actor
from baselines.rl.invention import Invention
from baselines.rl.marl import MarlConfig, intent_motions
config = MarlConfig(intents=16, intent_init=True, num_samples=10, num_games=10)
invention = Invention(config, *_linear_actor(config, intent_motions(config)[0]))
assert invention.distinct() == 16
print(torch.get_num_threads())
"""


def test_reading_the_repertoire_leaves_the_trainings_torch_threads_alone():
    """The clustering's DTW would launch numba's thread pool, which sets torch's thread count to
    numba's: a training at one thread would go on at two, on cores its neighbours use."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    pytest.importorskip("torch")
    env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
    env.pop("NUMBA_DISABLE_JIT", None)
    here = str(Path(__file__).parent)
    done = subprocess.run(
        [sys.executable, "-c", _REPERTOIRE_NEXT_TO_TORCH, here],
        env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert done.stdout.split() == ["1"], done.stdout + done.stderr
