"""Figures of periodic orbits: the orbit in the y1-y1' plane, Floquet multipliers, continuation branches."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._base import PlotHandle, new_axes

__all__ = ["plot_orbit", "plot_multipliers", "plot_branch"]


def plot_multipliers(multipliers: Any, ax: Any = None, *, label: str = "multipliers") -> PlotHandle:
    """Floquet multipliers in the complex plane with the unit circle.

    Parameters
    ----------
    multipliers : array_like of complex
        The nontrivial multipliers.
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure when omitted.
    label : str
        Legend entry of the multipliers.

    Returns
    -------
    PlotHandle
        ``lines``: the unit circle, the multipliers.
    """
    fig, axes = new_axes(ax)
    ax = axes.flat[0]
    phi = np.linspace(0, 2 * np.pi, 361)
    (circle,) = ax.plot(np.cos(phi), np.sin(phi), color="0.5", lw=1, label="unit circle")
    z = np.asarray(multipliers, dtype=complex)
    (pts,) = ax.plot(z.real, z.imag, "o", color="tab:red", ms=6, label=label, linestyle="none")
    ax.plot([1.0], [0.0], "+", color="k", ms=10, label="trivial multiplier 1 (set apart)")
    r = max(1.15, float(np.abs(z).max(initial=0.0)) * 1.1)
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.85", lw=0.8, zorder=0)
    ax.axvline(0, color="0.85", lw=0.8, zorder=0)
    ax.set_xlabel("Re multiplier [-]")
    ax.set_ylabel("Im multiplier [-]")
    ax.legend(loc="upper left", fontsize="small")
    return PlotHandle(fig, axes, [circle, pts])


def plot_orbit(orbit: Any, ax: Any = None) -> PlotHandle:
    """A periodic orbit in the y1-y1' plane with its stick segments marked, and its multipliers.

    Parameters
    ----------
    orbit : PeriodicOrbit
        The orbit (``t``, ``y``, ``mode`` samples over one period).
    ax : array of two matplotlib Axes, optional
        Phase-plane and complex-plane axes; a new 1 x 2 figure when omitted.

    Returns
    -------
    PlotHandle
        ``lines``: the slip part, the stick part, the Poincare points, the unit circle,
        the multipliers.
    """
    fig, axes = new_axes(ax, ncols=2, figsize=(11.0, 4.6))
    a0, a1 = axes.flat[0], axes.flat[1]
    names = list(orbit.state_names)
    lines = []
    if orbit.y.size:
        y1, y1d = orbit.y[:, names.index("y1")], orbit.y[:, names.index("y1dot")]
        slip = np.where(orbit.mode != 0, y1d, np.nan)
        stick = np.where(orbit.mode == 0, y1d, np.nan)
        lines += a0.plot(y1, slip, color="tab:blue", lw=1.2, label="slip")
        lines += a0.plot(y1, stick, color="tab:orange", lw=3.0, label="stick (y1' = -Omega)")
        p = np.asarray(orbit.poincare)
        lines += a0.plot(p, np.zeros_like(p), "ks", ms=5, label="Poincare points (y1' = 0)",
                         linestyle="none")
        a0.plot([orbit.x0[names.index("y1")]], [0.0], "r*", ms=11, label="start (y1' = 0, downwards)")
        a0.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize="small")
    a0.axhline(0, color="0.85", lw=0.8, zorder=0)
    a0.set_xlabel("y1 [rad]")
    a0.set_ylabel("y1' [rad/s]")
    state = "stable" if orbit.stable else "unstable"
    title = (f"{orbit.model}: orbit, T = {orbit.period_s * 1e3:.4g} ms, {orbit.period_k} return(s), "
             f"{'/'.join(orbit.sequence)}, {state}" if orbit.success else f"no orbit: {orbit.message[:60]}")
    a0.set_title(title, fontsize="medium")
    h = plot_multipliers(orbit.multipliers, ax=a1)
    a1.set_title("Floquet multipliers (nontrivial)", fontsize="medium")
    return PlotHandle(fig, axes, lines + h.lines)


def _switched(result: Any) -> dict[int, int]:
    """Branch id -> period multiple (2, 4, ...) of the branches switched to at period doublings and of
    the branches continuing them past sequence changes."""
    out: dict[int, int] = {}
    for b in sorted(result.bifurcations, key=lambda b: b.get("to_branch", -1)):
        if b.get("branch_switched"):
            out[int(b["to_branch"])] = 2 * out.get(int(b.get("from_branch", 0)), 1)
        elif b.get("from_branch") in out and "to_branch" in b:
            out[int(b["to_branch"])] = out[int(b["from_branch"])]
    return out


def _k_colour(k: int) -> str:
    """Line colour of a branch of period-k orbits (returns to the section per period)."""
    return {1: "tab:blue", 2: "tab:red", 4: "tab:purple"}.get(k, "tab:brown")


def plot_branch(result: Any, ax: Any = None, *, brute: Any = None, title: str | None = None) -> PlotHandle:
    """Continuation branch: Poincare points of the orbits (stable solid, unstable dashed), bifurcations.

    Parameters
    ----------
    result : ContinuationResult
        The branch.
    ax : array of two matplotlib Axes, optional
        Axes for the Poincare diagram and the largest multiplier modulus; a new figure
        when omitted.
    brute : BifurcationResult, optional
        Brute-force Poincare points of the same family, drawn underneath in grey.
    title : str, optional
        Figure title.

    Returns
    -------
    PlotHandle
        ``lines``: the branch curves, then the bifurcation markers.

    Notes
    -----
    Each branch is drawn in the order of its points (arclength order, through folds),
    one line per sorted Poincare value; branches of period-k orbits switched to at a
    period doubling (all their Poincare values per point) in their own colour and key.
    """
    fig, axes = new_axes(ax, nrows=2, figsize=(8.0, 7.0), sharex=True)
    a0, a1 = axes.flat[0], axes.flat[1]
    lines = []
    if brute is not None:
        pairs = zip(brute.values, brute.poincare, strict=True)
        x = np.concatenate([np.full(np.size(p), v) for v, p in pairs])
        y = np.concatenate([np.asarray(p, dtype=float) for p in brute.poincare])
        a0.plot(x, y, ".", color="0.6", ms=2.5, label="brute force (simulation, Poincare points)",
                linestyle="none")
    values = np.asarray(result.values, dtype=float)
    if values.size:
        count = np.array([len(p) for p in result.poincare])
        stable = np.asarray(result.stable, dtype=bool)
        branch = np.asarray(result.branch)
        switched = _switched(result)
        labelled = set()
        # runs of equal section count (a line per sorted Poincare value) and equal stability; a run is
        # extended by the next point of the same count so that a stability change stays connected
        start = 0
        for i in range(1, values.size + 1):
            same_branch = i < values.size and branch[i] == branch[start]
            if same_branch and count[i] == count[start] and stable[i] == stable[start]:
                continue
            stop = i + 1 if same_branch and count[i] == count[start] else i
            P = np.array([np.sort(result.poincare[q]) for q in range(start, stop)])
            flag = bool(stable[start])
            k = switched.get(int(branch[start]), 1)
            name = ("stable" if flag else "unstable") + (" orbit" if k == 1 else f" period-{k} orbit")
            for j in range(P.shape[1]):
                lines += a0.plot(values[start:stop], P[:, j], "-" if flag else "--", color=_k_colour(k),
                                 lw=1.4, label=name if name not in labelled else None)
                labelled.add(name)
            start = i
        rho = np.array([abs(m[0]) if len(m) else np.nan for m in result.multipliers])
        # per branch, runs of equal stability (each extended by the next point to stay connected), keyed
        # once per period multiple (its colour)
        for b in np.unique(branch):
            idx = np.flatnonzero(branch == b)
            cut = np.flatnonzero(np.diff(stable[idx].astype(int))) + 1
            k = switched.get(int(b), 1)
            name = "largest |multiplier|" + ("" if k == 1 else f", period-{k} orbit")
            for run in np.split(idx, cut):
                ext = idx[idx <= min(run[-1] + 1, idx[-1])]
                ext = ext[ext >= run[0]]
                lines += a1.plot(values[ext], rho[ext], "-" if stable[run[0]] else "--", color=_k_colour(k),
                                 lw=1.2, label=name if name not in labelled else None)
                labelled.add(name)
        a1.axhline(1.0, color="k", lw=0.8)
    colors = {"period-doubling": "tab:red", "fold": "tab:green", "torus": "tab:purple",
              "sequence-change": "tab:orange", "end": "k"}
    seen = set()
    for b in result.bifurcations:
        kind = b["type"]
        lab = kind if kind not in seen else None
        seen.add(kind)
        lines.append(a0.axvline(b["value"], color=colors.get(kind, "k"), lw=1, ls=":", label=lab))
        a1.axvline(b["value"], color=colors.get(kind, "k"), lw=1, ls=":")
    a0.set_ylabel("y1 at y1' = 0 [rad]")
    a1.set_ylabel("largest |multiplier| [-]")
    a1.set_xlabel(f"{result.param} [{result.unit}]")
    a0.legend(loc="best", fontsize="small")
    a1.legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    return PlotHandle(fig, axes, lines)
