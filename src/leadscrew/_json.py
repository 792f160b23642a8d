"""Plain JSON data from results: the one conversion every summary and command uses."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__: list[str] = []


def finite_or_none(x: Any) -> float | None:
    """``float(x)``, or None where ``x`` is NaN or infinite (JSON has neither).

    Parameters
    ----------
    x : float
        A number.
    """
    x = float(x)
    return x if math.isfinite(x) else None


def to_jsonable(obj: Any) -> Any:
    """Convert NumPy scalars and arrays (complex as ``[re, im]``) to plain JSON data.

    NaN and infinite floats become None, so the result is valid JSON (which has no
    NaN or Infinity).

    Parameters
    ----------
    obj : object
        Nested dicts, lists and tuples of numbers, NumPy scalars and arrays.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (complex, np.complexfloating)):
        return [finite_or_none(obj.real), finite_or_none(obj.imag)]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return finite_or_none(obj)
    return obj
