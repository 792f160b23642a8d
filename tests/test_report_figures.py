"""Keys and honest drawing in the sweep figures: decaying transients, the white lines of Fig. 7.15.

Synthetic sweeps (plain namespaces with the attributes the plots read) stand in for the
long nonlinear runs: a decaying oscillation, a steady one, and an amplitude map with its
linear boundary and the two lines of Fig. 7.16.
"""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib
import numpy as np

from leadscrew.plotting.bifurcation import decaying, plot_amplitude_map, plot_bifurcation

matplotlib.use("Agg")


def _sweep():
    t = np.arange(200)
    steady = 0.05 * np.where(t % 2, 1.0, -1.0)               # a limit cycle: maxima and minima repeat
    fading = 0.05 * np.exp(-t / 60.0) * np.where(t % 2, 1.0, -1.0)  # Re lambda < 0: shrinking extrema
    values = np.array([1.0, 2.0, 3.0, 2.2])
    linear = SimpleNamespace(values=values[:3], unstable=[(1.5, 2.5)], frequencies_hz=np.full((3, 2), 90.0),
                             real_parts=np.array([[-2.0, -50.0], [5.0, -60.0], [-2.0, -50.0]]))
    # the last point shrinks too, but steady sliding is unstable there: it settles on another vibration
    return SimpleNamespace(values=values, poincare=[fading, steady, fading, fading], success=np.ones(4, bool),
                           amplitude_rad=np.full(4, 0.05),
                           dominant_frequency_hz=np.array([90.0, 95.0, 90.0, 92.0]), linear=linear,
                           param="kc",
                           unit="N/m")


def test_decaying_transients_are_not_drawn_as_steady_vibration():
    res = _sweep()
    assert decaying(res).tolist() == [True, False, True, False]
    h = plot_bifurcation(res)
    a, b, c = h.axes.flat
    keyed_a = [t.get_text() for t in a.get_legend().get_texts()]
    assert keyed_a == ["y1 at y1' = 0, steady state", "decaying transient",
                       "steady sliding unstable (linear)"]
    steady_pts = a.get_lines()[0]
    assert set(np.asarray(steady_pts.get_xdata())) == {2.0, 2.2}  # the points in the unstable band in black
    dom = b.get_lines()[0]
    np.testing.assert_array_equal(np.isnan(np.asarray(dom.get_ydata(), float)), [True, False, True, False])
    assert "frequency of a decaying transient" in [t.get_text() for t in b.get_legend().get_texts()]
    assert [t.get_text() for t in c.get_legend().get_texts()] == ["Re λ of the modes"]


def test_the_white_lines_of_the_amplitude_map_have_a_key():
    x, y = np.geomspace(1e-5, 1e-3, 6), np.geomspace(1.0, 1e3, 5)
    sa = (np.log10(y) - 1.5)[:, None] * np.ones((5, 6))  # boundary at cc = 10^1.5
    amap = SimpleNamespace(x_values=x, y_values=y, mean_amplitude_rad=np.abs(sa) * 0.01,
                           linear_abscissa=sa, linear_x_values=x, linear_y_values=y,
                           errors=[[None] * 6 for _ in range(5)], x_param="c", y_param="cc",
                           x_unit="N m s/rad", y_unit="N s/m")
    h = plot_amplitude_map(amap, row=2, column=3)
    legend = h.axes.flat[0].get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts == ["linear stability boundary (Re λ_max = 0)", "cc = 31.6 N s/m", "c = 0.000158 N m s/rad"]
    assert [ln.get_color() for ln in legend.get_lines()] == ["w", "w", "w"]
    assert legend.get_frame().get_facecolor()[:3] != (1.0, 1.0, 1.0)  # white keys on a dark box
