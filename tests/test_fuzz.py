"""Fuzz harness (hypothesis) of every public entry point: the env, the run store, the CLI.

Properties:

* a call either succeeds and the env satisfies its spec (observations in their spaces, the agents
  list as documented, the same results under the same seed), or it raises TypeError/ValueError
  naming the argument (PettingZoo's own order errors before the first reset aside), and the state
  is unchanged;
* the store never counts an invalid record and never loses a file;
* the CLI never prints a traceback and fails with one line;
* crafted sweep directories (records with parameter and column names that try to leave the
  directory, markdown, control characters, JSON nested past the parser's limit, a symbolic link
  planted in ``report/``) and random specs make ``sweep-report``, ``fig6-readings`` and ``sweep
  --dry-run`` write nothing outside ``--out`` (the store's own moves into ``invalid/`` aside), and
  fail with one line and exit status 2.

Profiles: ``FUZZ_PROFILE=ci`` (default: derandomised, a fixed set of examples, well under two
minutes on 2 cores) and ``FUZZ_PROFILE=nightly`` (random, 50 times as many examples)::

    FUZZ_PROFILE=nightly python -m pytest -q -p no:randomly tests/test_fuzz.py
"""

from __future__ import annotations

import contextlib
import errno
import functools
import inspect
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.strategies import DataObject

from baselines import cli
from baselines.reproduction.runs import ROW_SCHEMA
from baselines.sweep import store
from baselines.sweep.store import RunStore, SweepLocked
from imitation_env import imitation_game_v0

PROFILE = os.environ.get("FUZZ_PROFILE", "ci")
SCALE = {"ci": 1, "nightly": 50}[PROFILE]
_BASE = settings(
    derandomize=PROFILE == "ci",
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    print_blob=True,
)


def fuzz(examples: int) -> settings:
    """The profile's settings with ``examples`` examples (times 50 in the nightly profile)."""
    return settings(_BASE, max_examples=examples * SCALE)


ALLOWED = (TypeError, ValueError)


def attempt(function: Callable[..., Any], *args: Any, **kwargs: Any) -> tuple[Any, Any]:
    """Return ``(result, None)`` of the call, or ``(None, the exception)`` it raised."""
    try:
        return function(*args, **kwargs), None
    except Exception as error:
        return None, error


# -- the environment's arguments ------------------------------------------------------------------

SIGNATURE = inspect.signature(imitation_game_v0.raw_env.__init__)
ARGUMENTS = [name for name in SIGNATURE.parameters if name != "self"]

# Every mode of every choice argument (the env's own tuples: a new mode is fuzzed at once).
CHOICES: dict[str, tuple[Any, ...]] = {
    "noise_mode": imitation_game_v0.NOISE_MODES,
    "reward": imitation_game_v0.REWARDS,
    "pairing": imitation_game_v0.PAIRINGS,
    "render_mode": (None, "rgb_array"),
    "obs_type": imitation_game_v0.OBS_TYPES,
    "action_type": imitation_game_v0.ACTION_TYPES,
    "frame": (None, *imitation_game_v0.FRAMES),
    "layout": imitation_game_v0.LAYOUTS,
}
BOOLEANS = ("feedback", "calibrated")
SIZES = {
    "num_agents": (2, imitation_game_v0.MAX_NUM_AGENTS),
    "num_games": (1, None),
    "num_samples": (2, imitation_game_v0.MAX_NUM_SAMPLES),
    "max_cycles": (1, None),
    "intents": (0, imitation_game_v0.MAX_INTENTS),
    "similarity_horizon": (1, None),
    "discrimination_window": (1, imitation_game_v0.MAX_DISCRIMINATION_WINDOW),
}
OPTIONAL = ("max_cycles", "similarity_end")  # None is valid too
# The env's public property reading each argument back, where its name differs from the argument's.
READBACK = {"num_agents": "max_num_agents", "max_cycles": "cycle_limit"}
NOISES = ("execution_noise", "observation_noise", "similarity", "similarity_end")  # numbers >= 0


def test_the_harness_knows_every_argument():
    """A new constructor argument must be given a valid-value oracle here before it is fuzzed."""
    assert sorted(ARGUMENTS) == sorted([*CHOICES, *BOOLEANS, *SIZES, *NOISES])


junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**65), 2**65),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.sampled_from(["1", "true", "no", "relative", "verdict", "rgb_array", "fixed"]),
    st.lists(st.integers(0, 3), max_size=3),
    st.builds(np.int64, st.integers(-5, 5000)),
    st.builds(np.float32, st.floats(-1, 5, width=32)),
    st.builds(np.bool_, st.booleans()),
    st.just(np.array([1, 2])),
    st.just(object()),
)


def valid(name: str, value: Any) -> bool:
    """The spec of the env's arguments (module docstring), written independently of its checks."""
    integral = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if name in CHOICES:
        return (value is None or isinstance(value, str)) and any(
            value is choice or (isinstance(value, str) and value == choice)
            for choice in CHOICES[name]
        )
    if name in BOOLEANS:
        return isinstance(value, bool | np.bool_)
    if name in OPTIONAL and value is None:
        return True
    if name in SIZES:
        low, high = SIZES[name]
        return integral and low <= value and (high is None or value <= high)
    number = integral or (isinstance(value, float | np.floating))
    return bool(number and math.isfinite(value) and value >= 0)


@st.composite
def arguments(draw: Callable[..., Any]) -> dict[str, Any]:
    """Some constructor arguments: each left out, valid, or junk."""
    result = {}
    for name in ARGUMENTS:
        kind = draw(st.sampled_from(["absent", "absent", "valid", "junk"]))
        if kind == "junk":
            result[name] = draw(junk)
        elif kind == "valid":
            result[name] = draw(valid_value(name))
    return result


def valid_value(name: str) -> st.SearchStrategy[Any]:
    if name in CHOICES:
        return st.sampled_from(CHOICES[name])
    if name in BOOLEANS:
        return st.sampled_from([True, False, np.bool_(True), np.bool_(False)])
    if name in SIZES:
        low, high = SIZES[name]
        sizes = st.integers(low, high if high is not None else 10**6)
        return st.one_of(st.none(), sizes) if name in OPTIONAL else sizes
    numbers = st.floats(0.0, 1.0)
    return st.one_of(st.none(), numbers) if name in OPTIONAL else numbers


@fuzz(500)
@given(arguments(), st.booleans())
def test_the_constructor_accepts_exactly_the_valid_arguments(kwargs, parallel):
    bad = [name for name, value in kwargs.items() if not valid(name, value)]
    if not bad and kwargs.get("pairing", "random") == "fixed" and kwargs.get("num_agents", 2) != 2:
        bad = ["pairing", "num_agents"]
    frame = kwargs.get("frame")
    if not bad and frame is not None and kwargs.get("obs_type", "dict") != "flat":
        bad = ["frame"]  # the frame of the flat observation only
    if not bad and frame == "action" and not kwargs.get("calibrated", True):
        bad = ["frame", "calibrated"]
    shaping = [kwargs.get("similarity"), kwargs.get("similarity_end")]
    shaped = not bad and any(w is not None and float(w) != 0.0 for w in shaping)
    if shaped and kwargs.get("reward", "verdict") != "discrimination":
        bad = ["similarity", "reward"]  # a shaping of the discrimination reward only
    window = kwargs.get("discrimination_window", 32)
    if not bad and window != 32 and kwargs.get("reward", "verdict") != "discrimination":
        bad = ["discrimination_window", "reward"]  # the discrimination reward's window only
    make = imitation_game_v0.parallel_env if parallel else imitation_game_v0.raw_env
    env, error = attempt(make, **kwargs)
    if error is not None:
        assert isinstance(error, ALLOWED), repr(error)
        assert bad, f"valid arguments {kwargs} refused: {error}"
        assert any(name in str(error) for name in bad), (bad, str(error))
        return
    assert not bad, f"invalid {bad} accepted: {kwargs}"
    for name in [*BOOLEANS, *SIZES]:
        if kwargs.get(name) is not None:
            value = getattr(env, READBACK.get(name, name), None)
            if value is None:  # no property of its own: the env's settings
                value = getattr(env.config, name)
            assert type(value) is (bool if name in BOOLEANS else int)
            assert value == kwargs[name]
    assert env.possible_agents == [f"agent_{i}" for i in range(kwargs.get("num_agents", 2))]


# -- random call sequences -----------------------------------------------------------------------


