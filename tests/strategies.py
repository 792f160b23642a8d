"""Hypothesis strategies shared by the tests: random valid drives."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from leadscrew import Drive


def _log(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


def _signed(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.tuples(st.sampled_from([-1.0, 1.0]), _log(lo, hi)).map(lambda p: p[0] * p[1])


@st.composite
def drives(draw, *, damped: bool = True, **fixed) -> Drive:
    """A random drive within the chapter's assumptions (mu < cot lam), SI units.

    Ranges span the chapter's examples by one to two decades each way. Keyword
    arguments fix parameters (values or strategies).
    """
    lam_deg = draw(st.floats(1.0, 30.0))
    cot = 1.0 / np.tan(np.radians(lam_deg))
    values = {
        "rm": draw(_log(1e-3, 2e-2)),
        "lam_deg": lam_deg,
        "I": draw(_log(1e-7, 1e-4)),
        "k": draw(_log(0.1, 100.0)),
        "R": draw(_signed(10.0, 1e3)),
        "mu": draw(st.floats(0.0, min(0.6, 0.9 * cot))),
        "Omega": draw(_signed(1.0, 100.0)),
        "m": draw(_log(0.1, 20.0)),
        "kc": draw(_log(1e4, 1e8)),
        "m1": draw(_log(0.05, 2.0)),
        "k1": draw(_log(1e5, 1e9)),
    }
    if damped:
        values |= {"c": draw(_log(1e-6, 1e-2)), "cc": draw(_log(1.0, 1e4)), "c1": draw(_log(1.0, 1e4))}
    else:
        values |= {"c": 0.0, "cc": 0.0, "c1": 0.0}
    for name, value in fixed.items():
        values[name] = draw(value) if isinstance(value, st.SearchStrategy) else value
    return Drive(**values)
