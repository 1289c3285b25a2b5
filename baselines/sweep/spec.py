"""A sweep spec: which runs to play (a grid of parameter values times seeds), checked before any runs.

A sweep plays *runs* (one run = one experiment of :mod:`baselines.reproduction.experiments` played
once, with one parameter set and one seed) over every combination of the grid's values, with
every seed. The spec is a TOML file::

    [sweep]
    name = "noise"                 # optional: a label for the report
    seeds = 10                     # 10 = seeds 0..9; or a list [0, 3, 7]; or {start = 100, count = 10}

    [fixed]                        # one value in every run
    experiment = "fig2"
    num_games = 3000

    [grid]                         # every combination of these values, with every seed
    execution_noise = [0.0, 0.05, 0.1, 0.2, 0.3]
    shift_rate = [0.1, 0.2]

    [tie]                          # optional: a parameter that takes another's value in every run
    observation_noise = "execution_noise"

or the same from command-line flags (:func:`spec_from_flags`: ``--seeds``, ``--set NAME=VALUE``,
``--grid NAME=V1,V2``), which also override a file's entries.

Known parameters
----------------
The names a spec may set are not listed here: they are introspected (:func:`parameters_from_callable`,
:func:`parameters_from_dataclass`), with their types and defaults, from what the run function takes
(for the default one, :mod:`baselines.reproduction.runs`: the experiment's fields,
:class:`~baselines.agents.parameters.GameParameters`' fields and ``run_once``'s keywords, checked against
the environment's arguments). That is the :class:`Schema`. Types: ``int`` (not a bool), ``float``
(an int is accepted and stored as a float, so ``0`` and ``0.0`` name the same run), ``bool``,
``str``, or a fixed set of choices (a ``Literal`` annotation). A *required* parameter
(``experiment``) must be set in ``[fixed]`` or ``[grid]``.

Ties
----
``[tie]`` maps a parameter to the fixed or grid parameter whose value it takes in every run (of the
same type; not itself fixed, in the grid or tied to a tied one): one axis that moves two settings
together, as the paper's one "noise" moves the execution and the observation noise.

Validation
----------
:func:`load_spec` and :func:`spec_from_flags` raise :class:`SpecError` (a ``ValueError``) naming the
field, before anything runs, for: an unknown table or key, an unknown parameter (with the closest
known names), a value of the wrong type or outside its choices, a grid entry that is not a non-empty
list of distinct values, a parameter both fixed and in the grid, a required parameter missing, an
environment argument the run function does not expose (with the reason), bad seeds (not non-negative integers
below 2**63, duplicates, none at all), a spec larger than its caps (more than :data:`MAX_SEEDS`
seeds, more than :data:`MAX_GRID_VALUES` values for one parameter, more than :data:`MAX_RUNS`
runs in all: refused before anything is expanded), and, through the schema's ``check`` callable,
a value the run function itself refuses (e.g. ``GameParameters.shift_rate`` outside (0, 1]).
``check`` is called once per distinct value of the grid, not once per grid point: with the fixed
parameters and the first value of every other grid parameter (a combination of values that is
refused only jointly fails its runs, recorded in ``failed/``).

Runs and their keys
-------------------
:meth:`SweepSpec.runs` expands the grid (in the order the grid's names are given, last name fastest)
times the seeds. A run's *key* is a stable hash (SHA-256 of canonical JSON) of its parameters and
seed; parameters set to their schema default are left out of the key, so spelling out a default does
not make a new run, and so are the schema's ``unkeyed`` parameters, which change how fast a run goes
and never what it computes (a training's ``num_threads``): its key, its seed and its stored record
are the same whatever their value. The seed the run function receives (``run_seed``) is derived from the key
(:func:`key_seed`), never from a position in a queue, so results depend neither on the backend nor
on the number of workers.
A stored record is checked against its key when it is read (:meth:`SweepSpec.record_key`,
:func:`record_key`): a record whose parameters were edited by hand no longer matches and is
played again.
The key holds neither the package version nor the defaults: a run stored by an older version of the
code is reused (its record says which version played it); sweep into a new directory to replay.

Renamed parameters
------------------
A schema's ``renamed`` maps a parameter's earlier name to the names it became (one, or several set
to the same value). A key hashes the parameters under their earlier names wherever all the names an
earlier one became hold one value (:func:`key_names`), so a renamed parameter keeps its runs' keys
and derived seeds; a stored record's parameters are read under today's names (:func:`upgrade`), and
a spec that gives an earlier name is told the new one.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import difflib
import hashlib
import inspect
import itertools
import json
import math
import types
import typing
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser, from PyPI
    import tomli as tomllib  # type: ignore[no-redef]

from imitation_env.checks import boolean, integer, is_integer, is_number

__all__ = [
    "MAX_GRID_VALUES",
    "MAX_RUNS",
    "MAX_SEED",
    "MAX_SEEDS",
    "Parameter",
    "Run",
    "Schema",
    "SpecError",
    "SweepSpec",
    "build_spec",
    "flag_overrides",
    "key_names",
    "key_seed",
    "load_spec",
    "parameters_from_callable",
    "parameters_from_dataclass",
    "parse_assignments",
    "parse_value",
    "record_key",
    "run_key",
    "spec_from_flags",
    "upgrade",
]

MAX_SEED = 2**63  # spec seeds are below this (numpy and gymnasium take any such integer)
MAX_SEEDS = 100_000
"""The most seeds a spec may give (a count, a range or a list)."""
MAX_GRID_VALUES = 10_000
"""The most values one grid parameter may take."""
MAX_RUNS = 1_000_000
"""The most runs (grid points times seeds) a spec may make."""
RUN_SEED_BOUND = (
    2**32
)  # derived seeds are below this: every seeding API takes them, even RandomState
_SWEEP_KEYS = ("name", "seeds", "description")
_TABLES = ("sweep", "fixed", "grid", "tie")


class SpecError(ValueError):
    """A sweep spec that cannot run; the message names the field (e.g. ``grid.noise``)."""


@dataclass(frozen=True)
class Parameter:
    """One parameter a spec may set: its type, its default (``inspect.Parameter.empty`` if none)."""

    name: str
    kind: type  # int, float, bool or str
    default: Any = inspect.Parameter.empty
    choices: tuple[Any, ...] | None = None
    source: str = ""  # where it was introspected from, for messages
    required: bool = False  # a spec must set it (in [fixed] or [grid])

    def coerce(self, value: Any, where: str) -> Any:
        """Return ``value`` checked and normalised to this parameter's type; SpecError naming ``where``."""
        if self.kind is bool:
            ok = _is_boolean(value)
            value = bool(value) if ok else value
        elif self.kind is int:
            ok = is_integer(value)
        elif self.kind is float:
            ok = is_number(value)
            if ok and not math.isfinite(value):
                raise SpecError(f"{where}: must be a finite number, got {value!r}")
            value = float(value) if ok else value
        else:
            ok = isinstance(value, self.kind)
        if not ok:
            raise SpecError(
                f"{where}: {self.name} must be of type {self.kind.__name__}, "
                f"got {type(value).__name__} {value!r}"
            )
        if self.choices is not None and value not in self.choices:
            raise SpecError(
                f"{where}: {self.name} must be one of {list(self.choices)}, got {value!r}"
            )
        return value