@st.composite
def configs(draw: Callable[..., Any]) -> dict[str, Any]:
    """Small valid environments in every mode."""
    num_agents = draw(st.integers(2, 4))
    return {
        "num_agents": num_agents,
        "num_games": draw(st.integers(1, 3)),
        "num_samples": draw(st.integers(2, 8)),
        "feedback": draw(st.booleans()),
        "calibrated": draw(st.booleans()),
        "noise_mode": draw(st.sampled_from(CHOICES["noise_mode"])),
        "reward": draw(st.sampled_from(CHOICES["reward"])),
        "pairing": draw(st.sampled_from(CHOICES["pairing"])) if num_agents == 2 else "random",
        "execution_noise": draw(st.sampled_from([0.0, 0.05, 0.3])),
        "observation_noise": draw(st.sampled_from([0.0, 0.05, 0.3])),
        "render_mode": draw(st.sampled_from([None, None, None, "rgb_array"])),
        "layout": draw(st.sampled_from(CHOICES["layout"])),
    }


LOW, HIGH = (bound.astype(np.float64) for bound in imitation_game_v0.action_bounds())


def good_action(data: DataObject) -> Any:
    fractions = np.array(data.draw(st.lists(st.floats(0, 1), min_size=7, max_size=7)))
    action = (LOW + fractions * (HIGH - LOW)).astype(np.float32)
    return data.draw(st.sampled_from([action, action.astype(np.float64), action.tolist()]))


def bad_action(data: DataObject) -> Any:
    choice = data.draw(st.integers(0, 8))
    good = np.asarray(good_action(data), dtype=np.float32)
    component = data.draw(st.integers(0, 6))
    if choice == 0:
        good[component] = np.nan
        return good
    if choice == 1:
        good[component] = HIGH[component] + data.draw(st.floats(1e-3, 1e9))
        return good
    if choice == 2:
        good[component] = -np.inf
        return good
    return [None, "jump", good[:6], np.zeros((7, 1)), [[0.0] * 7] * 2, {"x": 1}][choice - 3]


def good_seed(data: DataObject) -> Any:
    seed = data.draw(st.integers(0, 2**32))
    return data.draw(st.sampled_from([seed, np.int64(seed), np.uint32(seed % 2**32)]))


def bad_seed(data: DataObject) -> Any:
    return data.draw(
        st.sampled_from([True, np.bool_(False), -1, np.int64(-5), 1.0, "7", [1], object()])
    )


def _body_streams(raw: Any) -> dict[str, Any]:
    """Each agent's body stream state; empty before the first reset (no bodies yet)."""
    states = {}
    for agent in raw.possible_agents:
        try:
            states[agent] = raw.body(agent).rng.bit_generator.state
        except ValueError:  # never reset: the env has no bodies
            return {}
    return states


def fingerprint(env: Any) -> str:
    """Everything a refused call must leave as it was (the raw env's and the game's state)."""
    raw = env.unwrapped
    return repr(
        (
            getattr(raw, "agents", None),
            getattr(raw, "agent_selection", None),
            getattr(raw, "cumulative_rewards", None),
            getattr(raw, "truncations", None),
            getattr(env, "has_reset", None),  # the AEC env's order check
            raw.phase,
            raw.games_played,
            raw.np_random.bit_generator.state,
            _body_streams(raw),
        )
    )


def in_space(env: Any, agent: str, observation: Any) -> bool:
    return env.observation_space(agent).contains(observation)


def check_observations_aec(env: Any) -> list[Any]:
    """Check the documented state of an AEC env after a successful call; return what it shows."""
    raw = env.unwrapped
    if not env.has_reset:
        return []
    agents = raw.agents
    assert agents == [a for a in raw.possible_agents if a in agents]  # a sublist, in order
    if agents and not any(raw.truncations.values()):
        assert agents == raw.possible_agents  # nobody leaves before the time limit
    shown = []
    for agent in agents:
        observation = env.observe(agent)
        assert in_space(env, agent, observation), (agent, observation)
        shown.append((agent, observation["phase"], observation["trajectory"].tobytes()))
    if agents:
        observation, reward, termination, *_ = env.last()
        assert in_space(env, raw.agent_selection, observation)
        assert termination is False
        assert np.isfinite(reward)
    return shown


