"""Comparing root sets: roots come in no particular order, and sorting complex numbers
with equal real parts (conjugate pairs, rounded apart) pairs the wrong ones."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def root_set_distance(z, ref):
    """Largest distance between matched roots of z and ref (..., n), per batch point.

    The roots are matched by the assignment with the least sum of distances
    (scipy.optimize.linear_sum_assignment), which for separated roots is the obvious
    pairing.
    """
    z, ref = np.asarray(z), np.asarray(ref)
    n = z.shape[-1]
    out = []
    for a, b in zip(z.reshape(-1, n), ref.reshape(-1, n), strict=True):
        dist = np.abs(a[:, None] - b[None, :])
        i, j = linear_sum_assignment(dist)
        out.append(dist[i, j].max())
    return np.array(out).reshape(z.shape[:-1])
