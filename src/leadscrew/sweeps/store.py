"""A crash-safe store of sweep points in an output directory.

Layout of ``out_dir``::

    sweep.json              the sweep's description (what makes it *this* sweep)
    points/<key>.json       one finished point: its inputs, its result or its error

    .lock                   held (flock) by the one sweep running in the directory

Each point file is written whole to a temporary file, flushed to disk and renamed
into place (``os.replace`` is atomic), so a sweep killed at any instant leaves only
complete records. ``key`` is a SHA-256 hash of the point's full inputs, so a re-run
with the same directory finds what is done and computes only the rest. A directory
that holds a different sweep is refused, never mixed.

Nothing read back is trusted blindly: a record is used only when its file name, its
``key`` and the hash of its ``inputs`` agree and its ``checksum`` matches its result,
so a point file copied over another or edited by hand is not reported as that
point's result. Such a file, or a truncated, empty or binary one, is set aside as
``<key>.json.corrupt`` (with a warning naming it) and the point is computed again.

Concurrency: the manifest is created exclusively (a complete file linked into place,
which fails if one exists), and every sweep holds an exclusive ``flock`` on
``.lock`` for as long as its store is open. A second sweep started on the same
directory while the first runs, identical or not, is refused at once with a line
saying so: run it again when the first has finished (it then reuses every point).
Stale temporary files of killed runs are removed when the lock is taken. Files are
created with the permissions of the umask (like any other file), not 0600.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import tempfile
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ParameterError

__all__ = ["PointRecord", "SweepStore", "point_key"]

_FORMAT = 1

#: Directory locks this process holds: resolved lock path -> [fd, number of open stores].
_HELD: dict[str, list[int]] = {}
_MANIFEST = "sweep.json"


def _canonical(data: Any) -> str:
    """JSON with sorted keys and exact float repr: equal inputs give equal text."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)


