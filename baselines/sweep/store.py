"""A sweep's directory: one file per finished run, written atomically, so nothing is lost or doubled.

Layout of a sweep directory ``DIR``::

    DIR/sweep.json          the spec of the latest ``imitation-game sweep`` into DIR (plain data)
    DIR/runs/<key>.json     one finished run (the record below); <key> is its run key
    DIR/failed/<key>.json   the error of a run that raised (deleted when a later attempt succeeds)
    DIR/invalid/            records that failed validation, moved aside (never deleted)
    DIR/.lock               held (``flock``) by the one sweep writing into DIR
    DIR/report/             what ``imitation-game sweep-report DIR`` writes

``imitation-game reproduce`` (:mod:`baselines.reproduction.runner`) keeps its runs in the same layout in its
output directory (without ``sweep.json``).

A run record is a JSON object: ``format`` (1), ``key``, ``seed`` (the spec's seed; a
reproduction's base seed), ``run_seed`` (the seed the run function received: derived from the key
in a sweep, from the base seed, the experiment and the run index in a reproduction), ``parameters``
(the run's parameters as the spec set them), ``point`` (its grid point), ``function``
(``module:name`` of the run function), ``version`` (of the installed ``imitation-env``),
``elapsed`` (seconds the run took), ``finished`` (UTC, ISO 8601) and ``rows`` (the run function's
rows, as it returned them).

Validation: a record counts (as finished, in :meth:`RunStore.records`, in a report) only if it
passes :func:`record_problem`: a JSON object whose ``key`` is its file name, ``seed`` and
``run_seed`` integers >= 0 (not bools), ``parameters`` an object, ``rows`` a non-empty list of
objects with JSON scalar values (no NaN, no nested values), the same names in every row, and, if
the store was given a row schema (``rows=``, a mapping of column name to :class:`Column`; the
reproduction's is :data:`baselines.reproduction.runs.ROW_SCHEMA`), every column of the schema in
every row with a value of its type and in its range (an ``optional`` column may be null, or absent
from a record stored before the column existed), ``resolved`` (when present) an object or
null, and, if the store was given a key function (``key=``: the rule that made the run's key from
its parameters and seed, e.g. :meth:`baselines.sweep.spec.SweepSpec.record_key`), a ``key`` equal
to the one its parameters and seeds give, so that a hand-edited parameter makes the record invalid
(and its run is played again) instead of adding a grid point nobody asked for. A record nested
too deeply to parse (``json.loads`` raising RecursionError) is a record that does not parse. A
record is validated before it is written too (:meth:`RunStore.write` raises ValueError), so a run
function returning bad rows fails its run instead of storing it.

Atomicity: a record is written to a temporary file ``.tmp-*`` in the same directory, flushed and
``fsync``-ed, then ``os.replace``-d onto its name and the directory ``fsync``-ed: a reader (or a
resumed sweep) sees either no file or the whole record. A sweep killed at any moment (``kill -9``
included) leaves at most temporary files; :meth:`RunStore.clean` deletes them, and moves a record
that does not parse or fails validation (a disk fault, a hand edit, an older format) to
``DIR/invalid/`` with an :class:`InvalidRecordWarning`, so that its run is played again and the
file can still be inspected. Only one
sweep writes into a directory at a time (the lock; the kernel releases it when its holder dies), so
cleaning never races a writer. Resuming means: the runs whose record exists and is valid are skipped.

Every file the package writes into a sweep directory or a report goes through
:func:`atomic_write_bytes` (the rename replaces a symbolic link planted at the target instead of
following it), under a name made by :func:`safe_name` when any part of it comes from a record.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from imitation_env.checks import is_integer, is_number

__all__ = [
    "FORMAT",
    "SAFE_NAME_LENGTH",
    "Column",
    "InvalidRecordWarning",
    "KeyFunction",
    "RowSchema",
    "RunStore",
    "SweepLocked",
    "Upgrade",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "package_version",
    "read_json",
    "record_problem",
    "safe_name",
]

FORMAT = 1
_TEMP_PREFIX = ".tmp-"
_REQUIRED = ("key", "seed", "run_seed", "parameters", "rows")
_INVALID = "invalid"


class SweepLocked(RuntimeError):
    """Another sweep is writing into the same directory."""


class InvalidRecordWarning(UserWarning):
    """A run record failed validation; it does not count (and :meth:`RunStore.clean` moves it aside)."""


@dataclass(frozen=True)
class Column:
    """One column of a run function's rows: its type, its range (inclusive) and whether it may be
    null or absent (``optional``).

    ``kind`` is ``int`` (not a bool), ``float`` (an int is accepted too), ``str`` or ``bool``.
    """

    kind: type
    low: float | None = None
    high: float | None = None
    optional: bool = False

    def problem(self, value: Any) -> str | None:
        """Return what is wrong with ``value`` for this column, or None if nothing is."""
        if value is None:
            return None if self.optional else "missing (null)"
        if self.kind is float:
            ok = is_number(value)
        elif self.kind is int:
            ok = is_integer(value)
        else:
            ok = isinstance(value, self.kind)
        if not ok:
            return f"must be {self.kind.__name__}, got {type(value).__name__} {value!r}"
        if self.low is not None and value < self.low:
            return f"must be >= {self.low}, got {value!r}"
        if self.high is not None and value > self.high:
            return f"must be <= {self.high}, got {value!r}"
        return None


RowSchema = Mapping[str, Column]
KeyFunction = Callable[[Mapping[str, Any]], str]
"""The key a (structurally valid) record's fields give: the rule that made its run's key."""
Upgrade = Callable[[Mapping[str, Any]], dict[str, Any]]
"""A record's stored parameters -> the same under today's names (e.g.
:func:`baselines.sweep.spec.upgrade` with a schema's renames)."""


def _is_index(value: Any) -> bool:
    return is_integer(value) and value >= 0


def _scalar(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    return value is None or isinstance(value, str | int | bool)


def record_problem(
    data: Any, key: str, rows: RowSchema | None = None, key_of: KeyFunction | None = None
) -> str | None:
    """Return what makes ``data`` an invalid record of run ``key`` (None if it is valid).

    See the module docstring for what is checked; ``rows`` is the row schema, ``key_of`` the key
    function, if any.
    """
    if not isinstance(data, dict):
        return f"not a JSON object but {type(data).__name__}"
    missing = [name for name in _REQUIRED if name not in data]
    if missing:
        return f"missing field(s) {missing}"
    if data["key"] != key:
        return f"key {data['key']!r} is not the file's name {key!r}"
    for name in ("seed", "run_seed"):
        if not _is_index(data[name]):
            return f"{name} must be an integer >= 0, got {data[name]!r}"
    if not isinstance(data["parameters"], dict):
        return f"parameters must be an object, got {type(data['parameters']).__name__}"
    if not isinstance(data.get("resolved"), dict | None):
        return f"resolved must be an object or null, got {type(data['resolved']).__name__}"
    table = data["rows"]
    if not isinstance(table, list) or not table:
        return "rows must be a non-empty list (a run that finished has rows)"
    names: Sequence[str] | None = None
    for index, row in enumerate(table):
        if not isinstance(row, dict):
            return f"rows[{index}] is not an object"
        if names is None:
            names = sorted(row)
        elif sorted(row) != names:
            return f"rows[{index}] has the names {sorted(row)}, rows[0] {list(names)}"
        for name, value in row.items():
            if not _scalar(value):
                return f"rows[{index}].{name} is not a finite JSON scalar: {value!r}"
        for name, column in (rows or {}).items():
            if name not in row:
                if column.optional:
                    continue
                return f"rows[{index}] has no {name!r}"
            problem = column.problem(row[name])
            if problem is not None:
                return f"rows[{index}].{name} {problem}"
    if key_of is not None:
        try:
            expected = key_of(data)
        except (TypeError, ValueError, KeyError, RecursionError) as error:
            return f"its parameters give no key ({type(error).__name__}: {error})"
        if expected != key:
            return (
                f"its parameters and seed give the key {expected!r}, not {key!r} (edited by hand?)"
            )
    return None


def package_version() -> str:
    """Return the installed version of ``imitation-env`` (the source tree's if not installed)."""
    from importlib import metadata

    try:
        return metadata.version("imitation-env")
    except metadata.PackageNotFoundError:
        import imitation_env

        return getattr(imitation_env, "__version__", "unknown")


def _plain(value: Any) -> Any:
    """JSON fallback: numpy scalars and arrays become Python numbers and lists."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"cannot store a {type(value).__name__} in a run record: {value!r}")


def _fsync_directory(directory: Path) -> None:
    with contextlib.suppress(OSError):  # not every platform can open a directory
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()  # what open() would give; mkstemp's files are private (0o600)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: temp file in the same directory, fsync, replace.

    The rename replaces whatever ``path`` is, a symbolic link included, and never writes through
    it; the temporary file is created exclusively (``mkstemp``), so a link planted under its name
    is not followed either.
    """
    path = Path(path)
    fd, temp = tempfile.mkstemp(dir=path.parent, prefix=_TEMP_PREFIX, suffix=path.suffix)
    try:
        with contextlib.suppress(AttributeError, OSError):  # no fchmod on Windows
            os.fchmod(fd, _MODE)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        raise
    _fsync_directory(path.parent)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically (:func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")
SAFE_NAME_LENGTH = 80
"""The longest name :func:`safe_name` returns (well below every file system's limit)."""


def safe_name(text: str) -> str:
    """Return ``text`` as a file name of ``[A-Za-z0-9_.-]`` only, not starting with a dot.

    A name that already is one (and at most :data:`SAFE_NAME_LENGTH` long) is returned unchanged;
    any other gets its unsafe characters replaced by ``_``, is cut short, and ends with 8 hex
    digits of its SHA-256, so that two names that differ stay different: no ``/``, ``..`` or
    NUL of a record's names reaches a path.
    """
    if (
        text
        and not _UNSAFE.search(text)
        and not text.startswith(".")
        and (len(text) <= SAFE_NAME_LENGTH)
    ):
        return text
    digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
    stem = _UNSAFE.sub("_", text).lstrip(".")[: SAFE_NAME_LENGTH - 9]
    return f"{stem}-{digest}" if stem else digest


def atomic_write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write ``data`` as JSON to ``path`` atomically (see :func:`atomic_write_text`)."""
    atomic_write_text(path, json.dumps(data, default=_plain, indent=1, sort_keys=True))


def read_json(path: Path) -> tuple[Any, str | None]:
    """Return (the JSON data in ``path``, None), or (None, why it cannot be read or parsed).

    Never raises for a file's content: a file that is not UTF-8, not JSON or nested too deeply
    for the parser is a file that does not parse.
    """
    try:
        return json.loads(path.read_text(encoding="utf-8")), None
    except (OSError, ValueError, RecursionError) as error:  # ValueError: not JSON or not UTF-8
        text = str(error) if not isinstance(error, RecursionError) else "nested too deeply"
        return None, f"unreadable ({type(error).__name__}: {text})"


def _read(
    path: Path, rows: RowSchema | None, key_of: KeyFunction | None = None
) -> tuple[dict[str, Any] | None, str | None]:
    """Return (record, None) for a valid record in ``path``, else (None, what is wrong with it)."""
    if path.is_symlink() or not path.is_file():
        return None, "not a regular file"
    data, problem = read_json(path)
    if problem is None:
        problem = record_problem(data, path.stem, rows, key_of)
    return (None, problem) if problem is not None else (data, None)


class RunStore:
    """The files of one sweep directory (see the module docstring)."""

    def __init__(
        self,
        directory: str | Path,
        rows: RowSchema | None = None,
        key: KeyFunction | None = None,
        upgrade: Upgrade | None = None,
    ) -> None:
        """``rows``: the row schema, ``key``: the key function (see the module docstring);
        ``upgrade``: the valid records' ``parameters`` and ``resolved`` are read through it."""
        self.directory = Path(directory)
        self.runs_directory = self.directory / "runs"
        self.failed_directory = self.directory / "failed"
        self.invalid_directory = self.directory / _INVALID
        self.rows = rows
        self.key = key
        self.upgrade = upgrade

    def _upgraded(self, record: dict[str, Any]) -> dict[str, Any]:
        if self.upgrade is not None:
            for field in ("parameters", "resolved"):
                if isinstance(record.get(field), dict):
                    record[field] = self.upgrade(record[field])
        return record

    def create(self) -> None:
        """Create the directory and its subdirectories if needed."""
        self.runs_directory.mkdir(parents=True, exist_ok=True)
        self.failed_directory.mkdir(parents=True, exist_ok=True)

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the directory's lock for the block; SweepLocked if another sweep holds it."""
        self.create()
        handle = open(self.directory / ".lock", "a+")  # noqa: SIM115 (held for the block)
        try:
            if sys.platform != "win32":  # flock is POSIX; elsewhere trust the user
                import fcntl

                try:
                    fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    raise SweepLocked(
                        f"{self.directory}: another sweep is writing into this directory"
                    ) from None
            yield
        finally:
            handle.close()  # releases the lock

    def clean(self) -> tuple[int, int]:
        """Delete temporary files, move invalid records to ``invalid/``; return the two counts.

        Each record moved aside gets an :class:`InvalidRecordWarning` saying why. Call it only
        while holding :meth:`lock`.
        """
        temporary = invalid = 0
        for directory in (self.runs_directory, self.failed_directory, self.directory):
            if not directory.is_dir():
                continue
            for path in directory.glob(f"{_TEMP_PREFIX}*"):
                with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                    path.unlink()
                    temporary += 1
        for path in self._record_paths():
            record, problem = _read(path, self.rows, self.key)
            if record is None:
                self.invalid_directory.mkdir(parents=True, exist_ok=True)
                target = self.invalid_directory / path.name
                for copy in range(1, 1000):
                    if not target.exists():
                        break
                    target = self.invalid_directory / f"{path.stem}.{copy}{path.suffix}"
                os.replace(path, target)
                invalid += 1
                warnings.warn(
                    f"{path}: invalid run record ({problem}); moved to {target}, its run is "
                    "played again",
                    InvalidRecordWarning,
                    stacklevel=2,
                )
        if invalid:
            _fsync_directory(self.runs_directory)
        return temporary, invalid

    def _record_paths(self) -> list[Path]:
        """Return the paths of the record files (not the temporary ones), sorted."""
        if not self.runs_directory.is_dir():
            return []
        return sorted(
            path
            for path in self.runs_directory.glob("*.json")
            if not path.name.startswith(_TEMP_PREFIX)  # pathlib's "*" matches dot files
        )

    def path(self, key: str) -> Path:
        """Return the path of run ``key``'s record."""
        return self.runs_directory / f"{key}.json"

    def load(self, key: str) -> dict[str, Any] | None:
        """Return run ``key``'s record, or None if it is missing or invalid."""
        record = _read(self.path(key), self.rows, self.key)[0]
        return None if record is None else self._upgraded(record)

    def finished(self) -> set[str]:
        """Return the keys of every finished run (record present and valid)."""
        return {path.stem for path in self._record_paths() if _read(path, self.rows, self.key)[0]}

    def records(self) -> list[dict[str, Any]]:
        """Return every valid record, sorted by key; an :class:`InvalidRecordWarning` per invalid one."""
        result = []
        for path in self._record_paths():
            record, problem = _read(path, self.rows, self.key)
            if record is None:
                warnings.warn(
                    f"{path}: invalid run record ({problem}); not counted",
                    InvalidRecordWarning,
                    stacklevel=2,
                )
            else:
                result.append(self._upgraded(record))
        return result

    def write(self, record: Mapping[str, Any]) -> Path:
        """Store a finished run's record atomically (adds ``format`` and ``finished``); return its path.

        A float that is not finite in the rows is stored as null, so every reader parses the file.
        Raises ValueError (naming the problem) for a record that would not be valid
        (:func:`record_problem`): nothing is written then.
        """
        data = {
            "format": FORMAT,
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            **record,
        }
        data["rows"] = [_finite(row) for row in data["rows"]]
        # validate what a reader will see: the data after a round trip through JSON
        problem = record_problem(
            json.loads(json.dumps(data, default=_plain)), str(record["key"]), self.rows, self.key
        )
        if problem is not None:
            raise ValueError(f"run {record['key']}: refusing to store an invalid record: {problem}")
        path = self.path(record["key"])
        atomic_write_json(path, data)
        with contextlib.suppress(FileNotFoundError):
            (self.failed_directory / path.name).unlink()
        return path

    def write_failure(self, key: str, failure: Mapping[str, Any]) -> Path:
        """Store the error of run ``key`` (atomically, replacing an earlier one); return its path."""
        path = self.failed_directory / f"{key}.json"
        atomic_write_json(path, {"key": key, **failure})
        return path

    def failures(self) -> list[dict[str, Any]]:
        """Return the stored errors of runs that have not finished since."""
        if not self.failed_directory.is_dir():
            return []
        result = []
        for path in sorted(self.failed_directory.glob("*.json")):
            data, problem = read_json(path)
            if problem is None:
                result.append(data)
        return result

    def write_spec(self, data: Mapping[str, Any]) -> None:
        """Store the sweep's spec as ``sweep.json`` (atomically)."""
        self.create()
        atomic_write_json(self.directory / "sweep.json", data)

    def read_spec(self) -> dict[str, Any] | None:
        """Return ``sweep.json``'s data, or None if there is none (or it does not parse)."""
        data, _ = read_json(self.directory / "sweep.json")
        return data if isinstance(data, dict) else None


def _finite(row: Mapping[str, Any]) -> dict[str, Any]:
    return {
        name: (None if isinstance(value, float) and not math.isfinite(value) else value)
        for name, value in row.items()
    }