def _is_boolean(value: Any) -> bool:
    try:
        boolean("value", value)
    except TypeError:
        return False
    return True


Checker = Callable[[Mapping[str, Any]], None]
Resolver = Callable[[Mapping[str, Any]], dict[str, Any]]
Renamed = Mapping[str, tuple[str, ...]]
"""A parameter's earlier name -> the names it became (module docstring, "Renamed parameters")."""


@dataclass(frozen=True)
class Schema:
    """What a spec may set: the parameters, a per-point check, and hints for names it may not.

    ``check(parameters)`` raises ValueError for a grid point the run function would refuse;
    ``hints`` maps a name that is not a parameter (e.g. an environment argument the run function
    sets from another parameter) to the explanation an unknown-parameter error gives;
    ``resolve(parameters)`` returns every value a run uses, defaults included (stored with the run,
    so that a report compares runs whatever their specs spelt out); ``renamed``: the parameters'
    earlier names (:data:`Renamed`); ``unkeyed``: the parameters left out of a run's key (the
    module docstring).
    """

    parameters: Mapping[str, Parameter]
    check: Checker | None = None
    hints: Mapping[str, str] = field(default_factory=dict)
    resolve: Resolver | None = None  # a run's parameters -> every value the run uses
    renamed: Renamed = field(default_factory=dict)
    unkeyed: frozenset[str] = frozenset()

    def defaults(self) -> dict[str, Any]:
        """Return the parameters' defaults, normalised to their types (those that have one)."""
        result = {}
        for name, parameter in self.parameters.items():
            if parameter.default is not inspect.Parameter.empty:
                # a default outside the spec types (None): no value equals it
                with contextlib.suppress(SpecError):
                    result[name] = parameter.coerce(parameter.default, name)
        return result


