"""A sweep's directory: one file per finished run, written atomically, so nothing is lost or doubled.

Layout of a sweep directory ``DIR``::

    DIR/sweep.json          the spec of the latest ``imitation-game sweep`` into DIR (plain data)
    DIR/runs/<key>.json     one finished run (the record below); <key> is its run key
    DIR/failed/<key>.json   the error of a run that raised (deleted when a later attempt succeeds)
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

Atomicity: a record is written to a temporary file ``.tmp-*`` in the same directory, flushed and
``fsync``-ed, then ``os.replace``-d onto its name and the directory ``fsync``-ed: a reader (or a
resumed sweep) sees either no file or the whole record. A sweep killed at any moment (``kill -9``
included) leaves at most temporary files; :meth:`RunStore.clean` deletes them, and a record that
does not parse (a disk fault, a hand edit) is deleted too so that its run is played again. Only one
sweep writes into a directory at a time (the lock; the kernel releases it when its holder dies), so
cleaning never races a writer. Resuming means: the runs whose record exists and parses are skipped.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import tempfile
from collections.abc import Iterator, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

__all__ = [
    "FORMAT",
    "RunStore",
    "SweepLocked",
    "atomic_write_json",
    "atomic_write_text",
    "package_version",
]

FORMAT = 1
_TEMP_PREFIX = ".tmp-"
_REQUIRED = ("key", "seed", "run_seed", "parameters", "rows")


class SweepLocked(RuntimeError):
    """Another sweep is writing into the same directory."""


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


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically: temp file, fsync, replace."""
    path = Path(path)
    fd, temp = tempfile.mkstemp(dir=path.parent, prefix=_TEMP_PREFIX, suffix=path.suffix)
    try:
        with contextlib.suppress(AttributeError, OSError):  # no fchmod on Windows
            os.fchmod(fd, _MODE)
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        raise
    _fsync_directory(path.parent)


def atomic_write_json(path: Path, data: Mapping[str, Any]) -> None:
    """Write ``data`` as JSON to ``path`` atomically (see :func:`atomic_write_text`)."""
    atomic_write_text(path, json.dumps(data, default=_plain, indent=1, sort_keys=True))


def _parse(path: Path) -> dict[str, Any] | None:
    """Return the record in ``path``, or None if it is missing, partial or not a run record."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or any(name not in data for name in _REQUIRED):
        return None
    if data["key"] != path.stem or not isinstance(data["rows"], list):
        return None
    return data


class RunStore:
    """The files of one sweep directory (see the module docstring)."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self.runs_directory = self.directory / "runs"
        self.failed_directory = self.directory / "failed"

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
        """Delete temporary files and records that do not parse; return (temporary, corrupt) counts.

        Call it only while holding :meth:`lock`.
        """
        temporary = corrupt = 0
        for directory in (self.runs_directory, self.failed_directory, self.directory):
            if not directory.is_dir():
                continue
            for path in directory.glob(f"{_TEMP_PREFIX}*"):
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()
                    temporary += 1
        if self.runs_directory.is_dir():
            for path in self._record_paths():
                if _parse(path) is None:
                    with contextlib.suppress(FileNotFoundError):
                        path.unlink()
                        corrupt += 1
        return temporary, corrupt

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
        """Return run ``key``'s record, or None if it is missing or does not parse."""
        return _parse(self.path(key))

    def finished(self) -> set[str]:
        """Return the keys of every finished run (record present and parsing)."""
        return {path.stem for path in self._record_paths() if _parse(path)}

    def records(self) -> list[dict[str, Any]]:
        """Return every finished run's record, sorted by key."""
        found = (_parse(path) for path in self._record_paths())
        return [record for record in found if record is not None]

    def write(self, record: Mapping[str, Any]) -> Path:
        """Store a finished run's record atomically (adds ``format`` and ``finished``); return its path.

        A float that is not finite in the rows is stored as null, so every reader parses the file.
        """
        data = {
            "format": FORMAT,
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            **record,
        }
        data["rows"] = [_finite(row) for row in data["rows"]]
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
            with contextlib.suppress(OSError, ValueError):
                result.append(json.loads(path.read_text(encoding="utf-8")))
        return result

    def write_spec(self, data: Mapping[str, Any]) -> None:
        """Store the sweep's spec as ``sweep.json`` (atomically)."""
        self.create()
        atomic_write_json(self.directory / "sweep.json", data)

    def read_spec(self) -> dict[str, Any] | None:
        """Return ``sweep.json``'s data, or None if there is none (or it does not parse)."""
        try:
            data = json.loads((self.directory / "sweep.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None


def _finite(row: Mapping[str, Any]) -> dict[str, Any]:
    return {
        name: (None if isinstance(value, float) and not math.isfinite(value) else value)
        for name, value in row.items()
    }
