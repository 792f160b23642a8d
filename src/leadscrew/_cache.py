"""Where Numba keeps its compiled cache: a writable place, or a temporary one with a warning.

Numba caches a compiled function beside its source file or, where that folder is
read-only (an installed package), in the user's cache directory
(``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``). With neither writable (no
writable home directory, as under some services and containers) decorating a
cached function raises at import, so every command would crash. Imported first by
:mod:`leadscrew`, before Numba, this module checks and, if needed, points
``NUMBA_CACHE_DIR`` at a fresh temporary directory and says so in one line.
"""

from __future__ import annotations

import os
import sys
import tempfile
import uuid
from pathlib import Path

__all__: list[str] = []


def _writable(directory: Path) -> bool:
    """Whether a file can be created in ``directory`` (created if missing): tried, not guessed."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / f".leadscrew-probe-{uuid.uuid4().hex}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def candidate_dirs() -> list[Path]:
    """Where Numba would cache the package's functions, in its own order of preference."""
    package = Path(__file__).resolve().parent
    dirs = [package / "__pycache__"]
    xdg = os.environ.get("XDG_CACHE_HOME")
    try:
        home = Path(xdg) if xdg else Path.home() / ".cache"
    except (RuntimeError, KeyError):
        home = None
    if home is not None:
        dirs.append(home / "numba")
    return dirs


def setup_numba_cache(dirs: list[Path] | None = None) -> str | None:
    """Make sure Numba has a writable cache; returns the temporary directory used, if any.

    Parameters
    ----------
    dirs : list of Path, optional
        The places to try (default :func:`candidate_dirs`).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    if any(_writable(d) for d in (candidate_dirs() if dirs is None else dirs)):
        return None
    tmp = tempfile.mkdtemp(prefix="leadscrew-numba-")
    os.environ["NUMBA_CACHE_DIR"] = tmp
    if "numba" in sys.modules:  # already configured: tell it too
        try:
            from numba.core import config

            config.CACHE_DIR = tmp
        except ImportError:  # pragma: no cover
            pass
    print(f"leadscrew: warning: no writable cache directory for Numba (home not writable); compiled kernels "
          f"are cached in {tmp} for this run only", file=sys.stderr)
    return tmp


setup_numba_cache()
