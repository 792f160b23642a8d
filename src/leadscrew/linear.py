"""Linear models about steady sliding, their eigen-structure and stability verdict."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from . import polynomials
from .errors import ParameterError

if TYPE_CHECKING:  # pragma: no cover
    import control

    from .params import Drive

__all__ = ["LinearModel", "ModalAnalysis"]


#: Real parts within this fraction of the largest eigenvalue magnitude are rounding:
#: the eigenvalues then do not decide between stable, marginal and unstable.
EIGEN_RTOL = 1e-6


def reconcile_verdict(exact: str | None, eigenvalues: NDArray) -> str:
    """The verdict shown: the exact test's, checked against the eigenvalues it summarizes.

    The exact polynomial test decides, unless its quantities were within tolerance of
    zero ("marginal") while the eigenvalues clearly decide (then they do), or it
    contradicts clear eigenvalues, or either is not finite: then "undetermined", so
    that a verdict never contradicts the table of eigenvalues printed with it.

    Parameters
    ----------
    exact : str or None
        Verdict of :func:`leadscrew.polynomials.classify`; None when it could not be
        evaluated (coefficients not finite).
    eigenvalues : ndarray of complex
        Eigenvalues of the same model [1/s].
    """
    ev = np.asarray(eigenvalues)
    if exact is None or ev.size == 0 or not np.all(np.isfinite(ev)):
        return "undetermined"
    scale = float(np.max(np.abs(ev)))
    a = float(np.max(ev.real))
    tol = EIGEN_RTOL * scale
    clear = "unstable" if a > tol else "stable" if a < -tol else None
    if clear is None or clear == exact:
        return exact
    return clear if exact == "marginal" else "undetermined"


@dataclass(frozen=True)
class ModalAnalysis:
    """Eigen-structure and stability verdict of a linear model.

    Attributes
    ----------
    eigenvalues : ndarray of complex, shape (2n,)
        Eigenvalues [1/s], sorted by ascending natural frequency, then by
        descending imaginary part.
    frequencies_hz : ndarray, shape (2n,), [Hz]
        Damped natural frequencies ``abs(lambda.imag) / (2 pi)``.
    natural_frequencies_hz : ndarray, shape (2n,), [Hz]
        Undamped natural frequencies ``abs(lambda) / (2 pi)``.
    damping_ratios : ndarray, shape (2n,), [-]
        ``-lambda.real / abs(lambda)``; negative for a growing mode.
    spectral_abscissa : float
        Largest real part [1/s].
    verdict : str
        "stable", "marginal" or "unstable", from the exact polynomial test
        (:func:`leadscrew.polynomials.classify`), not from the sign of a rounded
        real part; where that test's quantities are within tolerance of zero the
        eigenvalues decide when they are clear, and where the two contradict each
        other or are not finite, "undetermined" (:func:`reconcile_verdict`).
    characteristic_polynomial : ndarray, shape (2n + 1,)
        Coefficients of det(s^2 M + s C + K), highest power first.
    """

    eigenvalues: NDArray[np.complex128]
    frequencies_hz: NDArray[np.float64]
    natural_frequencies_hz: NDArray[np.float64]
    damping_ratios: NDArray[np.float64]
    spectral_abscissa: float
    verdict: str
    characteristic_polynomial: NDArray[np.float64]

    @property
    def stable(self) -> bool:
        """True when the verdict is "stable" (asymptotically)."""
        return self.verdict == "stable"


@dataclass(frozen=True, eq=False)
class LinearModel:
    """A linearized lead screw model: x' = A x + B u, y = C x + D u.

    States are the chapter's deviation coordinates about steady sliding, inputs and
    outputs physical deviations (SI units, see the ``*_units`` attributes).

    Attributes
    ----------
    model : str
        Name of the model ("threads", "supports" or "3dof").
    drive : Drive
        The drive it was linearized for.
    A, B, C, D : ndarray
        State-space matrices, shapes (ns, ns), (ns, 3), (p, ns), (p, 3).
    state_names, input_names, output_names : tuple of str
    state_units, input_units, output_units : tuple of str
    second_order : tuple of ndarray or None
        (M, C, K) in the chapter's coordinates, when built in closed form.
    """

    model: str
    drive: Drive
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    input_units: tuple[str, ...]
    output_names: tuple[str, ...]
    output_units: tuple[str, ...]
    second_order: tuple[NDArray, NDArray, NDArray] | None = field(default=None, repr=False)

    @property
    def eigenvalues(self) -> NDArray[np.complex128]:
        """Eigenvalues of A [1/s], sorted as in :class:`ModalAnalysis`."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((-ev.imag, np.abs(ev)))]

    def characteristic_polynomial(self) -> NDArray[np.float64]:
        """Coefficients of the characteristic polynomial, highest power first.

        From (M, C, K) by exact polynomial arithmetic when available, so that
        structural zeros (no damping) are exact; otherwise from A.
        """
        if self.second_order is not None:
            return polynomials.characteristic_polynomial(*self.second_order)
        return np.real(np.poly(self.A))

    def analyze(self) -> ModalAnalysis:
        """Eigenvalues, frequencies, damping ratios and the stability verdict."""
        with np.errstate(all="ignore"):
            try:
                ev = self.eigenvalues
            except (np.linalg.LinAlgError, ValueError):
                ev = np.full(self.A.shape[0], np.nan + 0j)
            mag = np.abs(ev)
            zeta = np.where(mag > 0, -ev.real / np.where(mag > 0, mag, 1.0), 0.0)
            poly = self.characteristic_polynomial()
            code = polynomials.classify(poly) if np.all(np.isfinite(poly)) else None
        exact = None if code is None else polynomials.VERDICTS[int(code)]
        verdict = reconcile_verdict(exact, ev)
        return ModalAnalysis(
            eigenvalues=ev,
            frequencies_hz=np.abs(ev.imag) / (2 * np.pi),
            natural_frequencies_hz=mag / (2 * np.pi),
            damping_ratios=zeta,
            spectral_abscissa=float(np.max(ev.real)) if ev.size else float("nan"),
            verdict=verdict,
            characteristic_polynomial=poly,
        )

    # ------------------------------------------------------------ exports
    def channel(self, input: str, output: str):
        """One input-output channel as a SISO ``control.StateSpace``.

        Parameters
        ----------
        input : str
            One of :attr:`input_names` (theta_i [rad], R [N], T_d [N m]).
        output : str
            One of :attr:`output_names` (theta [rad], x [m], N [N], x1 [m]).

        Returns
        -------
        control.StateSpace

        Raises
        ------
        ParameterError
            For a name the model does not have.
        """
        for name, names, what in ((input, self.input_names, "input"), (output, self.output_names, "output")):
            if name not in names:
                raise ParameterError(what, f"{name!r} is not one of {', '.join(names)}")
        return self.to_statespace()[self.output_names.index(output), self.input_names.index(input)]

    def to_statespace(self) -> control.StateSpace:
        """The model as a named :class:`control.StateSpace`.

        States, inputs and outputs carry the names of this object, so the result
        works directly with ``control.interconnect``, ``poles``, ``nyquist_plot``
        and ``stability_margins``.

        Examples
        --------
        >>> import leadscrew
        >>> sys = leadscrew.CompliantThreads().linearize().to_statespace()
        >>> sys.input_labels
        ['theta_i', 'R', 'T_d']
        """
        import control

        return control.ss(
            self.A, self.B, self.C, self.D,
            states=list(self.state_names), inputs=list(self.input_names),
            outputs=list(self.output_names), name=f"leadscrew_{self.model}",
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form: matrices as nested lists, names, units and the drive."""
        return {
            "model": self.model,
            "parameters": {k: float(v) for k, v in self.drive.as_dict().items()},
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "state_names": list(self.state_names),
            "state_units": list(self.state_units),
            "input_names": list(self.input_names),
            "input_units": list(self.input_units),
            "output_names": list(self.output_names),
            "output_units": list(self.output_units),
        }

    def save(self, path: str | Path, *, format: str | None = None) -> Path:
        """Write A, B, C, D and the names to ``.mat`` (for MATLAB's ``ss``) or JSON.

        Parameters
        ----------
        path : str or Path
            Output file.
        format : {"mat", "json"}, optional
            Taken from the file suffix when omitted.

        Notes
        -----
        In MATLAB: ``s = load('f.mat'); sys = ss(s.A, s.B, s.C, s.D, 'StateName',
        cellstr(s.state_names), 'InputName', cellstr(s.input_names), 'OutputName',
        cellstr(s.output_names))``.
        """
        path = Path(path)
        fmt = format or path.suffix.lstrip(".").lower()
        data = self.to_dict()
        if fmt == "json":
            path.write_text(json.dumps(data, indent=2) + "\n")
        elif fmt == "mat":
            from scipy.io import savemat

            # matrices as doubles, names as cell arrays (object arrays), parameters as a struct
            mat = {k: np.asarray(data[k], dtype=float) for k in ("A", "B", "C", "D")}
            mat |= {k: np.array(v, dtype=object) for k, v in data.items() if k.endswith(("_names", "_units"))}
            mat |= {"model": data["model"], "parameters": data["parameters"]}
            savemat(path, mat)
        else:
            raise ParameterError("format", f"must be 'mat' or 'json', got {fmt!r}")
        return path
