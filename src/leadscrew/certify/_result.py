"""The certificate: its verdict, leaf boxes, margins, summary, file and figure."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.box import UncertaintyBox, margins
from ..errors import LeadscrewError
from ..models import LeadScrewModel, get_model
from ..params import Drive

__all__ = ["CERTIFIED", "VIOLATED", "UNDECIDED", "LEAF_STATUSES", "FORMAT", "Certificate", "CertificateError"]

CERTIFIED, VIOLATED, UNDECIDED = "certified", "violated", "undecided"
#: Outcome of a leaf box of the subdivision: proved stable, proved unstable throughout, open.
LEAF_STATUSES = ("stable", "unstable", "undecided")
#: File format tag of a saved certificate.
FORMAT = "leadscrew-certificate/1"


class CertificateError(LeadscrewError):
    """A certificate file does not prove what it states; the message says which check failed."""


# ---------------------------------------------------------------------- results
def _decay_rates(model: LeadScrewModel, box: UncertaintyBox, x: NDArray) -> NDArray:
    """-max Re(lambda) [1/s] at points x (k, d) or one point (d,), NumPy eigenvalues of the state matrix."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    return margins(model, {n: x[:, i] for i, n in enumerate(box.names)})[0]


def _finite(x: float | None) -> float | None:
    """None for a missing or non-finite number (strict JSON: an infinite growth rate at a
    singular mass matrix, the kinematic constraint (7.48))."""
    return x if x is not None and np.isfinite(x) else None


