"""The chapter's closed-form stability conditions (Sects. 7.2 and 7.3).

Every function takes a :class:`~leadscrew.params.Drive`, possibly batched, and
returns NumPy arrays of the drive's shape, so the conditions evaluate over whole
parameter grids at once. Equation numbers refer to Chapter 7.

The chapter holds the friction coefficient constant. With velocity-dependent friction
these forms use the steady-sliding coefficient ``mu_ss`` (:attr:`Drive.mu_ss`) and are
exact only where its slope ``mu'_ss`` is zero; the models then do not offer them
(:meth:`LeadScrewModel.routh_hurwitz` returns None) and the characteristic polynomial
decides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .params import Drive

__all__ = [
    "UndampedThreads",
    "undamped_threads",
    "flutter_kc",
    "RouthHurwitz",
    "routh_hurwitz_threads",
    "routh_hurwitz_supports",
    "mtilde1",
]


@dataclass(frozen=True)
class UndampedThreads:
    """Frequency equation of the undamped compliant-thread model, (7.19)-(7.26).

    det(K2 - w^2 M2) = a4 w^4 + a2 w^2 + a0.

    Attributes
    ----------
    a4 : ndarray, [kg^2 m^4]
    a2 : ndarray, [kg m^2 N m/rad]
    a0 : ndarray, [(N m/rad)^2]
    discriminant : ndarray
        a2^2 - 4 a0 a4; negative means complex w^2: flutter (7.22).
    divergence_like : ndarray of bool
        a2 > 0, condition (7.21): the squared frequencies have negative real parts.
    flutter : ndarray of bool
        discriminant < 0, condition (7.22): mode coupling.
    unstable : ndarray of bool
        Either condition.
    """

    a4: NDArray
    a2: NDArray
    a0: NDArray

    @property
    def discriminant(self) -> NDArray:
        return self.a2**2 - 4.0 * self.a0 * self.a4

    @property
    def divergence_like(self) -> NDArray:
        return np.asarray(self.a2 > 0)

    @property
    def flutter(self) -> NDArray:
        return np.asarray(self.discriminant < 0)

    @property
    def unstable(self) -> NDArray:
        return self.divergence_like | self.flutter


def _D(d: Drive):
    """D = I (1 + mu s tan lam) + mbar (1 - mu s cot lam), eq. (7.35) [kg m^2]."""
    ms, t = d.mu_ss * d.s, d.tan_lam
    return d.I * (1 + ms * t) + d.mbar * (1 - ms / t)


def undamped_threads(drive: Drive) -> UndampedThreads:
    """Coefficients of the undamped frequency equation (damping of ``drive`` ignored).

    a2 = -(kbar_c D + k mbar) = -kbar_c (1 + mu s tan lam) G0 - k mbar, which is the
    form (7.23)-(7.24) in terms of G0.

    Parameters
    ----------
    drive : Drive
        The drive, possibly batched (array-valued parameters broadcast).

    Returns
    -------
    UndampedThreads
    """
    d = drive
    ms, t = d.mu_ss * d.s, d.tan_lam
    kb = d.kbar_c
    a4 = d.mbar * d.I
    a2 = kb * d.mbar / t * (ms - t) - kb * d.I * (1 + ms * t) - d.k * d.mbar
    a0 = d.k * kb * (1 + ms * t)
    return UndampedThreads(*np.broadcast_arrays(a4, a2, a0))


def flutter_kc(drive: Drive) -> tuple[NDArray, NDArray]:
    """Roots in kc of the undamped flutter boundary (7.25)-(7.26).

    b1 kbar_c^2 + b2 k kbar_c + b3 k^2 = 0 with b1 = D^2,
    b2 = 2 mbar (mbar (1 - mu s cot lam) - I (1 + mu s tan lam)), b3 = mbar^2.

    Parameters
    ----------
    drive : Drive
        The drive, possibly batched (array-valued parameters broadcast).

    Returns
    -------
    kc_low, kc_high : ndarray, [N/m]
        The undamped model flutters for kc_low < kc < kc_high; NaN where the
        boundary has no positive real root (no mode coupling at any kc).
    """
    d = drive
    ms, t = d.mu_ss * d.s, d.tan_lam
    b1 = _D(d) ** 2
    b2 = 2 * d.mbar * (d.mbar * (1 - ms / t) - d.I * (1 + ms * t))
    b3 = d.mbar**2
    disc = b2**2 - 4 * b1 * b3
    with np.errstate(invalid="ignore"):
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    scale = d.k / (2 * b1) / (d.rm**2 * np.sin(d.lam) ** 2)
    lo, hi = (-b2 - root) * scale, (-b2 + root) * scale
    ok = (lo > 0) & (hi > 0)
    return np.where(ok, lo, np.nan), np.where(ok, hi, np.nan)


@dataclass(frozen=True)
class RouthHurwitz:
    """Routh-Hurwitz quantities D1..D5 of a 2-DOF model.

    The damped model is asymptotically stable iff all of D1..D5 are positive; the
    initial instability boundary is D5 = 0 (7.36, 7.49) or, for the support model,
    D1 = 0 (7.48, the kinematic constraint).

    Attributes
    ----------
    coefficients : ndarray, shape (..., 5)
        a4, a3, a2, a1, a0 of the characteristic polynomial (as written in the
        chapter, up to a positive factor).
    D1, D2, D3, D4, D5 : ndarray
    """

    coefficients: NDArray
    D1: NDArray
    D2: NDArray
    D3: NDArray
    D4: NDArray
    D5: NDArray

    @property
    def stable(self) -> NDArray:
        """True where all of D1..D5 are positive (asymptotic stability)."""
        return (self.D1 > 0) & (self.D2 > 0) & (self.D3 > 0) & (self.D4 > 0) & (self.D5 > 0)


def routh_hurwitz_threads(drive: Drive) -> RouthHurwitz:
    """Quantities (7.30)-(7.34) of the damped compliant-thread model.

    Parameters
    ----------
    drive : Drive
        The drive, possibly batched (array-valued parameters broadcast).

    Returns
    -------
    RouthHurwitz
    """
    d = drive
    ms, t = d.mu_ss * d.s, d.tan_lam
    kb, cb, mb = d.kbar_c, d.cbar_c, d.mbar
    D = _D(d)
    a4 = d.I * mb
    a3 = cb * D + d.c * mb
    a2 = kb * D + d.k * mb + d.c * cb * (1 + ms * t)
    a1 = (d.c * kb + cb * d.k) * (1 + ms * t)
    a0 = d.k * kb * (1 + ms * t)
    # the chapter writes (7.34) without the positive factor (1 + mu s tan lam)
    return _routh_hurwitz(a4, a3, a2, a1, a0, factor=1 + ms * t)


def _routh_hurwitz(a4, a3, a2, a1, a0, *, factor=1.0) -> RouthHurwitz:
    """D1..D5 of a quartic: D4 = a3 a2 - a4 a1, D5 = (D4 a1 - a0 a3^2) / factor."""
    D4 = a3 * a2 - a4 * a1
    D5 = (D4 * a1 - a0 * a3**2) / factor
    coeffs = np.stack(np.broadcast_arrays(a4, a3, a2, a1, a0), axis=-1)
    return RouthHurwitz(coeffs, *np.broadcast_arrays(a4, a3, a2, D4, D5))


def routh_hurwitz_supports(drive: Drive) -> RouthHurwitz:
    """Quantities (7.38)-(7.42) of the support model (polynomial / rm^2 tan^2 lam).

    Parameters
    ----------
    drive : Drive
        The drive, possibly batched (array-valued parameters broadcast).

    Returns
    -------
    RouthHurwitz
    """
    d = drive
    t = d.tan_lam
    G0 = d.G0
    a4 = d.I * (d.m + d.m1) - d.m * d.m1 * d.xi0 * d.rm**2 * t
    a3 = d.c * (d.m + d.m1) + d.c1 * G0
    a2 = d.k * (d.m + d.m1) + d.c * d.c1 + d.k1 * G0
    a1 = d.k * d.c1 + d.c * d.k1
    a0 = d.k * d.k1
    return _routh_hurwitz(a4, a3, a2, a1, a0)


def mtilde1(drive: Drive) -> NDArray:
    """Equivalent mass m~1 of (7.43)-(7.47) [kg].

    m~1 = (1 / (cos^2 lam (1 + mu s tan lam)) - 1) m; small and negative for a
    self-locking drive with R Omega > 0.

    Parameters
    ----------
    drive : Drive
        The drive, possibly batched (array-valued parameters broadcast).

    Returns
    -------
    ndarray, [kg]
    """
    d = drive
    return (1.0 / (np.cos(d.lam) ** 2 * (1 + d.mu_ss * d.s * d.tan_lam)) - 1.0) * d.m
