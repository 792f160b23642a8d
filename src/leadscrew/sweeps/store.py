"""A crash-safe store of sweep points in an output directory.

Layout of ``out_dir``::

    sweep.json              the sweep's description (what makes it *this* sweep)
    points/<key>.json       one finished point: its inputs, its result or its error

Each point file is written whole to a temporary file, flushed to disk and renamed
into place (``os.replace`` is atomic), so a sweep killed at any instant leaves only
complete records. ``key`` is a SHA-256 hash of the point's full inputs, so a re-run
with the same directory finds what is done and computes only the rest. A directory
that holds a different sweep is refused, never mixed.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ParameterError

__all__ = ["PointRecord", "SweepStore", "point_key"]

_FORMAT = 1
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


def _atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old file or the whole new one."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
    """

    key: str
    inputs: dict
    result: dict | None
    error: str | None
    run_id: str
    wall_s: float

    @property
    def ok(self) -> bool:
        """True when the point succeeded."""
        return self.error is None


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
        if self.out_dir.exists() and not self.out_dir.is_dir():
            raise ParameterError("out_dir", f"{self.out_dir} exists and is not a directory")
        self.points_dir.mkdir(parents=True, exist_ok=True)
        manifest = self.out_dir / _MANIFEST
        if manifest.exists():
            stored = self.read_spec(self.out_dir)
            if stored != self.spec:
                raise ParameterError(
                    "out_dir",
                    f"{self.out_dir} holds a different sweep (differs in {_differences(stored, self.spec)}); "
                    "use a new output directory or the same settings to resume",
                )
        else:
            _atomic_write(manifest, json.dumps({"format": _FORMAT, "spec": self.spec}, indent=1))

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
        data = json.loads(manifest.read_text())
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
        path = self._path(point_key(inputs))
        if not path.exists():
            return None
        return PointRecord(**json.loads(path.read_text()))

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
        record = PointRecord(key=point_key(inputs), inputs=json.loads(_canonical(dict(inputs))),
                             result=result, error=error, run_id=self.run_id, wall_s=float(wall_s))
        _atomic_write(self._path(record.key), _canonical(record.__dict__))
        return record

    def records(self) -> dict[str, PointRecord]:
        """Every stored record by key."""
        paths = sorted(self.points_dir.glob("*.json"))
        return {p.stem: PointRecord(**json.loads(p.read_text())) for p in paths}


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