def _kind_of(annotation: Any, default: Any) -> tuple[type | None, tuple[Any, ...] | None]:
    """Return (type, choices) for an annotation; None when it is not a plain spec type."""
    if typing.get_origin(annotation) is Literal:
        choices = typing.get_args(annotation)
        kinds = {type(choice) for choice in choices}
        return (kinds.pop() if len(kinds) == 1 else None), choices
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        # "X | None": TOML has no null, so a spec can only give the X
        options = [arg for arg in typing.get_args(annotation) if arg is not type(None)]
        if len(options) == 1:
            return _kind_of(options[0], default)
        return None, None
    if annotation in (int, float, bool, str):
        return annotation, None
    if default is not inspect.Parameter.empty and type(default) in (int, float, bool, str):
        return type(default), None
    return None, None


def parameters_from_callable(
    function: Callable[..., Any], source: str, exclude: Iterable[str] = ()
) -> dict[str, Parameter]:
    """Return the spec parameters a callable's keyword arguments define (types from its hints).

    Arguments in ``exclude``, ``*args``/``**kwargs`` and arguments whose type is not a plain spec
    type (int, float, bool, str, a Literal of those, or one of those or None) are left out.
    """
    signature = inspect.signature(function)
    try:
        hints = typing.get_type_hints(function)
    except Exception:  # unresolvable hints: fall back to the defaults' types
        hints = {}
    excluded = set(exclude)
    result: dict[str, Parameter] = {}
    for name, parameter in signature.parameters.items():
        if name in excluded or name == "self":
            continue
        if parameter.kind in (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD):
            continue
        kind, choices = _kind_of(hints.get(name, parameter.annotation), parameter.default)
        if kind is not None:
            result[name] = Parameter(name, kind, parameter.default, choices, source)
    return result


def parameters_from_dataclass(cls: type, source: str) -> dict[str, Parameter]:
    """Return the spec parameters a dataclass's fields define (types from its hints, defaults)."""
    hints = typing.get_type_hints(cls)
    result: dict[str, Parameter] = {}
    for item in dataclasses.fields(cls):
        default = item.default
        if default is dataclasses.MISSING:
            default = inspect.Parameter.empty
        kind, choices = _kind_of(hints.get(item.name), default)
        if kind is not None:
            result[item.name] = Parameter(item.name, kind, default, choices, source)
    return result


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def run_key(parameters: Mapping[str, Any], seed: int) -> str:
    """Return a run's key: 24 hex digits of SHA-256 over its canonical parameters and seed."""
    text = _canonical({"parameters": dict(parameters), "seed": int(seed)})
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _explicit(
    parameters: Mapping[str, Any], defaults: Mapping[str, Any], unkeyed: frozenset[str]
) -> dict[str, Any]:
    """Return the parameters a run's key holds: those not set to their default, nor unkeyed."""
    return {
        name: value
        for name, value in sorted(parameters.items())
        if name not in unkeyed and not (name in defaults and _same(defaults[name], value))
    }


def upgrade(parameters: Mapping[str, Any], renamed: Renamed) -> dict[str, Any]:
    """Return ``parameters`` under today's names: an earlier name's value given to each name it
    became (a today's name already present keeps its value)."""
    result = {name: value for name, value in parameters.items() if name not in renamed}
    for old, new in renamed.items():
        if old in parameters:
            for name in new:
                result.setdefault(name, parameters[old])
    return result


def key_names(explicit: Mapping[str, Any], renamed: Renamed) -> dict[str, Any]:
    """Return the parameters a run's key hashes: ``explicit`` with the names an earlier name became
    put back under it wherever all of them are present with one value."""
    result = dict(explicit)
    for old, new in renamed.items():
        if all(name in result for name in new):
            first = result[new[0]]
            if all(_same(first, result[name]) for name in new[1:]):
                for name in new:
                    del result[name]
                result[old] = first
    return dict(sorted(result.items()))


