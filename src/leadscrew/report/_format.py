"""Words and numbers shared by the report's results, its prose and its HTML page.

A leaf module: it imports nothing else of :mod:`leadscrew.report`, so the results
(:mod:`.results`), the prose (:mod:`._narrative`) and the page (:mod:`.html`) can all
use it without importing one another. The public names are re-exported by
:mod:`leadscrew.report`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from ..params import Drive

__all__: list[str] = []


def fmt(x: float, digits: int = 3) -> str:
    """A number for prose: ``digits`` significant digits, powers of ten as ``2e7``, not ``2e+07``.

    Parameters
    ----------
    x : float
        The number.
    digits : int, optional
        Significant digits.

    Returns
    -------
    str
        The number as text; ``nan`` and ``inf`` as Python writes them.
    """
    if not np.isfinite(x):
        return str(x)
    text = f"{x:.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}e{int(exp)}"
    return text


def load_direction(drive: Drive) -> str:
    """Which way the axial load acts relative to the nut's motion, in words.

    The chapter's Lemmas 7.3 and 7.4 and Remark 7.3: ``R Omega > 0`` means the load acts
    in the direction of the nut's translation (the only case in which friction can
    destabilize steady sliding), ``R Omega < 0`` that it acts against it.

    Parameters
    ----------
    drive : Drive
        A single drive.

    Returns
    -------
    str
        One clause, naming the sign of ``R Omega``.
    """
    if drive.s > 0:
        return "the axial load acts in the direction of the nut's motion (R Omega > 0)"
    return "the axial load acts against the nut's motion (R Omega < 0)"