def apply_aec(env: Any, data: DataObject, operations: int, seeded: list[bool]) -> list[Any]:
    """Run random calls on an AEC env; return the successful calls, their arguments, what they showed.

    ``seeded[0]`` says whether a seeded reset happened (before it, no reset without a seed: the
    twin of the determinism check would differ).
    """
    trace: list[Any] = []
    for _ in range(operations):
        operation = data.draw(
            st.sampled_from(
                [
                    "reset",
                    "reset_bad",
                    "step",
                    "step",
                    "step",
                    "step_bad",
                    "observe_bad",
                    "last",
                    "render",
                    "close",
                ]
            )
        )
        has_reset = env.has_reset
        dead = has_reset and env.agents and env.truncations[env.agent_selection]
        if operation == "reset":
            seed = good_seed(data) if not seeded[0] or data.draw(st.booleans()) else None
            arguments = (seed, data.draw(st.sampled_from([None, {}])))
        elif operation == "reset_bad":
            arguments = data.draw(
                st.sampled_from([(bad_seed(data), None), (0, data.draw(st.sampled_from(["x", 1])))])
            )
        elif operation == "step":
            arguments = None if dead else good_action(data)
        elif operation == "step_bad":
            arguments = imitation_game_v0.make_action() if dead else bad_action(data)
        elif operation == "observe_bad":
            arguments = data.draw(st.sampled_from(["agent_99", 0, None, ["agent_0"]]))
        else:
            arguments = None
        before = fingerprint(env)
        if operation == "observe_bad":
            _, error = attempt(env.observe, arguments)
        elif operation == "render":
            frame, error = attempt(env.render)
            assert frame is None or (frame.ndim == 3 and frame.dtype == np.uint8)
        else:
            _, error = attempt(call, env, operation, arguments)
        if error is not None:
            # PettingZoo's wrapper refuses calls before the first reset with its own errors
            order = not has_reset and isinstance(error, AssertionError | AttributeError)
            # once every agent is done, last() has no agent to report: it says to reset
            over = has_reset and not env.agents and operation == "last"
            order = order or (over and isinstance(error, RuntimeError) and "reset" in str(error))
            assert order or isinstance(error, ALLOWED), (operation, repr(error))
            assert order or operation.endswith("_bad"), f"valid {operation} refused: {error!r}"
            assert fingerprint(env) == before, f"refused {operation} changed the env"
            continue
        assert not operation.endswith("_bad") or (operation == "step_bad" and not env.agents), (
            f"{operation}({arguments!r}) was accepted"
        )
        if operation == "reset" and arguments[0] is not None:
            seeded[0] = True
        trace.append((operation, arguments, check_observations_aec(env)))
    return trace


def call(env: Any, operation: str, arguments: Any) -> None:
    if operation.startswith("reset"):
        env.reset(seed=arguments[0], options=arguments[1])
    elif operation.startswith("step"):
        env.step(arguments)
    elif operation == "last":
        env.last()
    elif operation == "render":
        env.render()
    elif operation == "close":
        env.close()


@fuzz(100)
@given(configs(), st.data())
def test_random_aec_call_sequences_keep_the_spec(config, data):
    env = imitation_game_v0.env(**config)
    seeded = [False]
    trace = apply_aec(env, data, data.draw(st.integers(1, 30)), seeded)
    if seeded[0]:  # the same calls on a twin show the same things
        twin = imitation_game_v0.env(**config)
        for operation, arguments, shown in trace:
            call(twin, operation, arguments)
            assert check_observations_aec(twin) == shown


def check_observations_parallel(env: Any, observations: dict[str, Any]) -> list[Any]:
    assert list(observations) == env.possible_agents  # every agent at every step
    shown = []
    for agent, observation in observations.items():
        assert in_space(env, agent, observation), (agent, observation)
        shown.append((agent, observation["phase"], observation["trajectory"].tobytes()))
    return shown


def bad_actions(env: Any, data: DataObject) -> Any:
    agents = env.possible_agents
    good = {agent: good_action(data) for agent in agents}
    choice = data.draw(st.integers(0, 5))
    if choice == 0:
        return [good[agent] for agent in agents]  # a list, not a dict
    if choice == 1:
        return data.draw(st.sampled_from([None, "agent_0", good[agents[0]], 3]))
    if choice == 2:
        return {agent: good[agent] for agent in agents[1:]}  # one missing
    if choice == 3:
        return {**good, "agent_99": good[agents[0]]}  # one unknown
    return {**good, data.draw(st.sampled_from(agents)): bad_action(data)}  # one bad action