def record_key(
    record: Mapping[str, Any],
    defaults: Mapping[str, Any],
    renamed: Renamed | None = None,
    unkeyed: frozenset[str] = frozenset(),
) -> str:
    """Return the key a sweep's run record's ``parameters`` and ``seed`` give (``defaults``: the
    schema's, :meth:`Schema.defaults`; ``renamed``: its :data:`Renamed`, for records stored under
    earlier names; ``unkeyed``: its :attr:`Schema.unkeyed`); a store checks every record against
    it on read."""
    table = renamed or {}
    explicit = _explicit(upgrade(record["parameters"], table), defaults, unkeyed)
    return run_key(key_names(explicit, table), record["seed"])


def key_seed(key: str) -> int:
    """Return the seed a run's function receives, derived from its key (below 2**32)."""
    digest = hashlib.sha256(f"run-seed:{key}".encode()).digest()
    return int.from_bytes(digest[:8], "big") % RUN_SEED_BOUND


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its parameters (explicit, normalised), spec seed, key and derived seed."""

    parameters: dict[str, Any]
    seed: int
    key: str
    run_seed: int
    point: tuple[tuple[str, Any], ...]  # the grid point, in grid order (for progress and reports)
    resolved: dict[str, Any] | None = None  # every value the run uses (Schema.resolve), if known


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: fixed parameters, a grid (name -> distinct values), ties, seeds."""

    fixed: dict[str, Any]
    grid: dict[str, list[Any]]
    seeds: list[int]
    name: str = "sweep"
    description: str = ""
    defaults: dict[str, Any] = field(default_factory=dict)  # schema defaults, for the keys
    resolve: Resolver | None = field(default=None, compare=False, repr=False)
    tie: dict[str, str] = field(default_factory=dict)  # parameter -> the one whose value it takes
    renamed: Renamed = field(default_factory=dict)  # the schema's, for the keys
    unkeyed: frozenset[str] = frozenset()  # the schema's, left out of the keys

    def points(self) -> list[dict[str, Any]]:
        """Return every grid point (name -> value), last grid name varying fastest."""
        names = list(self.grid)
        return [
            dict(zip(names, values, strict=True))
            for values in itertools.product(*self.grid.values())
        ]

    def runs(self) -> list[Run]:
        """Return every run: each grid point with each seed (point-major order)."""
        result = []
        for point in self.points():
            merged = _tied({**self.fixed, **point}, self.tie)
            explicit = key_names(_explicit(merged, self.defaults, self.unkeyed), self.renamed)
            resolved = None if self.resolve is None else self.resolve(merged)
            for seed in self.seeds:
                key = run_key(explicit, seed)
                result.append(Run(merged, seed, key, key_seed(key), tuple(point.items()), resolved))
        return result

    def record_key(self, record: Mapping[str, Any]) -> str:
        """Return the key a stored record of this spec's runs must have (:func:`record_key`)."""
        return record_key(record, self.defaults, self.renamed, self.unkeyed)

    def to_dict(self) -> dict[str, Any]:
        """Return the spec as plain data (what a sweep directory's ``sweep.json`` holds)."""
        return {
            "name": self.name,
            "description": self.description,
            "seeds": list(self.seeds),
            "fixed": dict(self.fixed),
            "grid": {name: list(values) for name, values in self.grid.items()},
            "tie": dict(self.tie),
        }


def _tied(parameters: dict[str, Any], tie: Mapping[str, str]) -> dict[str, Any]:
    """Return ``parameters`` with each tied parameter set to its source's value."""
    for name, source in tie.items():
        parameters[name] = parameters[source]
    return parameters


def _same(a: Any, b: Any) -> bool:
    return type(a) is type(b) and a == b  # True == 1, but a bool is no int here