@dataclass(frozen=True)
class Certificate:
    """Outcome of :func:`certify` or :func:`certified_margin`: a proof, a witness, or what is open.

    Attributes
    ----------
    model : str
        Model name (:data:`leadscrew.models.MODELS`).
    drive : Drive
        The drive; the box's parameters replace its values.
    box : UncertaintyBox
        The uncertain parameters and their ranges (SI units).
    alpha : float, [1/s]
        Required decay rate: every eigenvalue must have real part below ``-alpha``.
    verdict : {"certified", "violated", "undecided"}
    witness : dict of str to float or None
        For "violated": a point of the box (SI units) whose eigenvalues have real
        part ``>= -alpha``.
    witness_abscissa : float or None, [1/s]
        Largest real part of the eigenvalues at the witness (NumPy).
    leaves_lo, leaves_hi : ndarray, shape (k, d)
        The leaf boxes of the subdivision (SI units); they tile the box unless the
        search stopped at a witness.
    leaves_status : tuple of str, length k
        Each leaf's outcome, one of :data:`LEAF_STATUSES`.
    boxes : int
        Boxes examined by the branch and bound.
    wall_s : float, [s]
        Wall time.
    margin_lower, margin_upper : float or None, [1/s]
        Certified bracket of the worst-case decay rate ``min -max Re(lambda)`` over the
        box (from :func:`certified_margin`): every point decays at least at
        ``margin_lower`` (this certificate proves it, ``alpha = margin_lower``), and
        ``margin_upper`` is attained at ``worst_point``.
    worst_point : dict of str to float or None
        Where ``margin_upper`` is attained (SI units).
    tol : float or None, [1/s]
        Requested width of the margin bracket.
    """

    model: str
    drive: Drive
    box: UncertaintyBox
    alpha: float
    verdict: str
    witness: dict[str, float] | None
    witness_abscissa: float | None
    leaves_lo: NDArray[np.float64]
    leaves_hi: NDArray[np.float64]
    leaves_status: tuple[str, ...]
    boxes: int
    wall_s: float
    margin_lower: float | None = None
    margin_upper: float | None = None
    worst_point: dict[str, float] | None = None
    tol: float | None = None

    def _unit_volumes(self, status: str) -> NDArray:
        mask = np.array([s == status for s in self.leaves_status], dtype=bool)
        if not mask.any():
            return np.zeros(0)
        lo, hi = self.box.to_unit(self.leaves_lo[mask]), self.box.to_unit(self.leaves_hi[mask])
        return np.prod(hi - lo, axis=-1)

    @property
    def undecided_fraction(self) -> float:
        """Volume fraction of the box (in its scan coordinates, logarithmic on log axes) left open."""
        return float(self._unit_volumes("undecided").sum())

    def undecided_boxes(self) -> list[dict[str, tuple[float, float]]]:
        """The open leaf boxes, ``{name: (lo, hi)}`` each (SI units)."""
        return [{n: (float(a), float(b)) for n, a, b in zip(self.box.names, lo, hi, strict=True)}
                for lo, hi, s in zip(self.leaves_lo, self.leaves_hi, self.leaves_status, strict=True)
                if s == "undecided"]

    def summary(self) -> dict[str, Any]:
        """Plain-data summary (the JSON of ``leadscrew certify``).

        Returns
        -------
        dict
            ``verdict``, ``alpha_per_s``, ``witness`` (or None),
            ``witness_spectral_abscissa_per_s``, ``undecided_fraction``, ``boxes``,
            ``wall_s``, the ``box``, the count of leaves by outcome and the open boxes
            (at most 20, ``undecided_boxes``, with their hull ``undecided_hull``); for a
            margin also ``margin_lower_per_s``, ``margin_upper_per_s``, ``worst_point``
            and ``tol_per_s``.
        """
        open_boxes = self.undecided_boxes()
        hull = None
        if open_boxes:
            hull = {n: (min(b[n][0] for b in open_boxes), max(b[n][1] for b in open_boxes))
                    for n in self.box.names}
        out: dict[str, Any] = {
            "model": self.model,
            "verdict": self.verdict,
            "alpha_per_s": self.alpha,
            "witness": self.witness,
            "witness_spectral_abscissa_per_s": _finite(self.witness_abscissa),
            "undecided_fraction": self.undecided_fraction,
            "boxes": self.boxes,
            "wall_s": self.wall_s,
            "box": self.box.as_dict(),
            "leaves": {s: int(sum(x == s for x in self.leaves_status)) for s in LEAF_STATUSES},
            "undecided_boxes": open_boxes[:20],
            "undecided_hull": hull,
        }
        if self.margin_lower is not None or self.margin_upper is not None:
            out.update(margin_lower_per_s=self.margin_lower, margin_upper_per_s=self.margin_upper,
                       worst_point=self.worst_point, tol_per_s=self.tol)
        return out

    def save(self, path: str | Path) -> Path:
        """Write the certificate as JSON (every number exactly); :func:`check_certificate` reads it.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        Path
        """
        data = {
            "format": FORMAT,
            "model": self.model,
            "drive": {n: float(v) for n, v in self.drive.given().items()},
            "box": {n: list(v) for n, v in self.box.as_dict().items()},
            "alpha_per_s": self.alpha,
            "verdict": self.verdict,
            "witness": self.witness,
            "witness_spectral_abscissa_per_s": self.witness_abscissa,
            "leaves": [{"lo": lo.tolist(), "hi": hi.tolist(), "status": s}
                       for lo, hi, s in zip(self.leaves_lo, self.leaves_hi, self.leaves_status, strict=True)],
            "boxes": self.boxes,
            "wall_s": self.wall_s,
            "margin_lower_per_s": self.margin_lower,
            "margin_upper_per_s": self.margin_upper,
            "worst_point": self.worst_point,
            "tol_per_s": self.tol,
        }
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=1) + "\n")
        return path

    def decay_map(self, n: int = 101, n_other: int = 9) -> tuple[str, list[NDArray], NDArray]:
        """The decay rate minus ``alpha`` over the box (NumPy eigenvalues), the plot's background.

        Parameters
        ----------
        n : int, optional
            Grid points per axis of the first two parameters.
        n_other : int, optional
            Points of a third parameter, over which the worst is taken.

        Returns
        -------
        title : str
            The model's title.
        axes : list of ndarray
            The grid values of the first (up to) two parameters [their units].
        rate : ndarray, shape (n,) or (n, n), [1/s]
            ``-max Re(lambda) - alpha``: negative where the requirement fails.
        """
        model = get_model(self.model, self.drive)
        box = self.box
        counts = [n] * min(box.ndim, 2) + [n_other] * (box.ndim - 2)
        axes = [np.asarray(box.axes(k)[i]) for i, k in enumerate(counts)]
        grid = np.meshgrid(*axes, indexing="ij")
        rate = margins(model, dict(zip(box.names, grid, strict=True)))[0] - self.alpha
        if rate.ndim > 2:
            rate = rate.min(axis=2)
        return model.title, axes[:2], rate

    def plot(self, ax: Any = None, **kwargs: Any):
        """The subdivision coloured by outcome over the stability map.

        Parameters
        ----------
        ax : matplotlib.axes.Axes, optional
        **kwargs
            Passed to :func:`~leadscrew.plotting.certify.plot_certificate`.

        Returns
        -------
        PlotHandle
        """
        from ..plotting.certify import plot_certificate

        return plot_certificate(self, ax=ax, **kwargs)
