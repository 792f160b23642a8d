"""Cubic Hermite interpolation on one interval (values and rates at both ends)."""

from __future__ import annotations

import numpy as np

__all__ = ["basis", "interpolate", "roots"]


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