def _unknown(name: str, schema: Schema, where: str) -> SpecError:
    known = schema.parameters
    if name in schema.hints:
        return SpecError(f"{where}: {name!r} cannot be set by a sweep: {schema.hints[name]}")
    close = difflib.get_close_matches(name, list(known), n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    return SpecError(
        f"{where}: unknown parameter {name!r}{hint}; known parameters: {', '.join(sorted(known))}"
    )


def _seeds(value: Any, where: str = "sweep.seeds") -> list[int]:
    def one(seed: Any, at: str) -> int:
        try:
            return integer("a seed", seed, 0, MAX_SEED - 1)
        except (TypeError, ValueError) as error:
            raise SpecError(f"{at}: {error}") from None

    def count_of(count: Any, at: str) -> int:
        try:
            return integer("a number of seeds", count, 1, MAX_SEEDS)
        except (TypeError, ValueError) as error:
            raise SpecError(f"{at}: {error} (MAX_SEEDS)") from None

    if isinstance(value, Mapping):
        unknown = set(value) - {"start", "count"}
        if unknown or "count" not in value:
            raise SpecError(
                f"{where}: a seed range is {{start = S, count = N}}, got keys {sorted(value)}"
            )
        start = one(value.get("start", 0), f"{where}.start")
        count = count_of(value["count"], f"{where}.count")
        one(start + count - 1, f"{where}.count")  # the last seed, before making the list
        return list(range(start, start + count))
    if is_integer(value):
        return list(range(count_of(value, where)))
    if isinstance(value, list):
        if not value:
            raise SpecError(f"{where}: the list of seeds is empty")
        if len(value) > MAX_SEEDS:
            raise SpecError(f"{where}: {len(value)} seeds, more than MAX_SEEDS ({MAX_SEEDS})")
        seeds = [one(seed, f"{where}[{i}]") for i, seed in enumerate(value)]
        duplicates = sorted(seed for seed, n in collections.Counter(seeds).items() if n > 1)
        if duplicates:
            raise SpecError(f"{where}: duplicate seeds {duplicates}")
        return seeds
    raise SpecError(
        f"{where}: seeds are a count (10), a list ([0, 1, 2]) or a range ({{start = 0, count = 10}}), "
        f"got {type(value).__name__} {value!r}"
    )


def build_spec(data: Mapping[str, Any], schema: Schema, origin: str = "spec") -> SweepSpec:
    """Return the validated :class:`SweepSpec` of parsed TOML-like data; SpecError naming the field.

    The schema's ``check``, called once per grid point with its merged parameters, raises
    ValueError for values the run function refuses; its message is prefixed with the grid point.
    """
    sweep, fixed_in, grid_in, tie_in = _tables(data, origin)
    seeds, name, description = _sweep_table(sweep)
    fixed = _fixed_table(fixed_in, schema)
    grid = {key: _grid_values(key, values, schema, fixed) for key, values in grid_in.items()}
    tie = _tie_table(tie_in, schema, fixed, grid)
    _check_complete(schema, fixed, grid, seeds, tie)
    spec = SweepSpec(
        fixed, grid, seeds, name, description, schema.defaults(), schema.resolve, tie,
        schema.renamed, schema.unkeyed,
    )  # fmt: skip
    if schema.check is not None:
        _check_points_with(schema.check, fixed, grid, tie)
    return spec


def _tables(
    data: Any, origin: str
) -> tuple[Mapping[str, Any], Mapping[str, Any], Mapping[str, Any], Mapping[str, Any]]:
    """Return the spec's ``[sweep]``, ``[fixed]``, ``[grid]`` and ``[tie]`` tables (empty when
    absent)."""
    if not isinstance(data, Mapping):
        raise SpecError(f"{origin}: a spec is a table, got {type(data).__name__}")
    for table in data:
        if table not in _TABLES:
            raise SpecError(
                f"{origin}: unknown table [{table}]; a spec has [sweep], [fixed], [grid], [tie]"
            )
    tables = [data.get(table, {}) for table in _TABLES]
    for table, value in zip(_TABLES, tables, strict=True):
        if not isinstance(value, Mapping):
            raise SpecError(f"{table}: must be a table, got {type(value).__name__}")
    sweep, fixed, grid, tie = tables
    return sweep, fixed, grid, tie


def _sweep_table(sweep: Mapping[str, Any]) -> tuple[list[int], str, str]:
    """Return the ``[sweep]`` table's seeds, name and description."""
    for key in sweep:
        if key not in _SWEEP_KEYS:
            raise SpecError(f"sweep.{key}: unknown key; [sweep] has {', '.join(_SWEEP_KEYS)}")
    if "seeds" not in sweep:
        raise SpecError("sweep.seeds: missing (a count, a list or {start = S, count = N})")
    seeds = _seeds(sweep["seeds"])
    name = sweep.get("name", "sweep")
    description = sweep.get("description", "")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise SpecError(f"sweep.{key}: must be a string, got {type(value).__name__}")
    return seeds, name, description


def _fixed_table(fixed: Mapping[str, Any], schema: Schema) -> dict[str, Any]:
    """Return the ``[fixed]`` parameters, each coerced by its schema parameter."""
    known = schema.parameters
    result: dict[str, Any] = {}
    for key, value in fixed.items():
        if key not in known:
            raise _unknown(key, schema, f"fixed.{key}")
        result[key] = known[key].coerce(value, f"fixed.{key}")
    return result


def _tie_table(
    tie: Mapping[str, Any],
    schema: Schema,
    fixed: Mapping[str, Any],
    grid: Mapping[str, list[Any]],
) -> dict[str, str]:
    """Return the ``[tie]`` table checked: parameter -> the fixed or grid parameter it follows."""
    known = schema.parameters
    result: dict[str, str] = {}
    for name, source in tie.items():
        where = f"tie.{name}"
        if name not in known:
            raise _unknown(name, schema, where)
        if name in fixed or name in grid:
            raise SpecError(f"{where}: {name} is fixed or in the grid; a tied parameter is neither")
        if not isinstance(source, str):
            raise SpecError(f"{where}: names the parameter it follows, got {source!r}")
        if source not in fixed and source not in grid:
            raise SpecError(f"{where}: {source!r} is not a fixed or grid parameter of this spec")
        if known[source].kind is not known[name].kind:
            raise SpecError(
                f"{where}: {name} ({known[name].kind.__name__}) cannot follow {source} "
                f"({known[source].kind.__name__})"
            )
        result[name] = source
    return result


def _grid_values(key: str, values: Any, schema: Schema, fixed: Mapping[str, Any]) -> list[Any]:
    """Return the coerced values of the grid parameter ``key``: a list, bounded, no duplicates."""
    where = f"grid.{key}"
    if key not in schema.parameters:
        raise _unknown(key, schema, where)
    if key in fixed:
        raise SpecError(f"{where}: {key} is both fixed and in the grid; keep one")
    if not isinstance(values, list):
        raise SpecError(f"{where}: must be a list of values, got {type(values).__name__}")
    if not values:
        raise SpecError(f"{where}: the list of values is empty (the grid would have no runs)")
    if len(values) > MAX_GRID_VALUES:
        raise SpecError(
            f"{where}: {len(values)} values, more than MAX_GRID_VALUES ({MAX_GRID_VALUES})"
        )
    parameter = schema.parameters[key]
    coerced = [parameter.coerce(value, f"{where}[{i}]") for i, value in enumerate(values)]
    # by type too: 1 and 1.0 (or True) are equal but different values of a parameter
    seen: set[tuple[type, Any]] = set()
    for i, value in enumerate(coerced):
        if (type(value), value) in seen:
            raise SpecError(f"{where}[{i}]: duplicate value {value!r}")
        seen.add((type(value), value))
    return coerced


def _check_complete(
    schema: Schema,
    fixed: Mapping[str, Any],
    grid: Mapping[str, list[Any]],
    seeds: Sequence[int],
    tie: Mapping[str, str],
) -> None:
    """Refuse a spec missing a required parameter or with more than MAX_RUNS runs."""
    for key, parameter in schema.parameters.items():
        if parameter.required and key not in fixed and key not in grid and key not in tie:
            raise SpecError(f"fixed.{key}: required parameter missing ({parameter.source})")
    runs = math.prod(len(values) for values in grid.values()) * len(seeds)
    if runs > MAX_RUNS:
        sizes = " x ".join(f"{len(values)} {name}" for name, values in grid.items())
        raise SpecError(
            f"grid: {sizes or '1 point'} x {len(seeds)} seeds = {runs} runs, more than MAX_RUNS "
            f"({MAX_RUNS})"
        )


def _check_points_with(
    check: Checker,
    fixed: Mapping[str, Any],
    grid: Mapping[str, list[Any]],
    tie: Mapping[str, str],
) -> None:
    """Call the schema's ``check`` on each of :func:`_check_points`; SpecError naming the point."""
    for point in _check_points(grid):
        merged = _tied({**fixed, **point}, tie)
        try:
            check(merged)
        except (TypeError, ValueError) as error:
            label = ", ".join(f"{k}={v!r}" for k, v in point.items()) or "the fixed parameters"
            where = "grid point " + label if point else label
            raise SpecError(f"{where}: {error}") from None


def _check_points(grid: Mapping[str, list[Any]]) -> list[dict[str, Any]]:
    """Return grid points that hold every value of the grid at least once: the first point, then
    each other value with the first value of every other parameter."""
    first = {name: values[0] for name, values in grid.items()}
    points = [first]
    for name, values in grid.items():
        points += [{**first, name: value} for value in values[1:]]
    return points


def load_spec(
    path: str | Path, schema: Schema, overrides: Mapping[str, Any] | None = None
) -> SweepSpec:
    """Return the validated spec of a TOML file, with ``overrides`` (same tables) applied on top.

    An override's ``sweep`` keys replace the file's; a parameter given in the override's ``fixed``
    or ``grid`` replaces the file's entry of that name in either table.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise SpecError(f"{path}: cannot read the spec: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise SpecError(
            f"{path}: not UTF-8 text (byte {error.start}); a spec is a TOML file"
        ) from None
    except tomllib.TOMLDecodeError as error:
        raise SpecError(f"{path}: not valid TOML: {error}") from None
    return build_spec(merge(data, overrides or {}), schema, origin=str(path))


def merge(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Return spec data with ``overrides`` applied (see :func:`load_spec`)."""
    result = {table: dict(value) for table, value in data.items() if isinstance(value, Mapping)}
    result.update({t: v for t, v in data.items() if not isinstance(v, Mapping)})
    for table in ("fixed", "grid"):
        for name, value in overrides.get(table, {}).items():
            for other in ("fixed", "grid", "tie"):  # a flag's value unties the parameter
                result.get(other, {}).pop(name, None)
            result.setdefault(table, {})[name] = value
    if overrides.get("sweep"):
        result.setdefault("sweep", {}).update(overrides["sweep"])
    return result


def parse_value(text: str) -> Any:
    """Return a command-line value as TOML reads it (``0.1``, ``true``, ``3``), else the string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _assignment(text: str, flag: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise SpecError(f"{flag} {text!r}: expected NAME=VALUE")
    return name.strip(), value.strip()


def parse_assignments(
    texts: Sequence[str], parameters: Mapping[str, Parameter], flag: str
) -> dict[str, Any]:
    """Return ``{NAME: value}`` for ``NAME=VALUE`` texts, each value read as TOML and checked.

    ``parameters`` are the names allowed and their types (:meth:`Parameter.coerce`); SpecError
    names the flag and what was wrong. The sweep's ``--set`` reads its values the same way.
    """
    values: dict[str, Any] = {}
    for text in texts:
        name, value = _assignment(text, flag)
        if name not in parameters:
            raise SpecError(f"{flag} {text!r}: NAME must be one of {sorted(parameters)}")
        values[name] = parameters[name].coerce(parse_value(value), f"{flag} {name}")
    return values


def flag_overrides(
    seeds: str | None = None,
    sets: Sequence[str] = (),
    grids: Sequence[str] = (),
    name: str | None = None,
) -> dict[str, Any]:
    """Return the spec tables that command-line flags stand for.

    ``seeds``: ``"10"`` (seeds 0..9), ``"3,5,8"`` or ``"100-109"`` (inclusive); ``sets``:
    ``NAME=VALUE``; ``grids``: ``NAME=V1,V2,...``. Values are read as TOML values.
    """
    data: dict[str, Any] = {"sweep": {}, "fixed": {}, "grid": {}}
    if name is not None:
        data["sweep"]["name"] = name
    if seeds is not None:
        text = seeds.strip()
        try:
            if "," in text:
                data["sweep"]["seeds"] = [int(part) for part in text.split(",")]
            elif "-" in text.lstrip("-"):
                low, high = (int(part) for part in text.split("-", 1))
                if high < low:
                    raise SpecError(f"--seeds {seeds!r}: empty range")
                data["sweep"]["seeds"] = {"start": low, "count": high - low + 1}
            else:
                data["sweep"]["seeds"] = int(text)
        except ValueError as error:
            if isinstance(error, SpecError):
                raise
            raise SpecError(
                f"--seeds {seeds!r}: expected a count (10), a list (1,2,3) or a range (0-9)"
            ) from None
    for text in sets:
        key, value = _assignment(text, "--set")
        data["fixed"][key] = parse_value(value)
    for text in grids:
        key, value = _assignment(text, "--grid")
        data["grid"][key] = [parse_value(part.strip()) for part in value.split(",")]
    return data


def spec_from_flags(
    schema: Schema,
    seeds: str | None = None,
    sets: Sequence[str] = (),
    grids: Sequence[str] = (),
    name: str | None = None,
) -> SweepSpec:
    """Return the validated spec given by command-line flags alone (see :func:`flag_overrides`)."""
    return build_spec(flag_overrides(seeds, sets, grids, name), schema, origin="flags")
