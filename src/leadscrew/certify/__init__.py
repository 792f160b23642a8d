"""Certified robust stability over a box of uncertain parameters, and certified margins.

:func:`certify` decides whether every drive in a box of 1 to 3 uncertain parameters
has all its eigenvalues with real part below ``-alpha``, with one of three outcomes,
never a guess:

``certified``
    proved for the whole box;
``violated``
    a witness point whose eigenvalues, computed independently (NumPy, from the
    state matrix), have real part ``>= -alpha``;
``undecided``
    the boxes left at the subdivision limit, their volume fraction and where they lie.

The proof is a zero-exclusion argument on the characteristic polynomial shifted by
the decay rate, ``q(s) = p(s - alpha) = det(s^2 M + s (C - 2 alpha M) + K - alpha C +
alpha^2 M)`` (the closed-form matrices of Sects. 7.1 and 7.5). Its roots can leave the
open left half plane only through ``s = 0`` (``q(0) = a_n = 0``), a pair of imaginary
roots (the Hurwitz determinant ``Delta_{n-1} = 0``, Orlando's formula) or infinity
(``a_0 = det M = 0``). So on a box where ``a_0``, ``a_n`` and ``Delta_{n-1}`` are all
proved positive, stability is the same at every point, and one point proved stable by
the Lienard-Chipart conditions proves the whole box; a box where a necessary
condition is proved violated is unstable throughout. Boxes that are not decided are
bisected (branch and bound), up to a limit.

Range bounds are rigorous: every matrix entry is evaluated from the drive's
closed-form expressions in ball arithmetic (python-flint's ``arb``: midpoint-radius
intervals with outward-rounded radii and rigorous elementary functions, so the lead
angle's sines and tangents are enclosed too), together with enclosures of the
gradient over the box; a quantity's range is the intersection of its natural interval
extension and its mean-value (centred) form ``f(c) + grad f(X) . (X - c)``, whose
overestimation shrinks quadratically with the box.

:func:`certified_margin` brackets the worst-case decay rate ``min over the box of
-max Re(lambda)``: ``margin_lower`` is proved by a certificate at ``alpha =
margin_lower``, ``margin_upper`` is attained at a witness point. A certificate is
written with :meth:`Certificate.save` and re-checked by :func:`check_certificate`,
which trusts nothing but the file and the model.
"""

import heapq
import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.box import UncertaintyBox, worst_case
from ..errors import ParameterError
from ..models import LeadScrewModel, get_model
from ..params import Drive
from ._result import (
    CERTIFIED,
    FORMAT,
    LEAF_STATUSES,
    UNDECIDED,
    VIOLATED,
    Certificate,
    CertificateError,
    _decay_rates,
)
from ._taylor import Evaluator

__all__ = [
    "CERTIFIED",
    "VIOLATED",
    "UNDECIDED",
    "LEAF_STATUSES",
    "MAX_BOXES",
    "MAX_PARAMETERS",
    "Certificate",
    "CertificateError",
    "certify",
    "certified_margin",
    "check_certificate",
]

#: Most uncertain parameters of a certificate.
MAX_PARAMETERS = 3
#: Default limit on the boxes examined by the branch and bound.
MAX_BOXES = 20_000
#: Smallest width of a box in scan coordinates (a fraction of the range) that is still halved.
MIN_WIDTH = 1e-12


# ------------------------------------------------------------------ the search
def _check_box(model: LeadScrewModel, box: UncertaintyBox | Mapping[str, Any]) -> UncertaintyBox:
    box = UncertaintyBox.from_mapping(box.as_dict() if isinstance(box, UncertaintyBox) else box, model)
    law = [n for n in ("v_s", "mu_v") if n in box.names or np.any(np.asarray(getattr(model.drive, n)) > 0)]
    if law:
        raise ParameterError(law[0], "a certificate needs a constant friction coefficient (v_s = mu_v = 0): "
                                     "the enclosures of the velocity-dependent law are not implemented")
    if box.ndim > MAX_PARAMETERS:
        raise ParameterError("uncertain", f"a certificate takes 1 to {MAX_PARAMETERS} uncertain "
                                          f"parameters, got {box.ndim}: {', '.join(box.names)}")
    return box