@fuzz(80)
@given(configs(), st.data())
def test_random_parallel_call_sequences_keep_the_spec(config, data):
    env = imitation_game_v0.parallel_env(**config)
    trace: list[Any] = []
    seeded = False
    for _ in range(data.draw(st.integers(1, 30))):
        operation = data.draw(
            st.sampled_from(["reset", "reset_bad", "step", "step", "step", "step_bad", "render",
                             "close"])
        )  # fmt: skip
        running = bool(env.agents)
        if operation == "reset":
            arguments: Any = good_seed(data) if not seeded or data.draw(st.booleans()) else None
        elif operation == "reset_bad":
            arguments = bad_seed(data)
        elif operation == "step":
            arguments = {agent: good_action(data) for agent in env.possible_agents}
        elif operation == "step_bad":
            arguments = bad_actions(env, data)
        else:
            arguments = None
        before = fingerprint(env)
        if operation.startswith("reset"):
            result, error = attempt(env.reset, seed=arguments)
        elif operation.startswith("step"):
            result, error = attempt(env.step, arguments)
        else:
            result, error = attempt(getattr(env, operation))
        if error is not None:
            # stepping a finished (or never reset) episode is an order error, not an argument's
            order = not running and operation.startswith("step") and isinstance(error, RuntimeError)
            assert order or isinstance(error, ALLOWED), (operation, repr(error))
            assert order or operation.endswith("_bad"), f"valid {operation} refused: {error!r}"
            assert fingerprint(env) == before, f"refused {operation} changed the env"
            continue
        assert not operation.endswith("_bad"), f"{operation}({arguments!r}) was accepted"
        shown: list[Any] = []
        if operation == "reset":
            seeded = seeded or arguments is not None
            assert env.agents == env.possible_agents
            shown = check_observations_parallel(env, result[0])
        elif operation == "step":
            observations, rewards, terminations, truncations, _ = result
            shown = check_observations_parallel(env, observations)
            assert not any(terminations.values())
            assert len(set(truncations.values())) == 1  # all agents end together
            assert env.agents == ([] if any(truncations.values()) else env.possible_agents)
            assert all(np.isfinite(reward) for reward in rewards.values())
            shown.append(sorted(rewards.items()))
        trace.append((operation, arguments, shown))
    if seeded:  # the same calls on a twin show the same things
        twin = imitation_game_v0.parallel_env(**config)
        for operation, arguments, shown in trace:
            if operation == "reset":
                again = check_observations_parallel(twin, twin.reset(seed=arguments)[0])
            elif operation == "step":
                observations, rewards, *_ = twin.step(arguments)
                again = [*check_observations_parallel(twin, observations), sorted(rewards.items())]
            else:
                getattr(twin, operation)()
                again = []
            assert again == shown


# -- run records -------------------------------------------------------------------------------

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats() | st.text(max_size=6),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=12,
)
# The reproduction's row columns, from its documentation (baselines.reproduction.runs.ROW_SCHEMA),
# written out again here: (type, low, high, may be null).
COLUMNS = {
    "experiment": (str, None, None, False),
    "run": (int, 0, None, False),
    "seed": (int, 0, None, False),
    "block": (int, 0, None, False),
    "games": (int, 1, None, False),
    "success": (float, 0.0, 1.0, False),
    "categories": (float, 0.0, None, False),
    "distance": (float, 0.0, None, False),
    "cv": (float, 0.0, None, True),
    "ecv": (float, 0.0, None, True),
}


def good_row(block: int) -> dict[str, Any]:
    return {
        "experiment": "fig2", "run": 0, "seed": 3, "block": block, "games": 100 * (block + 1),
        "success": 0.5, "categories": 2.0, "distance": 0.25, "cv": None, "ecv": 0.5,
    }  # fmt: skip


def good_record(key: str) -> dict[str, Any]:
    return {
        "format": 1, "key": key, "seed": 0, "run_seed": 12, "parameters": {"experiment": "fig2"},
        "rows": [good_row(0), good_row(1)],
    }  # fmt: skip


def cell_ok(value: Any, kind: type, low: Any, high: Any, nullable: bool) -> bool:
    if value is None:
        return nullable
    if isinstance(value, bool):
        return False
    if kind is float:
        if not isinstance(value, int | float) or not math.isfinite(value):
            return False
    elif not isinstance(value, kind):
        return False
    return (low is None or value >= low) and (high is None or value <= high)


def really_valid(data: Any, key: str) -> bool:
    """The documented record format (baselines.sweep.store), checked independently."""
    if not isinstance(data, dict) or not {"key", "seed", "run_seed", "parameters", "rows"} <= set(
        data
    ):
        return False
    if data["key"] != key or not isinstance(data["parameters"], dict):
        return False
    if not all(cell_ok(data[name], int, 0, None, False) for name in ("seed", "run_seed")):
        return False
    rows = data["rows"]
    if not isinstance(rows, list) or not rows or not all(isinstance(row, dict) for row in rows):
        return False
    if any(set(row) != set(rows[0]) for row in rows):
        return False
    for row in rows:
        for value in row.values():
            if isinstance(value, list | dict) or (
                isinstance(value, float) and not math.isfinite(value)
            ):
                return False
        if not all(name in row and cell_ok(row[name], *spec) for name, spec in COLUMNS.items()):
            return False
    return True


