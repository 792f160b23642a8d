"""Root locus and Nyquist in a physical parameter: the loop L(s) = a1(s) / a0(s).

Each of kc, cc, k, c, k1, c1, m, m1 and mu (except mu in the support model, which
enters through xi0) enters the linear model as a rank-one affine term (the physics
page, 'Stability conditions'), so the characteristic polynomial is ``a0(s) + p a1(s)``. Its roots are then the
closed-loop poles of the loop gain ``L = a1 / a0`` under the gain ``p``: the root
locus of L in the gain *is* the eigenvalue locus in the parameter, and the Nyquist
plot of L crosses the negative real axis at ``-1 / p*`` for every value ``p*`` at
which an eigenvalue pair sits on the imaginary axis (a stability boundary).
:func:`parameter_loop` detects the affinity numerically, so it works for any
parameter that has it (the inertia ``I`` too) and refuses the others clearly.

With velocity-dependent friction (the physics page, :ref:`physics-friction`) the slope
term ``|N_ss| mu'_ss g L^T`` is rank one in ``mu'_ss`` at fixed ``mu_ss``, but no drive
parameter moves ``mu'_ss`` alone: ``mu_v``, ``mu_s``, ``v_s`` and ``Omega`` all change
``mu_ss`` too, which enters ``N_ss = (R - F0 s) / r20``, ``xi0`` and the matrices
nonlinearly, so none of them is a loop gain (the tracked locus of
:func:`leadscrew.loci.eigenvalue_loci` covers them). With a slope ``mu`` loses the
structure (it now multiplies ``|N_ss|``, a rational function of it), while ``R`` and
``F0``, which enter the constant-friction model only through the sign s, gain it: the
slope term is proportional to ``|R - F0 s|``. The stiffnesses, dampings, masses and
``I`` keep it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import polynomials
from ._grid import batched_model, check_parameter, grid_edges
from ._json import finite_or_none
from .errors import ParameterError
from .linear import LinearModel
from .models import LeadScrewModel
from .params import DEFAULTS, UNITS

__all__ = ["ParameterLoop", "NyquistCrossings", "ParameterMargins", "parameter_loop"]

#: Multiples of the reference value at which the characteristic polynomial is sampled
#: to fit and check the affine form.
_SAMPLES = (0.55, 0.8, 1.0, 1.3, 1.75)
#: Coefficients may deviate from the affine fit by this much relative to their own
#: magnitude over the samples: rounding of the exact polynomial arithmetic is ~1e-15,
#: a nonlinear dependence (mu through xi0, lam_deg, rm) is of order one.
_AFFINE_RTOL = 1e-9
#: The span around the nominal value searched by :meth:`ParameterLoop.margins`.
_MARGIN_SPAN = 1e4


@dataclass(frozen=True)
class NyquistCrossings:
    """Crossings of the negative real axis by the Nyquist plot of L.

    Attributes
    ----------
    omega : ndarray, shape (k,), [rad/s]
        Frequencies of the crossings, increasing.
    p_star : ndarray, shape (k,), [unit of the parameter]
        Parameter values -1 / L(i omega) > 0 at which ``a0 + p a1`` has the roots
        ``+- i omega``: candidate stability boundaries.
    boundary : ndarray of bool, shape (k,)
        True where the verdict actually changes at ``p_star`` (another unstable
        pair can keep the system unstable on both sides).
    conservative : bool
        True for an undamped loop: L(i omega) is real at every omega, the Nyquist
        plot lies on the real axis and the boundaries are frequency coalescences,
        not crossings (``omega`` and ``p_star`` are then empty; use ``margins``).
    """

    omega: NDArray[np.float64]
    p_star: NDArray[np.float64]
    boundary: NDArray[np.bool_]
    conservative: bool

    @property
    def frequency_hz(self) -> NDArray[np.float64]:
        """Crossing frequencies omega / (2 pi) [Hz]."""
        return self.omega / (2 * np.pi)


@dataclass(frozen=True)
class ParameterMargins:
    """How far the parameter can move from its nominal value before the verdict changes.

    Attributes
    ----------
    param, unit : str
    nominal : float, [unit]
    stable : bool
        Whether the nominal design is asymptotically stable (if not, the margins say
        how far to move to become stable).
    lower, upper : float, [unit]
        Nearest stability boundary below / above the nominal value; NaN when there is
        none within a factor 1e4 of it.
    lower_factor, upper_factor : float
        ``lower / nominal`` and ``upper / nominal``: the gain margins of ``nominal * L``
        downwards and upwards.
    """

    param: str
    unit: str
    nominal: float
    stable: bool
    lower: float
    upper: float

    @property
    def lower_factor(self) -> float:
        return self.lower / self.nominal

    @property
    def upper_factor(self) -> float:
        return self.upper / self.nominal


@dataclass(frozen=True, eq=False)
class ParameterLoop:
    """The characteristic polynomial ``a0(s) + p a1(s)`` of a model as a feedback loop.

    Attributes
    ----------
    model : str
        Model name.
    param, unit : str
        The gain parameter ``p`` and its unit.
    nominal : float, [unit]
        Its value in the model's drive.
    a0, a1 : ndarray, shape (2 dof + 1,)
        Coefficients, highest power first, of the parts of the characteristic
        polynomial independent of and proportional to ``p``.
    loop : control.TransferFunction
        L(s) = a1(s) / a0(s) [1/unit]; its root locus under gain ``p`` is the
        eigenvalue locus. Improper (numerator of higher degree) for a mass that
        multiplies the highest power of s (``m`` in the thread model), in which case
        python-control's Nyquist contour omits the arc at infinity.
    """

    model: str
    param: str
    unit: str
    nominal: float
    a0: NDArray[np.float64]
    a1: NDArray[np.float64]
    loop: Any

    def polynomial(self, p: ArrayLike) -> NDArray[np.float64]:
        """Characteristic polynomials ``a0 + p a1`` for gains p.

        Parameters
        ----------
        p : array_like, [unit of the parameter]
            Gains (parameter values), any shape.

        Returns
        -------
        ndarray, shape p.shape + (2 dof + 1,)
            Coefficients, highest power first.
        """
        return self.a0 + np.asarray(p, dtype=float)[..., None] * self.a1

    def poles(self, p: ArrayLike) -> NDArray[np.complex128]:
        """Closed-loop poles (the model's eigenvalues) at gains p.

        Parameters
        ----------
        p : array_like, [unit of the parameter]
            Gains (parameter values), any shape.

        Returns
        -------
        ndarray of complex, shape p.shape + (2 dof,), [1/s]
        """
        a = np.atleast_2d(self.polynomial(p))
        out = np.array([np.roots(row) for row in a.reshape(-1, a.shape[-1])])
        return out.reshape(np.shape(p) + out.shape[-1:])

    def verdict(self, p: ArrayLike) -> NDArray[np.int_]:
        """Exact verdict (0 stable, 1 marginal, 2 unstable) at gains p.

        Parameters
        ----------
        p : array_like, [unit of the parameter]
            Gains (parameter values), any shape.
        """
        return polynomials.classify(self.polynomial(p))

    def root_locus(self, gains: ArrayLike | None = None):
        """python-control root locus map of the loop: ``control.PoleZeroData``.

        Parameters
        ----------
        gains : array_like, [unit], optional
            Parameter values; by default 400 log-spaced values over a factor 1e3
            either side of the nominal one. ``.loci[i]`` are the eigenvalues at
            ``gains[i]``.
        """
        import control

        if gains is None:
            gains = self.default_gains()
        return control.root_locus_map(self.loop, np.asarray(gains, dtype=float))

    def default_gains(self, n: int = 400) -> NDArray[np.float64]:
        """Log-spaced gains over a factor 1e3 either side of the nominal value [unit].

        Parameters
        ----------
        n : int, optional
            Number of gains.
        """
        p0 = self.nominal if self.nominal > 0 else abs(DEFAULTS[self.param]) or 1.0
        return np.geomspace(p0 * 1e-3, p0 * 1e3, n)

    def nyquist(self, omega: ArrayLike | None = None):
        """python-control Nyquist response of L: ``control.NyquistResponseData``.

        Parameters
        ----------
        omega : array_like, [rad/s], optional
            Frequencies; by default python-control's choice over the loop's poles
            and zeros, with the crossings added so that they lie on the curve.
        """
        import control

        if omega is None:
            c = self.crossings()
            roots = np.abs(np.concatenate([np.roots(self.a0), np.roots(self.a1)]))
            roots = roots[roots > 0]
            lo, hi = roots.min() / 30, roots.max() * 30
            omega = np.union1d(np.geomspace(lo, hi, 2000), c.omega)
        return control.nyquist_response(self.loop, np.asarray(omega, dtype=float),
                                        warn_encirclements=False)

    def crossings(self) -> NyquistCrossings:
        """Exact crossings of the negative real axis, ``L(i omega) = -1 / p*``.

        They are the positive real roots of Im(a1(i w) conj(a0(i w))) = 0, a
        polynomial in w, solved on a frequency scale set by the nominal roots and
        polished by Newton steps.
        """
        q = _im_cross_polynomial(self.a0, self.a1)  # lowest power first
        if not np.any(q):
            empty = np.zeros(0)
            return NyquistCrossings(empty, empty, np.zeros(0, bool), conservative=True)
        nominal = self.polynomial(self.nominal)
        scale = np.abs(nominal[-1] / nominal[0]) ** (1.0 / (nominal.size - 1))
        qs = q * scale ** np.arange(q.size)
        qs = np.trim_zeros(qs / np.abs(qs).max(), "b")
        x = np.roots(qs[::-1])
        x = x[(np.abs(x.imag) <= 1e-6 * np.abs(x)) & (x.real > 0)].real
        dq = np.polynomial.polynomial.polyder(qs)
        for _ in range(3):
            x = x - np.polynomial.polynomial.polyval(x, qs) / np.polynomial.polynomial.polyval(x, dq)
        w = np.unique(x * scale)
        s = 1j * w
        p = np.real(-np.polyval(self.a0, s) / np.polyval(self.a1, s))
        keep = np.isfinite(p) & (p > 0)
        w, p = w[keep], p[keep]
        unstable = [self.verdict(p * f) == polynomials.UNSTABLE for f in (1 - 1e-6, 1 + 1e-6)]
        return NyquistCrossings(w, p, unstable[0] != unstable[1], conservative=False)

    def margins(self) -> ParameterMargins:
        """Nearest stability boundaries below and above the nominal value.

        Found on the loop's own polynomial (exact verdict, bisected to 1e-10
        relative) over a factor 1e4 either side of the nominal value; this works for
        undamped loops too, whose boundaries are frequency coalescences.
        """
        p0 = self.nominal
        if p0 <= 0:
            raise ParameterError(self.param, f"margins need a positive nominal value, got {p0:g}")
        grid = np.geomspace(p0 / _MARGIN_SPAN, p0 * _MARGIN_SPAN, 1601)

        def unstable(p: NDArray) -> NDArray:
            return self.verdict(p) == polynomials.UNSTABLE

        edges = grid_edges(unstable(grid), grid, unstable)
        below, above = edges[edges < p0], edges[edges > p0]
        return ParameterMargins(
            self.param, self.unit, p0, bool(self.verdict(p0) == polynomials.STABLE),
            float(below.max()) if below.size else float("nan"),
            float(above.min()) if above.size else float("nan"),
        )

    def plot_locus(self, ax: Any = None, **kwargs: Any):
        """Root locus with the gain in the parameter's units.

        Parameters
        ----------
        ax : matplotlib Axes, optional
        **kwargs
            Passed to :func:`leadscrew.plotting.locus.plot_root_locus`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.locus import plot_root_locus

        return plot_root_locus(self, ax=ax, **kwargs)

    def plot_nyquist(self, ax: Any = None, **kwargs: Any):
        """Nyquist plot of L with the crossings annotated as p* values.

        Parameters
        ----------
        ax : matplotlib Axes, optional
        **kwargs
            Passed to :func:`leadscrew.plotting.locus.plot_nyquist`.

        Returns
        -------
        PlotHandle
        """
        from .plotting.locus import plot_nyquist

        return plot_nyquist(self, ax=ax, **kwargs)

    def summary(self) -> dict[str, Any]:
        """Plain data: loop coefficients, crossings and margins."""
        c = self.crossings()
        mg = self.margins()
        return {
            "model": self.model, "param": self.param, "unit": self.unit, "nominal": self.nominal,
            "numerator": self.a1.tolist(), "denominator": self.a0.tolist(),
            "conservative": c.conservative,
            "crossings": [
                {"p_star": float(p), "omega": float(w), "frequency_hz": float(w / 2 / np.pi),
                 "boundary": bool(b)}
                for p, w, b in zip(c.p_star, c.omega, c.boundary, strict=True)
            ],
            "margins": {"stable": mg.stable, **{k: finite_or_none(getattr(mg, k)) for k in
                                                ("lower", "upper", "lower_factor", "upper_factor")}},
        }