def _split(box: UncertaintyBox, lo: NDArray, hi: NDArray) -> list[tuple[NDArray, NDArray]]:
    """Halves of a box along its widest axis in scan coordinates (none below :data:`MIN_WIDTH`)."""
    ulo, uhi = box.to_unit(lo), box.to_unit(hi)
    axis = int(np.argmax(uhi - ulo))
    mid = float(box.to_physical(0.5 * (ulo + uhi))[axis])
    if uhi[axis] - ulo[axis] < MIN_WIDTH or not lo[axis] < mid < hi[axis]:
        return []
    h1, l2 = hi.copy(), lo.copy()
    h1[axis] = l2[axis] = mid
    return [(lo, h1), (l2, hi)]


def _search(model: LeadScrewModel, box: UncertaintyBox, alpha: float, max_boxes: int,
            exhaustive: bool) -> Certificate:
    """Branch and bound: best first (the box whose centre decays slowest) until a witness is
    found, then (exhaustive) largest first, so that the rest of the box is classified evenly."""
    start = time.perf_counter()
    if not isinstance(max_boxes, (int, np.integer)) or max_boxes < 1:
        raise ParameterError("max_boxes", f"must be a positive integer, got {max_boxes!r}")
    ev = Evaluator(model, box, alpha)
    lo, hi = box.lo.astype(float).copy(), box.hi.astype(float).copy()
    rate = float(_decay_rates(model, box, 0.5 * (lo + hi))[0])
    heap = [(rate, 0, lo, hi, rate)]
    pushed = 1
    leaves: list[tuple[NDArray, NDArray, str]] = []
    witness, witness_rate = None, None

    def key(a, b, r):
        return r if witness is None else -float(np.prod(box.to_unit(b) - box.to_unit(a)))

    while heap:
        if ev.count >= max_boxes:
            break
        _, _, lo, hi, rate = heapq.heappop(heap)
        status, c = ev.classify(lo, hi)
        if witness is None and status != "stable" and rate <= alpha and not ev.proved_stable(c):
            witness, witness_rate = c, rate
            if not exhaustive:
                leaves.append((lo, hi, "unstable" if status == "unstable" else "undecided"))
                break
            heap = [(key(a, b, r), i, a, b, r) for _, i, a, b, r in heap]
            heapq.heapify(heap)
        if status == "stable" or (status == "unstable" and witness is not None):
            leaves.append((lo, hi, status))
            continue
        halves = _split(box, lo, hi)
        if not halves:
            leaves.append((lo, hi, "undecided"))
            continue
        rates = _decay_rates(model, box, np.array([0.5 * (a + b) for a, b in halves]))
        for r, (a, b) in zip(rates, halves, strict=True):
            heapq.heappush(heap, (key(a, b, float(r)), pushed, a, b, float(r)))
            pushed += 1
    leaves.extend((a, b, "undecided") for _, _, a, b, _ in heap)
    statuses = tuple(s for _, _, s in leaves)
    if witness is not None:
        verdict = VIOLATED
    else:
        verdict = CERTIFIED if all(s == "stable" for s in statuses) else UNDECIDED
    d = box.ndim
    return Certificate(
        model=model.name, drive=model.drive, box=box, alpha=float(alpha), verdict=verdict,
        witness=None if witness is None else {n: float(v) for n, v in zip(box.names, witness, strict=True)},
        witness_abscissa=None if witness_rate is None else -witness_rate,
        leaves_lo=np.array([lo for lo, _, _ in leaves]).reshape(-1, d),
        leaves_hi=np.array([hi for _, hi, _ in leaves]).reshape(-1, d),
        leaves_status=statuses, boxes=ev.count, wall_s=time.perf_counter() - start)