@st.composite
def record_files(draw: Callable[..., Any], key: str) -> bytes:
    """The bytes of a record file: random bytes, random JSON, a good record, or one changed."""
    kind = draw(st.sampled_from(["bytes", "json", "good", "changed", "changed", "changed"]))
    if kind == "bytes":
        return draw(st.binary(max_size=64))
    if kind == "json":
        return json.dumps(draw(json_values)).encode()
    data = good_record(key)
    if kind == "changed":
        value = draw(json_values)
        where = draw(st.sampled_from(["top", "row", "rows"]))
        if where == "top":
            data[draw(st.sampled_from([*data, "extra"]))] = value
        elif where == "row":
            row = data["rows"][draw(st.integers(0, 1))]
            row[draw(st.sampled_from([*row, "extra"]))] = value
        else:
            data["rows"] = draw(st.sampled_from([[], [value], [*data["rows"], value]]))
    return json.dumps(data).encode()


@contextlib.contextmanager
def quiet_directory() -> Iterator[Path]:
    with tempfile.TemporaryDirectory() as name, warnings_ignored():
        yield Path(name)


@contextlib.contextmanager
def warnings_ignored() -> Iterator[None]:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", store.InvalidRecordWarning)
        yield


@fuzz(150)
@given(st.data(), st.integers(1, 5))
def test_the_store_never_counts_an_invalid_record_and_loses_no_file(data, count):
    keys = [f"run{i}" for i in range(count)]
    files = {key: data.draw(record_files(key)) for key in keys}
    with quiet_directory() as directory:
        runs = directory / "runs"
        runs.mkdir()
        for key, content in files.items():
            (runs / f"{key}.json").write_bytes(content)
        expected = set()
        for key, content in files.items():
            try:
                parsed = json.loads(content.decode("utf-8"))
            except ValueError:
                continue
            if really_valid(parsed, key):
                expected.add(key)
        run_store = RunStore(directory, ROW_SCHEMA)
        assert {record["key"] for record in run_store.records()} == expected
        assert run_store.finished() == expected
        with run_store.lock():
            temporary, moved = run_store.clean()
        assert (temporary, moved) == (0, count - len(expected))
        kept = {path.stem: path.read_bytes() for path in runs.glob("*.json")}
        aside = {path.stem: path.read_bytes() for path in (directory / "invalid").glob("*.json")}
        assert set(kept) == expected
        assert {**kept, **aside} == files  # moved, byte for byte, never deleted


# -- the command line --------------------------------------------------------------------------

TOKENS = [
    "reproduce", "sweep", "sweep-report", "--out", "OUT", "FILE", "", "/proc/none/x", "SPEC",
    "BADSPEC", "DIR", "--seeds", "2", "0-3", "x", "-1", "1,1", "--set", "experiment=fig2",
    "games=100", "num_agents=100000", "num_samples=1", "noise=abc", "noise_mode=loud", "colour=red",
    "feedback=maybe", "--grid", "execution_noise=0,0.1", "noise=", "num_agents=2,2", "--jobs", "0", "3",
    "--backend", "ray", "local", "serial", "lisp", "--address", "127.0.0.1:1", "--dry-run",
    "--no-progress", "--no-figures", "--quick", "--runs", "--games", "--experiments", "fig2,fig9",
    "fig4", "--seed", "--x", "--hue", "--metric", "success", "noise", "--name", "--help", "=",
    "fig6-readings", "repertoire-map", "--experiment", "--at", "--gif", "--every", "100", "500",
]  # fmt: skip
OUTCOMES = [
    None,
    ValueError("a bad value"),
    RuntimeError("2 of 4 runs failed"),
    OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "runs/x.json"),
    SweepLocked("another sweep is writing into this directory"),
    KeyboardInterrupt(),
    ZeroDivisionError("a bug"),
]


@contextlib.contextmanager
def inside(directory: Path) -> Iterator[None]:
    previous = os.getcwd()
    os.chdir(directory)
    try:
        yield
    finally:
        os.chdir(previous)


