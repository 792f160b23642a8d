"""The Poincare return map of simulated runs, for checks of shooting against a second method."""

from __future__ import annotations

import numpy as np


def section_returns(shooter, x0, t_end, **simulate_options):
    """States at the downward crossings of y1' = 0 of a hybrid run from x0 (stacked order), not the start."""
    t, x, _, mode, _, _, status, message = shooter.simulate(x0, t_end, **simulate_options)
    assert status == 0, message
    i = shooter.down_crossings(t, x, mode)
    return x[i[t[i] > 1e-6]]


def return_map_jacobian(shooter, x0, period, scale, rel, **simulate_options):
    """Central differences (steps ``rel * scale``) of the first return to the section, in its coordinates."""
    keep = shooter.keep
    J = np.zeros((len(keep), len(keep)))
    for j, i in enumerate(keep):
        h = rel * scale[i]
        ends = []
        for s in (1, -1):
            x = np.array(x0, dtype=float)
            x[i] += s * h
            ends.append(section_returns(shooter, x, 1.5 * period, **simulate_options)[0][keep])
        J[:, j] = (ends[0] - ends[1]) / (2 * h)
    return J