def certify(model: LeadScrewModel, box: UncertaintyBox | Mapping[str, Any], *, alpha: float = 0.0,
            max_boxes: int = MAX_BOXES, exhaustive: bool = False) -> Certificate:
    """Decide whether every drive in a box has all eigenvalues with real part below ``-alpha``.

    Parameters
    ----------
    model : LeadScrewModel
        The model; its (single) drive supplies the parameters that are not uncertain.
    box : UncertaintyBox or mapping of str to (float, float[, bool])
        1 to 3 uncertain parameters the model has, ``{name: (lo, hi[, log])}`` in SI
        units (``lam_deg`` in degrees), checked by :meth:`UncertaintyBox.from_mapping`;
        the flag bisects an axis geometrically.
    alpha : float, [1/s], optional
        Required decay rate, ``alpha >= 0`` (0: plain asymptotic stability).
    max_boxes : int, optional
        Most boxes the branch and bound examines; what is open then is "undecided".
    exhaustive : bool, optional
        Keep subdividing after a witness is found, to classify the whole box (for a
        figure); by default the search stops at the first witness.

    Returns
    -------
    Certificate
        Verdict "certified", "violated" (with a witness) or "undecided" (with the open
        boxes).

    Raises
    ------
    ParameterError
        For an empty or inverted range, a log axis through zero, a parameter the
        model does not have, more than 3 parameters, a box over which the sliding
        direction changes, a batched drive, or ``alpha < 0``.

    Examples
    --------
    >>> from leadscrew import Drive, get_model
    >>> from leadscrew.certify import certify
    >>> model = get_model("threads", Drive(c=0.05, cc=5000.0))
    >>> certify(model, {"mu": (0.15, 0.28), "kc": (7e6, 6e7, True)}).verdict
    'certified'
    """
    if not np.isfinite(alpha) or alpha < 0:
        raise ParameterError("alpha", f"the required decay rate must be >= 0 1/s, got {alpha!r}")
    if model.drive.shape != ():
        raise ParameterError("drive", "a certificate needs a single drive, not a batch")
    return _search(model, _check_box(model, box), float(alpha), max_boxes, exhaustive)


