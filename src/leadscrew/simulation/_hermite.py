"""Cubic Hermite interpolation on one interval (values and rates at both ends). Internal module."""

from __future__ import annotations

import numpy as np

__all__: list[str] = []


def basis(s):
    """The four cubic Hermite basis functions and their s-derivatives at s in [0, 1]."""
    s2, s3 = s * s, s * s * s
    b = (2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2)
    db = (6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s)
    return b, db


def interpolate(s, h, f0, f1, d0, d1):
    """Value at fraction s of an interval of length h, from values f and rates d (per unit time)."""
    (h00, h10, h01, h11), _ = basis(s)
    return h00 * f0 + h10 * h * d0 + h01 * f1 + h11 * h * d1


def roots(f0, f1, d0, d1, h, level=0.0, iters: int = 8):
    """Fractions s in [0, 1] where the interpolant equals ``level`` (vectorized Newton from the secant).

    Meant for intervals on which the value crosses ``level`` once (a sign change of
    ``f - level`` between the ends).
    """
    s = np.clip((level - f0) / np.where(f1 != f0, f1 - f0, 1.0), 0.0, 1.0)
    for _ in range(iters):
        (h00, h10, h01, h11), (g00, g10, g01, g11) = basis(s)
        g = h00 * f0 + h10 * h * d0 + h01 * f1 + h11 * h * d1 - level
        dg = g00 * f0 + g10 * h * d0 + g01 * f1 + g11 * h * d1
        s = np.clip(s - g / np.where(dg != 0, dg, 1.0), 0.0, 1.0)
    return s


def root_bracketed(f0: float, f1: float, d0: float, d1: float, tol: float) -> float:
    """Fraction s in [0, 1] where the interpolant of a bracketed sign change (f0 >= 0 > f1) is zero.

    ``d0``, ``d1`` are the end rates times the interval length; safeguarded Newton
    (bisection whenever a Newton step leaves the bracket), to ``tol`` in s. Plain floats:
    this runs once per event.
    """
    f0, f1, d0, d1 = float(f0), float(f1), float(d0), float(d1)
    lo, hi = 0.0, 1.0
    s = f0 / (f0 - f1)
    for _ in range(60):
        s2 = s * s
        s3 = s2 * s
        g = (2 * s3 - 3 * s2 + 1) * f0 + (s3 - 2 * s2 + s) * d0 + (3 * s2 - 2 * s3) * f1 + (s3 - s2) * d1
        dg = (6 * s2 - 6 * s) * (f0 - f1) + (3 * s2 - 4 * s + 1) * d0 + (3 * s2 - 2 * s) * d1
        if g >= 0:
            lo = s
        else:
            hi = s
        s_new = s - g / dg if dg != 0 else -1.0
        if not lo <= s_new <= hi:
            s_new = 0.5 * (lo + hi)
        done = abs(s_new - s) < tol or hi - lo < tol
        s = s_new
        if done:
            break
    return s


def minimum(f0: float, f1: float, d0: float, d1: float) -> tuple[float, float]:
    """``(s, value)``: the interior local minimum of the interpolant on (0, 1), or ``(nan, inf)`` if none.

    ``d0``, ``d1`` are the end rates times the interval length. The interpolant's
    derivative is the quadratic ``a s^2 + b s + c`` below; its root with a positive
    second derivative, if inside, is the minimum. Plain floats.
    """
    f0, f1, d0, d1 = float(f0), float(f1), float(d0), float(d1)
    a = 6 * (f0 - f1) + 3 * d0 + 3 * d1
    b = -6 * (f0 - f1) - 4 * d0 - 2 * d1
    c = d0
    if a == 0:
        roots_ = [-c / b] if b > 0 else []  # linear derivative rising through zero
    else:
        disc = b * b - 4 * a * c
        if disc <= 0:
            return np.nan, np.inf
        q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
        roots_ = [r for r in (q / a, c / q if q != 0 else np.nan) if 2 * a * r + b > 0]
    for s in roots_:
        if 0 < s < 1:
            return s, interpolate(s, 1.0, f0, f1, d0, d1)
    return np.nan, np.inf
