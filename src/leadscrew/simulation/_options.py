"""The rules of the simulation options: the one validator of :func:`~leadscrew.simulation.simulate`
and of the simulation sweeps (which call it before their store is created).

Tolerances have an upper bound as well as a lower one: with ``rtol`` of 0.5 the
integrator's error control lets a 0.1 rad limit cycle decay to nothing and the run
reports success, so a loose tolerance is refused rather than trusted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ..errors import ParameterError
from ..models import LeadScrewModel
from ..params import unknown_name_error
from ._dae import FRICTION_LAWS

__all__: list[str] = []

#: Loosest relative tolerance accepted: looser ones change the answer (issue 12, item 2).
RTOL_MAX = 1e-2
#: Tightest relative tolerance accepted: below it the integrator works at rounding level.
RTOL_MIN = 1e-14
#: Loosest absolute tolerance accepted, on the deviation states [rad, rad/s; m, m/s]:
#: far below the amplitudes the chapter studies (1e-3 rad and up).
ATOL_MAX = 1e-4

#: Names of the backends of :func:`~leadscrew.simulation.simulate` ("hybrid", the 0.1 name of
#: "idas", is still accepted with a warning).
BACKENDS = ("auto", "exact", "idas", "regularized")


def nonlinear_parameter(model: LeadScrewModel) -> str | None:
    """The friction parameter that makes the slip modes non-affine, or None when every mode is affine.

    The slip friction mu(v) depends on the state when the drive is
    ``velocity_dependent`` (the physics page, :ref:`physics-friction`): through the
    Stribeck term (``v_s > 0`` with ``mu_s > mu``) or the viscous slope ``mu_v > 0``.

    Parameters
    ----------
    model : LeadScrewModel
        The model with a single drive.

    Returns
    -------
    str or None
        "v_s" when the Stribeck term acts, else "mu_v" when that is nonzero, else None.
    """
    d = model.drive
    if not d.velocity_dependent:
        return None
    return "v_s" if d.v_s > 0 and d.mu_s > d.mu else "mu_v"


def check_backend(model: LeadScrewModel, backend: str) -> None:
    """Refuse an unknown backend, and "exact" on a drive whose slip modes are not affine.

    Parameters
    ----------
    model : LeadScrewModel
        The model with a single drive.
    backend : str
        One of :data:`BACKENDS` or "hybrid" (the deprecated name of "idas").

    Raises
    ------
    ParameterError
        Naming the backend (the valid ones listed), or the parameter that makes the
        modes nonlinear (:func:`nonlinear_parameter`).
    """
    if backend not in (*BACKENDS, "hybrid"):
        raise ParameterError("backend", f"must be one of {', '.join(BACKENDS)}, got {backend!r}")
    name = nonlinear_parameter(model) if backend == "exact" else None
    if name is not None:
        raise ParameterError(name, f"{name} = {getattr(model.drive, name):g} makes the slip friction mu(v) "
                             "depend on the state, so the friction modes are not affine: the exact backend "
                             "needs affine modes (use --backend idas or auto)")


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ParameterError(name, f"must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(name, f"must be a number, got {value!r:.60}") from None


def _whole(name: str, value: Any) -> int:
    x = _number(name, value)
    if not (math.isfinite(x) and x == int(x) and x >= 1):
        raise ParameterError(name, f"must be a whole number of at least 1, got {value!r}")
    return int(x)


def check_options(model: LeadScrewModel, *, t_end: float, discard: float | None = None,
                             ic: Mapping[str, float] | None = None, friction: str = "book",
                             rtol: float = 1e-8, atol: float = 1e-10, **options: Any) -> dict:
    """Validated simulation options, or :class:`ParameterError` naming the option and its rule.

    Parameters
    ----------
    model : LeadScrewModel
        The model (a single drive with T0 = F0 = 0).
    t_end : float, [s]
        Simulated time: finite and positive (checked before ``discard``).
    discard : float, optional, [s]
        Transient left out of the analysis: ``0 <= discard < t_end``.
    ic : mapping of str to float, optional
        Initial deviations by state name: known names, finite values.
    friction : {"book", "exact"}
    rtol : float
        Relative tolerance in ``[RTOL_MIN, RTOL_MAX]``.
    atol : float
        Absolute tolerance in ``(0, ATOL_MAX]``.
    **options
        Further options of :func:`~leadscrew.simulation.simulate` (``mu_s``,
        ``backend``, ``regularization``, ``max_events``, ``max_steps``,
        ``max_wall_s``), each checked by its rule; unknown names are refused.

    Returns
    -------
    dict
        ``t_end``, ``discard``, ``ic``, ``friction``, ``rtol``, ``atol`` and
        ``options`` as plain floats, strings and dicts.
    """
    d = model.drive
    if d.shape != ():
        raise ParameterError("drive", "a simulation needs a single drive, not a batch")
    for name in ("T0", "F0"):
        if getattr(d, name) != 0:
            raise ParameterError(name, f"must be 0 to simulate, got {getattr(d, name):g}: the stick law "
                                 "(docs/physics.rst, Sect. 7.4 of the chapter) is stated for T0 = F0 = 0")
    t_end = _number("t_end", t_end)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ParameterError("t_end", f"must be a positive, finite time in s, got {t_end!r}")
    if discard is not None:
        discard = _number("discard", discard)
        if not (0 <= discard < t_end):
            raise ParameterError("discard", f"must satisfy 0 <= discard < t_end = {t_end:g} s, "
                                 f"got {discard!r}")
    if friction not in FRICTION_LAWS:
        raise ParameterError("friction", f"must be one of {', '.join(FRICTION_LAWS)}, got {friction!r}")
    rtol = _number("rtol", rtol)
    if not (math.isfinite(rtol) and RTOL_MIN <= rtol <= RTOL_MAX):
        why = (": a looser tolerance lets the integrator damp out the stick-slip cycle"
               if rtol > RTOL_MAX else "")
        raise ParameterError("rtol", f"must lie in [{RTOL_MIN:g}, {RTOL_MAX:g}], got {rtol!r}{why}")
    atol = _number("atol", atol)
    if not (math.isfinite(atol) and 0 < atol <= ATOL_MAX):
        raise ParameterError("atol", f"must lie in (0, {ATOL_MAX:g}] (absolute error of the deviation "
                             f"states, far below the amplitudes studied), got {atol!r}")
    if ic is not None:
        if not isinstance(ic, Mapping):
            raise ParameterError("ic", f"must map state names to numbers, got {type(ic).__name__}")
        clean = {}
        for name, value in ic.items():
            if name not in model.state_names:
                hint = unknown_name_error(str(name), model.state_names).rule.partition(";")[2].strip()
                raise ParameterError("ic", f"unknown state {name!r} of the {model.name!r} model; {hint}")
            v = _number(f"ic {name}", value)
            if not math.isfinite(v):
                raise ParameterError(f"ic {name}", f"must be finite, got {v!r}")
            clean[str(name)] = v
        ic = clean
    opts = dict(options)
    known = {"mu_s", "backend", "regularization", "max_events", "max_steps", "max_wall_s"}
    unknown = sorted(set(opts) - known)
    if unknown:
        raise ParameterError(unknown[0], "is not an option of simulate()")
    if opts.get("mu_s") is not None:
        mu_s = _number("mu_s", opts["mu_s"])
        if not (math.isfinite(mu_s) and mu_s >= d.mu):
            raise ParameterError("mu_s", f"must be finite and >= mu = {d.mu:g}, got {mu_s!r}")
        opts["mu_s"] = mu_s
    if "backend" in opts:
        check_backend(model, opts["backend"])
    if "regularization" in opts:
        eps = _number("regularization", opts["regularization"])
        if not (math.isfinite(eps) and eps > 0):
            raise ParameterError("regularization", f"must be positive and finite, got {eps!r}")
        opts["regularization"] = eps
    for name in ("max_events", "max_steps"):
        if name in opts:
            opts[name] = _whole(name, opts[name])
    if opts.get("max_wall_s") is not None:
        w = _number("max_wall_s", opts["max_wall_s"])
        if math.isnan(w) or w <= 0:
            raise ParameterError("max_wall_s", f"must be a positive time in s or None, got {w!r}")
        opts["max_wall_s"] = w
    return {"t_end": t_end, "discard": discard, "ic": ic, "friction": friction, "rtol": rtol, "atol": atol,
            "options": opts}