def certified_margin(model: LeadScrewModel, box: UncertaintyBox | Mapping[str, Any], *,
                     tol: float | None = None, max_boxes: int = MAX_BOXES,
                     max_rounds: int = 8) -> Certificate:
    """Bracket the worst-case decay rate over a box: a proved lower and an attained upper bound.

    Parameters
    ----------
    model : LeadScrewModel
        The model and its (single) drive.
    box : UncertaintyBox or mapping of str to (float, float[, bool])
        As for :func:`certify`.
    tol : float, [1/s], optional
        Width of the bracket ``margin_upper - margin_lower``; default the larger of 1 %
        of ``|margin_upper|`` and 0.1 1/s.
    max_boxes : int, optional
        Limit of each certificate's branch and bound.
    max_rounds : int, optional
        Most certificates tried.

    Returns
    -------
    Certificate
        With ``margin_lower`` (proved: the certificate at ``alpha = margin_lower``;
        None if no round certified), ``margin_upper`` (the decay rate at
        ``worst_point``, NumPy eigenvalues) and ``tol``. The bracket is within ``tol``
        unless the subdivision limit left a certificate undecided; the gap is then
        widened, doubling, until one certifies.

    Raises
    ------
    ParameterError
        As :func:`certify` (``alpha`` aside), a ``tol`` that is not positive, or a box
        that reaches a singular mass matrix (the kinematic constraint (7.48): the
        margin is unbounded).

    Notes
    -----
    The upper bound starts at the dense scan plus local search of
    :func:`leadscrew.design.box.worst_case`; the lower bound is tried at ``margin_upper
    - tol``. A certificate that is violated there yields a worse point, which becomes
    the new upper bound (each round lowers it by at least ``tol``).
    """
    start = time.perf_counter()
    if model.drive.shape != ():
        raise ParameterError("drive", "a certificate needs a single drive, not a batch")
    box = _check_box(model, box)
    if tol is not None and not (np.isfinite(tol) and tol > 0):
        raise ParameterError("tol", f"must be a positive number [1/s], got {tol!r}")
    wc = worst_case(model, box, {})
    upper, point = float(wc.margin), np.asarray(wc.point, dtype=float)
    if not np.isfinite(upper):
        raise ParameterError("uncertain", "the box reaches a singular mass matrix (the kinematic "
                                          "constraint (7.48)): the decay margin is unbounded")
    width = max(0.01 * abs(upper), 0.1) if tol is None else float(tol)
    gap, boxes, cert = width, 0, None
    for _ in range(max_rounds):
        alpha = upper - gap
        while upper - alpha > gap:  # the rounding of the difference
            alpha = float(np.nextafter(alpha, np.inf))
        cert = _search(model, box, alpha, max_boxes, False)
        boxes += cert.boxes
        if cert.verdict == VIOLATED:
            point = np.array([cert.witness[n] for n in box.names])
            upper = -cert.witness_abscissa
            gap = width
        elif cert.verdict == CERTIFIED:
            break
        else:
            gap *= 2.0
    lower = cert.alpha if cert.verdict == CERTIFIED else None
    return Certificate(
        model=cert.model, drive=cert.drive, box=box, alpha=cert.alpha, verdict=cert.verdict,
        witness=cert.witness, witness_abscissa=cert.witness_abscissa, leaves_lo=cert.leaves_lo,
        leaves_hi=cert.leaves_hi, leaves_status=cert.leaves_status, boxes=boxes,
        wall_s=time.perf_counter() - start, margin_lower=lower, margin_upper=upper,
        worst_point={n: float(v) for n, v in zip(box.names, point, strict=True)}, tol=width)


# ---------------------------------------------------------------- the re-check
def _tiles(lo: NDArray, hi: NDArray, leaves_lo: NDArray, leaves_hi: NDArray) -> bool:
    """Whether the leaves tile the box [lo, hi] exactly (a guillotine partition, as bisection makes).

    Exact in floating point: the box is cut recursively at a leaf face that no leaf
    straddles, and every final piece must be exactly one leaf.
    """
    stack = [(lo, hi, np.arange(len(leaves_lo)))]
    while stack:
        a, b, idx = stack.pop()
        L, H = leaves_lo[idx], leaves_hi[idx]
        if len(idx) == 0:
            return False
        if len(idx) == 1:
            if not (np.array_equal(L[0], a) and np.array_equal(H[0], b)):
                return False
            continue
        for axis in range(len(a)):
            cuts = np.unique(L[:, axis])
            cuts = cuts[(cuts > a[axis]) & (cuts < b[axis])]
            ok = [x for x in cuts if not np.any((L[:, axis] < x) & (H[:, axis] > x))]
            if ok:
                x = ok[0]
                b1, a2 = b.copy(), a.copy()
                b1[axis] = a2[axis] = x
                stack += [(a, b1, idx[H[:, axis] <= x]), (a2, b, idx[L[:, axis] >= x])]
                break
        else:
            return False
    return True


