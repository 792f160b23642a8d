"""Numba kernels generated from source text, kept on disk so that Numba can cache them.

Numba caches a compiled function next to the file that defines it, so code written
at run time (the straight-line Hurwitz test of one polynomial degree, say) would be
compiled again in every process, some 0.5 s each time. :func:`load` writes such
source to a file in the user's cache directory (``$LEADSCREW_CACHE_DIR``, else
``$XDG_CACHE_HOME/leadscrew`` or ``~/.cache/leadscrew``), named by a hash of the
source and of the compiled functions it calls, and imports it from there; where
that directory cannot be written, it compiles the source in memory instead.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from numba import njit

#: Implementation of :mod:`leadscrew.polynomials`, no public names of its own.
__all__: list[str] = []


def cache_dir() -> Path:
    """Directory of the generated kernel sources (Numba keeps its cache beside them)."""
    base = os.environ.get("LEADSCREW_CACHE_DIR")
    if not base:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "leadscrew"
    return Path(base) / "kernels"


def _module_file(name: str, source: str) -> Path | None:
    """The source written (once, atomically) to the cache directory, or None if it cannot be."""
    try:
        directory = cache_dir()
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / f"{name}.py"
        if not path.exists():
            with tempfile.NamedTemporaryFile("w", dir=directory, suffix=".tmp", delete=False) as f:
                f.write(source)
            os.replace(f.name, path)
        return path
    except OSError:
        return None


def load(source: str, name: str, depends: tuple[Any, ...] = (), **options: Any) -> Callable:
    """Compile the function ``name`` that the module text ``source`` defines.

    Parameters
    ----------
    source : str
        Text of a module that defines a plain Python function ``name`` (and imports
        what it calls).
    name : str
        The function to compile.
    depends : tuple of Numba functions, optional
        Compiled functions it calls: their source enters the hash, so that a change
        to them is not hidden by Numba's cache of the caller.
    **options
        Options of :func:`numba.njit` (``nogil``, ``error_model``, ...).

    Returns
    -------
    numba dispatcher
    """
    text = source + "".join(inspect.getsource(getattr(f, "py_func", f)) for f in depends)
    module_name = "leadscrew_kernel_" + hashlib.sha256(text.encode()).hexdigest()[:20]
    module = sys.modules.get(module_name)
    if module is None:
        path = _module_file(module_name, source)
        if path is None:
            namespace: dict[str, Any] = {}
            exec(compile(source, f"<{module_name}>", "exec"), namespace)
            return njit(**options)(namespace[name])
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[module_name] = module
    return njit(cache=True, **options)(getattr(module, name))