@fuzz(300)
@given(st.lists(st.sampled_from(TOKENS), max_size=12), st.sampled_from(OUTCOMES))
def test_the_cli_never_prints_a_traceback(tokens, outcome):
    from unittest import mock

    from baselines.sweep.backends import SweepSummary

    def played(*args: Any, **kwargs: Any) -> Any:
        """Stands in for the runs (the fuzz is about the command line, not about playing)."""
        if outcome is not None:
            raise outcome
        return SweepSummary(total=1, skipped=1) if "rows" in kwargs else {"experiments": {}}

    with tempfile.TemporaryDirectory() as name, inside(Path(name)):
        Path("FILE").write_text("a file")
        Path("SPEC").write_text('[sweep]\nseeds = 2\n[fixed]\nexperiment = "fig2"\ngames = 100\n')
        Path("BADSPEC").write_text("[sweep\nseeds = = 2")
        Path("DIR").mkdir()
        stdout, stderr = io.StringIO(), io.StringIO()
        with (
            mock.patch.object(cli, "reproduce", played),
            mock.patch.object(cli, "run_sweep", played),
            mock.patch.object(cli, "record", played),  # repertoire-map's game
            contextlib.redirect_stdout(stdout),
            contextlib.redirect_stderr(stderr),
        ):
            try:
                status = cli.main(tokens)
            except SystemExit as exit_:  # --help
                status = exit_.code
                assert "--help" in tokens
                assert status == 0
    err = stderr.getvalue()
    assert "Traceback" not in err, err
    assert status in (0, 1, 2, 130), status
    lines = err.splitlines()
    if status == 0:
        assert not any("error:" in line for line in lines), err
    else:
        assert len(lines) == 1, err
        assert lines[0].startswith("imitation-game")
        assert ("error:" in lines[0]) or ("interrupted" in lines[0] and status == 130)


# -- sweep directories and specs as untrusted input ----------------------------------------------

# Names a record or a spec may carry: plain ones, ones that try to leave the directory, control
# characters, markdown and non-ASCII text.
NAMES = st.one_of(
    st.sampled_from(
        ["noise", "shift_rate", "/../../ESCAPED", "..", "a/b", "x\x00y", "|<b>", "é∂", ".hidden"]
    ),
    st.text(max_size=12),
)
PARAMETER_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**20), 10**20), st.floats(), st.text(max_size=8)
)


@st.composite
def sweep_directory_files(draw: Callable[..., Any]) -> dict[str, bytes]:
    """The files of a sweep directory's runs/: valid records whose parameter and column names are
    crafted (so that they reach the report's tables and file names), and broken ones beside them."""
    from baselines.reproduction.runs import default_schema
    from baselines.sweep.spec import record_key

    key_of = functools.partial(record_key, defaults=default_schema().defaults())
    parameter, column = draw(NAMES), draw(NAMES)
    files: dict[str, bytes] = {}
    for index in range(draw(st.integers(2, 4))):
        record = good_record("")
        record["parameters"] = {"experiment": "fig6"}
        if draw(st.booleans()):  # a run without it is one fig6-readings can read
            record["parameters"][parameter] = draw(PARAMETER_VALUES)
        record["resolved"] = None
        for row in record["rows"]:
            row["experiment"] = "fig6"
            row[column] = draw(st.sampled_from([0.5, 1.5, "|<b>|", None]))
        broken = draw(st.sampled_from([None, None, None, "key", "resolved", "deep"]))
        if broken == "resolved":
            record["resolved"] = draw(st.sampled_from(["oops", [1], 3]))
        record["key"] = f"run{index}"
        if broken != "key":
            with contextlib.suppress(ValueError):  # NaN or inf: no key of the sweep's
                record["key"] = key_of(record)
        text = json.dumps(record)
        if broken == "deep":  # past the JSON parser's recursion limit
            text = text[:-1] + ', "deep": ' + "[" * 2000 + "]" * 2000 + "}"
        files[f"{record['key']}.json"] = text.encode()
    return files


def snapshot(root: Path, leave_out: Path) -> dict[str, bytes]:
    """Every file under ``root`` but those under ``leave_out``, by relative path, with its bytes."""
    return {
        str(path.relative_to(root)): path.read_bytes() if path.is_file() else b"<dir>"
        for path in sorted(root.rglob("*"))
        if leave_out not in path.parents and path != leave_out
    }