def check_certificate(path: str | Path) -> Certificate:
    """Re-check a saved certificate, trusting nothing but the file and the model.

    The model and drive are rebuilt from the file and the box checked again; for
    "certified" the leaves must tile the box and every leaf is proved stable anew;
    for "violated" the witness must lie in the box and its eigenvalues (NumPy) have
    real part ``>= -alpha``; for a margin, ``margin_lower`` must be the certified
    ``alpha`` and the decay rate at ``worst_point`` must be ``margin_upper``.

    Parameters
    ----------
    path : str or Path
        A file written by :meth:`Certificate.save`.

    Returns
    -------
    Certificate
        The certificate as re-checked (leaves with their re-proved status).

    Raises
    ------
    CertificateError
        If the file is not a certificate or any claim fails to check.
    """
    start = time.perf_counter()
    try:
        data = json.loads(Path(path).read_text())
        if data.get("format") != FORMAT:
            raise CertificateError(f"{path}: not a leadscrew certificate")
        model = get_model(data["model"], Drive(**data["drive"]))
        box = _check_box(model, {n: tuple(v) for n, v in data["box"].items()})
        alpha = float(data["alpha_per_s"])
        verdict = data["verdict"]
        leaves = data["leaves"]
        lo = np.array([leaf["lo"] for leaf in leaves], dtype=float).reshape(-1, box.ndim)
        hi = np.array([leaf["hi"] for leaf in leaves], dtype=float).reshape(-1, box.ndim)
        claimed = [leaf["status"] for leaf in leaves]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CertificateError(f"{path}: unreadable certificate ({exc})") from None
    ev = Evaluator(model, box, alpha)
    statuses = tuple(ev.classify(a, b)[0] for a, b in zip(lo, hi, strict=True))
    for i, (was, now) in enumerate(zip(claimed, statuses, strict=True)):
        if was != "undecided" and was != now:  # every proved leaf must prove again
            raise CertificateError(f"{path}: leaf {i} ({lo[i]} .. {hi[i]}) is claimed {was} but is "
                                   f"not proved {was} at alpha = {alpha:g} 1/s")
    witness, rate = data.get("witness"), None
    if verdict == CERTIFIED:
        if not _tiles(box.lo, box.hi, lo, hi):
            raise CertificateError(f"{path}: the leaf boxes do not tile the uncertainty box")
        bad = [i for i, s in enumerate(statuses) if s != "stable"]
        if bad:
            raise CertificateError(f"{path}: leaf {bad[0]} ({lo[bad[0]]} .. {hi[bad[0]]}) is not proved "
                                   f"stable at alpha = {alpha:g} 1/s")
    elif verdict == VIOLATED:
        try:
            x = np.array([float(witness[n]) for n in box.names])
        except (TypeError, KeyError, ValueError):
            raise CertificateError(f"{path}: a violated certificate needs a witness point") from None
        if np.any(x < box.lo) or np.any(x > box.hi):
            raise CertificateError(f"{path}: the witness lies outside the box")
        rate = float(_decay_rates(model, box, x)[0])
        if rate > alpha:
            raise CertificateError(f"{path}: the witness decays at {rate:.6g} 1/s, faster than "
                                   f"alpha = {alpha:g} 1/s: it violates nothing")
    elif verdict != UNDECIDED:
        raise CertificateError(f"{path}: unknown verdict {verdict!r}")
    lower, upper = data.get("margin_lower_per_s"), data.get("margin_upper_per_s")
    worst = data.get("worst_point")
    if lower is not None and (verdict != CERTIFIED or lower != alpha):
        raise CertificateError(f"{path}: margin_lower = {lower!r} is not the certified alpha")
    if upper is not None:
        x = np.array([float(worst[n]) for n in box.names])
        found = float(_decay_rates(model, box, x)[0]) if np.all((x >= box.lo) & (x <= box.hi)) else np.inf
        if not abs(found - upper) <= 1e-9 * max(1.0, abs(upper)):
            raise CertificateError(f"{path}: the decay rate at the worst point is {found:.9g} 1/s, "
                                   f"not margin_upper = {upper!r}")
    return Certificate(
        model=model.name, drive=model.drive, box=box, alpha=alpha, verdict=verdict,
        witness=witness, witness_abscissa=None if rate is None else -rate, leaves_lo=lo, leaves_hi=hi,
        leaves_status=statuses, boxes=ev.count, wall_s=time.perf_counter() - start,
        margin_lower=lower, margin_upper=upper, worst_point=worst, tol=data.get("tol_per_s"))
