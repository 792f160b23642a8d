"""Comparing root sets: roots come in no particular order, and sorting complex numbers
with equal real parts (conjugate pairs, rounded apart) pairs the wrong ones."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def match_roots(z, ref):
    """z (..., n) reordered, per batch point, to pair with the roots of ref (..., n).

    The pairing is the assignment with the least sum of distances
    (scipy.optimize.linear_sum_assignment), for separated roots the obvious one.
    """
    z, ref = np.asarray(z), np.asarray(ref)
    n = z.shape[-1]
    out = []
    for a, b in zip(z.reshape(-1, n), ref.reshape(-1, n), strict=True):
        i, j = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
        out.append(a[i[np.argsort(j)]])
    return np.array(out).reshape(z.shape)


def root_set_distance(z, ref):
    """Largest distance between matched roots of z and ref (..., n), per batch point."""
    return np.abs(match_roots(z, ref) - np.asarray(ref)).max(axis=-1)