def point_key(inputs: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of a point's full inputs, in canonical JSON.

    Parameters
    ----------
    inputs : mapping
        JSON-able inputs; key order does not matter, every float bit does.
    """
    return hashlib.sha256(_canonical(dict(inputs)).encode()).hexdigest()


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _write_tmp(path: Path, text: str) -> str:
    """``text`` in a new temporary file beside ``path``, flushed to disk; returns its name."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _umask_mode())
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return tmp


def _atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old file or the whole new one."""
    tmp = _write_tmp(path, text)
    try:
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _exclusive_write(path: Path, text: str) -> bool:
    """Create ``path`` with ``text`` only if it does not exist (complete or absent); True if created."""
    tmp = _write_tmp(path, text)
    try:
        os.link(tmp, path)
    except FileExistsError:
        return False
    finally:
        Path(tmp).unlink(missing_ok=True)
    return True


def result_checksum(result: Any, error: Any) -> str:
    """SHA-256 (hex) of a record's result and error, in canonical JSON."""
    return hashlib.sha256(_canonical({"result": result, "error": error}).encode()).hexdigest()


class CorruptRecord(Exception):
    """A point file that cannot be trusted (the message says why)."""


@dataclass(frozen=True)
class PointRecord:
    """One finished point as stored.

    Attributes
    ----------
    key : str
        Hash of ``inputs`` (:func:`point_key`).
    inputs : dict
        The point's full inputs.
    result : dict or None
        What the point function returned; None when it failed.
    error : str or None
        ``"ExceptionType: message"`` when it failed, else None.
    run_id : str
        Identifier of the sweep invocation that computed it (a resumed sweep keeps
        the records of earlier runs untouched).
    wall_s : float, [s]
        Wall time of the computation.
    checksum : str
        SHA-256 of ``result`` and ``error`` (:func:`result_checksum`): a record whose
        result was edited is not trusted.
    """

    key: str
    inputs: dict
    result: dict | None
    error: str | None
    run_id: str
    wall_s: float
    checksum: str = ""

    @property
    def ok(self) -> bool:
        """True when the point succeeded."""
        return self.error is None

    @property
    def timed_out(self) -> bool:
        """True when the point was stopped by the sweep's point timeout."""
        return bool(self.error) and self.error.startswith("timeout")


class SweepStore:
    """The points of one sweep in ``out_dir``, resumable after any interruption.

    Parameters
    ----------
    out_dir : str or Path
        Output directory (created if missing).
    spec : dict
        JSON-able description of the sweep (kind, model, fixed parameters, axes,
        simulation options). Opening a directory whose ``sweep.json`` holds a
        different ``spec`` raises :class:`~leadscrew.ParameterError`.

    Raises
    ------
    ParameterError
        ``out_dir`` holds a different sweep (the message lists the differing
        entries), or is a file, or holds a store of an unknown format.
    """

    def __init__(self, out_dir: str | Path, spec: Mapping[str, Any]) -> None:
        self.out_dir = Path(out_dir)
        self.spec = json.loads(_canonical(dict(spec)))
        self.run_id = uuid.uuid4().hex
        self.set_aside: list[Path] = []
        self._lock_fd: int | None = None
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise ParameterError("out_dir", f"{self.out_dir} exists and is not a directory")
        self.points_dir.mkdir(parents=True, exist_ok=True)
        self._lock()
        try:
            self._clean_tmp()
            manifest = self.out_dir / _MANIFEST
            text = json.dumps({"format": _FORMAT, "spec": self.spec}, indent=1)
            if not manifest.exists() and _exclusive_write(manifest, text):
                return
            stored = self.read_spec(self.out_dir)
            if stored != self.spec:
                raise ParameterError(
                    "out_dir",
                    f"{self.out_dir} holds a different sweep (differs in {_differences(stored, self.spec)}); "
                    "use a new output directory or the same settings to resume",
                )
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------ the lock
    def _lock(self) -> None:
        """Take the directory's exclusive lock, or refuse: another process's sweep is running in it.

        Stores of the same directory opened in one process share the lock (counted).
        """
        import fcntl

        lock_path = str((self.out_dir / ".lock").resolve())
        held = _HELD.get(lock_path)
        if held is not None:
            held[1] += 1
            self._lock_fd = held[0]
            self._lock_path = lock_path
            return
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, _umask_mode())
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise ParameterError(
                "out_dir", f"{self.out_dir} is in use by another sweep that is still running; wait for it to "
                "finish and run again (finished points are reused), or use another directory") from None
        _HELD[lock_path] = [fd, 1]
        self._lock_fd, self._lock_path = fd, lock_path

    def close(self) -> None:
        """Release the directory's lock (the records stay); the store is not used after."""
        if self._lock_fd is not None:
            held = _HELD.get(self._lock_path)
            if held is not None:
                held[1] -= 1
                if held[1] <= 0:
                    del _HELD[self._lock_path]
                    os.close(held[0])
            self._lock_fd = None

    def __enter__(self) -> SweepStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - at interpreter exit the modules may be gone
            pass

    def _clean_tmp(self) -> None:
        """Remove temporary files left by killed runs (we hold the lock: none is being written)."""
        for folder in (self.out_dir, self.points_dir):
            for tmp in folder.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)

    @property
    def points_dir(self) -> Path:
        """Folder of the point files."""
        return self.out_dir / "points"

    @staticmethod
    def read_spec(out_dir: str | Path) -> dict:
        """The ``spec`` stored in ``out_dir``.

        Parameters
        ----------
        out_dir : str or Path
            The sweep's output directory.

        Raises
        ------
        ParameterError
            No sweep in ``out_dir`` or an unknown store format.
        """
        manifest = Path(out_dir) / _MANIFEST
        if not manifest.exists():
            raise ParameterError("out_dir", f"{out_dir} holds no sweep ({_MANIFEST} is missing)")
        try:
            data = json.loads(manifest.read_bytes().decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            data = None
        except OSError as exc:
            raise ParameterError("out_dir", f"cannot read {manifest}: {exc.strerror or exc}") from None
        if not isinstance(data, dict) or not isinstance(data.get("spec"), dict):
            raise ParameterError("out_dir", f"{manifest} is truncated or corrupt; the sweep it describes is "
                                 "unknown: delete it (or the directory) to start over")
        if data.get("format") != _FORMAT:
            raise ParameterError("out_dir", f"{manifest} has store format {data.get('format')!r}, "
                                 f"this version reads {_FORMAT}")
        return data["spec"]

    def _path(self, key: str) -> Path:
        return self.points_dir / f"{key}.json"

    def get(self, inputs: Mapping[str, Any]) -> PointRecord | None:
        """The stored record of the point with these inputs, or None.

        Parameters
        ----------
        inputs : mapping
            The point's full inputs.
        """
        key = point_key(inputs)
        path = self._path(key)
        if not path.exists():
            return None
        try:
            return self._read(path, key)
        except CorruptRecord as exc:
            self._set_aside(path, str(exc))
            return None

    @staticmethod
    def _read(path: Path, key: str) -> PointRecord:
        """The record in ``path``, checked against ``key``; CorruptRecord if it cannot be trusted."""
        try:
            data = json.loads(path.read_bytes().decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            raise CorruptRecord("truncated, empty or not JSON") from None
        try:
            record = PointRecord(**data)
        except TypeError:
            raise CorruptRecord("incomplete record (missing or unknown fields)") from None
        if not isinstance(record.inputs, dict):
            raise CorruptRecord("its inputs are not a table")
        if record.key != key or point_key(record.inputs) != key:
            raise CorruptRecord("its key or inputs do not match the file name (copied from another point?)")
        if record.checksum != result_checksum(record.result, record.error):
            raise CorruptRecord("its result does not match its checksum (edited by hand?)")
        if (record.result is None) == (record.error is None):
            raise CorruptRecord("it holds neither or both of a result and an error")
        return record

    def _set_aside(self, path: Path, why: str) -> None:
        """Rename an untrusted point file to ``*.corrupt`` and say so; the point is computed again."""
        target = path.with_name(path.name + ".corrupt")
        try:
            os.replace(path, target)
        except OSError:
            target = path
        self.set_aside.append(target)
        print(f"leadscrew: warning: point file {path} is not a valid record ({why}); set aside as "
              f"{target.name}, the point is computed again", file=sys.stderr)

    def put(self, inputs: Mapping[str, Any], *, result: dict | None = None, error: str | None = None,
            wall_s: float = float("nan")) -> PointRecord:
        """Write one finished point durably (temporary file, fsync, atomic rename).

        Parameters
        ----------
        inputs : mapping
            The point's full inputs (hashed into its key).
        result : dict, optional
            JSON-able result of a point that succeeded.
        error : str, optional
            Why it failed; exactly one of ``result`` and ``error`` is given.
        wall_s : float, [s]
            Wall time of the computation.
        """
        if (result is None) == (error is None):
            raise ValueError("give exactly one of result and error")
        result = None if result is None else json.loads(_canonical(result))
        record = PointRecord(key=point_key(inputs), inputs=json.loads(_canonical(dict(inputs))),
                             result=result, error=error, run_id=self.run_id, wall_s=float(wall_s),
                             checksum=result_checksum(result, error))
        _atomic_write(self._path(record.key), _canonical(record.__dict__))
        return record

    def records(self) -> dict[str, PointRecord]:
        """Every stored record by key."""
        out = {}
        for p in sorted(self.points_dir.glob("*.json")):
            try:
                out[p.stem] = self._read(p, p.stem)
            except CorruptRecord as exc:
                self._set_aside(p, str(exc))
        return out


def _differences(a: Mapping[str, Any], b: Mapping[str, Any], prefix: str = "") -> str:
    """Comma-separated dotted names of the entries where two nested dicts differ."""
    names = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, Mapping) and isinstance(vb, Mapping):
            sub = _differences(va, vb, f"{prefix}{k}.")
            if sub:
                names.append(sub)
        elif va != vb:
            names.append(f"{prefix}{k}")
    return ", ".join(names)