def is_utf8(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:  # a lone surrogate: no text a file can hold
        return False
    return True


def one_line_or_success(status: int, err: str) -> None:
    assert "Traceback" not in err, err
    if status != 0:
        assert status == 2, err
        assert len(err.splitlines()) == 1, err


@fuzz(25)
@given(
    sweep_directory_files(),
    st.sampled_from(["sweep-report", "fig6-readings"]),
    st.sampled_from([None, "success_final", "categories_overall", "/../../ESCAPED", "a/b_final"]),
)
def test_crafted_sweep_directories_write_only_into_out(files, command, metric):
    with tempfile.TemporaryDirectory() as name, warnings_ignored():
        root = Path(name)
        sweep, out = root / "sweep", root / "out"
        (sweep / "runs").mkdir(parents=True)
        (root / "victim.txt").write_text("untouched")
        for file_name, content in files.items():
            path = sweep / "runs" / file_name
            if path.parent != sweep / "runs":
                continue  # a key with a slash is no file name of runs/: the store's own check
            with contextlib.suppress(OSError, ValueError):  # NUL, too long: no such file
                path.write_bytes(content)
        (sweep / "report").mkdir()
        (sweep / "report" / "summary.md").symlink_to(root / "victim.txt")
        before = snapshot(root, out)
        argv = [command, str(sweep), "--out", str(out)]
        if command == "sweep-report" and metric is not None:
            argv += ["--metric", metric]
        stderr = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
            status = cli.main(argv)
        one_line_or_success(status, stderr.getvalue())
        after = snapshot(root, out)
        # The store may move invalid records aside into the sweep's invalid/; nothing else changes.
        moved = {path for path in set(before) ^ set(after) if path.startswith("sweep/")}
        assert all(
            path.startswith(("sweep/runs/", "sweep/invalid")) or path == "sweep/.lock"
            for path in moved
        ), moved
        assert (root / "victim.txt").read_text() == "untouched"
        assert {p: b for p, b in after.items() if not p.startswith("sweep/")} == {
            p: b for p, b in before.items() if not p.startswith("sweep/")
        }
        if out.exists():
            for path in out.rglob("*"):
                assert path.resolve().is_relative_to(out.resolve()), path


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string (json's escapes are TOML's, DEL aside)."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007F")


TOML_VALUES = st.one_of(
    st.integers(-(10**13), 10**13).map(str),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.text(st.characters(exclude_categories=["Cs"]), max_size=8).map(toml_string),
    st.sampled_from(["true", "[]", "[1, 2]", '["fig2", "fig6"]', "{ a = 1 }", "nan", "inf"]),
)


@st.composite
def spec_texts(draw: Callable[..., Any]) -> str:
    """A TOML spec: the tables with random fields, names and values (often on top of a valid
    spec, so that the values reach the checks), or text that is no TOML."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.text(max_size=40))
    tables: dict[str, dict[str, str]] = {"sweep": {}, "fixed": {}, "grid": {}}
    if draw(st.integers(0, 3)):
        tables["sweep"]["seeds"] = draw(st.sampled_from(["2", "1000000000000", "[1, 1]", "0"]))
        tables["fixed"]["experiment"] = '"fig2"'
    parameters = ["experiment", "games", "noise", "num_agents", "shift_rate", "feedback"]
    for _ in range(draw(st.integers(0, 4))):
        table = draw(st.sampled_from(["sweep", "fixed", "grid"] * 4 + ["other"]))
        fields = ["seeds", "name", "description"] if table == "sweep" else parameters
        field = draw(st.one_of(st.sampled_from(fields), NAMES.filter(is_utf8)))
        value = draw(TOML_VALUES)
        if table == "grid" and draw(st.booleans()):
            value = f"[{value}, {draw(TOML_VALUES)}]"
        tables.setdefault(table, {})[field] = value
    return "".join(
        f"[{table}]\n" + "".join(f"{toml_string(k)} = {v}\n" for k, v in fields_.items())
        for table, fields_ in tables.items()
    )


@fuzz(60)
@given(spec_texts())
def test_random_specs_are_refused_in_one_line_and_write_nothing(text):
    with tempfile.TemporaryDirectory() as name:
        root = Path(name)
        (root / "spec.toml").write_text(text, encoding="utf-8")
        before = snapshot(root, root / "out")
        stderr = io.StringIO()
        argv = ["sweep", str(root / "spec.toml"), "--out", str(root / "out"), "--dry-run"]
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
            status = cli.main(argv)
        one_line_or_success(status, stderr.getvalue())
        assert snapshot(root, root / "out") == before
        assert not (root / "out").exists()