def _im_cross_polynomial(a0: NDArray, a1: NDArray) -> NDArray:
    """Coefficients (lowest first) in w of Im(a1(i w) * conj(a0(i w)))."""
    def parts(a: NDArray) -> tuple[NDArray, NDArray]:
        c = a[::-1]  # lowest first
        k = np.arange(c.size)
        ik = 1j ** k
        return np.where(k % 2 == 0, c * ik.real, 0.0), np.where(k % 2 == 1, c * ik.imag, 0.0)

    r0, i0 = parts(a0)
    r1, i1 = parts(a1)
    P = np.polynomial.polynomial
    return P.polysub(P.polymul(i1, r0), P.polymul(r1, i0))


def parameter_loop(model: LeadScrewModel, param: str) -> ParameterLoop:
    """Build L(s) = a1(s) / a0(s) for a rank-one affine parameter of ``model``.

    Parameters
    ----------
    model : LeadScrewModel
        Model with a single drive; the other parameters stay at its values.
    param : str
        The gain parameter, e.g. "kc", "cc", "mu" (thread and 3-DOF models), "k1".

    Returns
    -------
    ParameterLoop
        With ``a0 + p a1`` equal to the characteristic polynomial for every p.

    Raises
    ------
    ParameterError
        If ``param`` does not enter the model, does not change the characteristic
        polynomial (T0, and without a friction slope F0, R and Omega, which then enter
        only through their sign), or does not enter it affinely (mu in the support
        model or with a friction slope, rm, lam_deg, mu_s, v_s, mu_v; see the module
        notes): then
        :func:`leadscrew.loci.sweep` gives the tracked numeric locus instead.
    """
    import control

    check_parameter(model, param)
    p0 = float(getattr(model.drive, param))
    ref = abs(p0) if p0 != 0 else (abs(DEFAULTS[param]) or 1.0)
    samples = ref * np.asarray(_SAMPLES)
    try:
        poly = batched_model(model, param, samples).characteristic_polynomial()
    except ParameterError as exc:
        raise ParameterError(
            param, f"its values {samples[0]:.4g} .. {samples[-1]:.4g} about the nominal one, where the "
            f"rank-one affine structure is checked, break a rule of the drive ({exc})"
        ) from None
    i, j = 1, 3
    a1 = (poly[j] - poly[i]) / (samples[j] - samples[i])
    a0 = poly[i] - samples[i] * a1
    magnitude = np.abs(poly).max(axis=0)
    fit = a0 + samples[:, None] * a1
    if not np.all(np.abs(poly - fit) <= _AFFINE_RTOL * magnitude + 1e-300):
        raise ParameterError(
            param, f"does not enter the {model.name!r} model's characteristic polynomial as a rank-one "
            "affine term, so there is no loop L(s) with it as gain; leadscrew.loci.sweep (CLI: "
            "'leadscrew sweep') gives the tracked numeric eigenvalue locus instead"
        )
    if not np.any(np.abs(a1) > _AFFINE_RTOL * magnitude):
        raise ParameterError(
            param, f"does not change the {model.name!r} model's characteristic polynomial (it enters "
            "at most through its sign), so it has no root locus"
        )
    a1 = np.where(np.abs(a1) > _AFFINE_RTOL * magnitude, a1, 0.0)
    a0 = np.where(np.abs(a0) > _AFFINE_RTOL * magnitude, a0, 0.0)
    scale = np.abs(a0).max()
    loop = control.tf(np.trim_zeros(a1 / scale, "f"), np.trim_zeros(a0 / scale, "f"),
                      name=f"L_{param}", inputs="e", outputs=f"{param}*L")
    return ParameterLoop(model.name, param, UNITS[param], p0, a0, a1, loop)


def __getattr__(name: str) -> Any:
    """``siso_channel`` of 0.1, for one release, with a warning: use :meth:`LinearModel.channel`."""
    if name == "siso_channel":
        import warnings

        warnings.warn("leadscrew.locus.siso_channel is deprecated and will be removed in 0.3: use "
                      "LinearModel.channel(input, output)", DeprecationWarning, stacklevel=2)
        return LinearModel.channel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
