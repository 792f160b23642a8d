"""The design report's analysis: :func:`design_report` runs the toolkit on one drive.

:func:`design_report` composes the toolkit's analyses of one drive and one model into a
frozen :class:`~leadscrew.report.results.DesignReport`:

* the linear analysis about steady sliding (:meth:`leadscrew.LinearModel.analyze`) and,
  for comparison, the same model without damping;
* the mechanism at the design point, read from the stability map's classification
  (:mod:`leadscrew.maps`: mode coupling, the (7.21)-type condition or the kinematic
  constraint) together with the model's closed-form criteria
  (:meth:`leadscrew.models.LeadScrewModel.closed_form_criteria`);
* the eigenvalue loci in the stiffness (``kc``; ``k1`` for the support model) and in
  ``mu`` (:func:`leadscrew.loci.eigenvalue_loci`) and a stability map over both around the
  design (:func:`leadscrew.maps.stability_map`);
* the nearest stability boundary in each rank-one parameter
  (:meth:`leadscrew.locus.ParameterLoop.margins`, or
  :func:`leadscrew.loci.unstable_intervals` where the parameter does not enter
  affinely or its nominal value is zero);
* a stick-slip run when steady sliding is unstable
  (:func:`leadscrew.simulation.simulate`);
* the damping with the largest verified worst-case margin over an uncertainty box
  (:func:`leadscrew.design.optimize_damping`, by default over :func:`default_uncertainty`)
  and the least damping that reaches a required margin (its min-damping objective), each
  with its cost in steady sliding (drag, power, coupling wind-up);
* the single changes of the design (each rank-one parameter, the lead angle, the sign
  of the load and of the speed, the speed) that reach the same margin.

The words of the report come from :mod:`._narrative`; the results it returns are in
:mod:`.results`, the page in :mod:`.html`, which this module does not import.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..design import DAMPING_COEFFICIENTS, UncertaintyBox, optimize_damping
from ..design.box import margins
from ..errors import ParameterError
from ..linear import ModalAnalysis
from ..loci import eigenvalue_loci, unstable_intervals
from ..locus import parameter_loop
from ..maps import stability_map
from ..mechanisms import MECHANISMS
from ..models import LeadScrewModel, get_model
from ..params import DEFAULTS, UNITS, Drive
from ..simulation import simulate
from ._format import fmt
from ._narrative import describe_box, explain_mechanism, note_on_damping, short_answer
from .results import BoundaryDistance, DesignReport, Fix, Mechanism, mode_rows

__all__ = [
    "design_report",
    "default_uncertainty",
    "default_tuning",
    "BOUNDARY_PARAMETERS",
    "DEFAULT_TUNE_BOUNDS",
    "DEFAULT_BOX_TEXT",
    "DEFAULT_REQUIRED_MARGIN",
    "FIX_PARAMETERS",
    "least_damping_weights",
]

#: The decay margin [1/s] a fix must reach by default: every mode decays at least this
#: fast (amplitude / e in 0.1 s) everywhere in the uncertainty box (damping), or at the
#: design (single changes). A change quoted at the stability boundary leaves no margin.
DEFAULT_REQUIRED_MARGIN = 10.0

#: Parameters whose single change the report tries, beside :data:`BOUNDARY_PARAMETERS`:
#: the lead angle (a non-self-locking lead, Lemma 7.4), the sign of the load and of the
#: speed (Lemma 7.3) and the speed (which matters with velocity-dependent friction).
FIX_PARAMETERS = ("lam_deg", "R", "Omega")

#: Parameters whose nearest stability boundary the report gives, in this order (those
#: the model has): stiffnesses and dampings of the contact and supports, friction, masses.
BOUNDARY_PARAMETERS = ("kc", "cc", "k1", "c1", "c", "k", "mu", "m", "m1", "I")

#: Default bounds of the tuned damping coefficients, SI units (c [N m s/rad], cc and c1
#: [N s/m]); an upper bound is raised to ten times the nominal value when that is larger.
DEFAULT_TUNE_BOUNDS: dict[str, tuple[float, float]] = {"c": (0.0, 0.05), "cc": (0.0, 5000.0),
                                                       "c1": (0.0, 5000.0)}

#: The default uncertainty box in words (:func:`default_uncertainty`).
DEFAULT_BOX_TEXT = ("the friction coefficient mu within +-30 % of its nominal value and the stiffness "
                    "kc (k1 for the support model) within a factor 3 either way (log-scanned)")

#: Span of the loci and of the map around the design: a factor 100 either way in the stiffness.
_STIFFNESS_SPAN = 100.0
#: Grid of the map (stiffness x mu) and points of the loci.
_MAP_SHAPE = (161, 201)
_LOCUS_POINTS = 400
#: Span searched for a boundary when the loop margins cannot be used.
_BOUNDARY_SPAN = 1e4


def design_report(model: LeadScrewModel | str, *, uncertain: Mapping[str, tuple] | None = None,
                  tune: Mapping[str, tuple[float, float]] | None = None, simulation: bool = True,
                  t_end: float = 4.0, discard: float = 2.0, required_margin: float = DEFAULT_REQUIRED_MARGIN,
                  progress: bool = False, backend: str = "auto") -> DesignReport:
    """Analyse one drive: will it chatter, why, and what damping fixes it.

    Parameters
    ----------
    model : LeadScrewModel or str
        The model with a single drive, or a model name for the default drive (Table 7.1).
    uncertain : mapping of str to (float, float[, bool]), optional
        Uncertainty box of the damper sizing, ``{name: (lo, hi[, log])}`` in SI units;
        default :func:`default_uncertainty` (:data:`DEFAULT_BOX_TEXT`).
    tune : mapping of str to (float, float), optional
        Damping coefficients to choose and their bounds, c [N m s/rad], cc and c1
        [N s/m]; default :func:`default_tuning`.
    simulation : bool, optional
        Run the stick-slip simulation when steady sliding is unstable.
    t_end : float, [s]
        Simulated time.
    discard : float, [s]
        Initial transient left out of the simulation's numbers, ``0 <= discard < t_end``.
    required_margin : float, [1/s]
        Decay margin a fix must reach (:data:`DEFAULT_REQUIRED_MARGIN`): the least
        damping over the box and the single changes at the design.
    progress : bool, optional
        Print one line per stage on stderr.
    backend : str, optional
        Backend of the stick-slip simulation (:func:`leadscrew.simulation.simulate`).

    Returns
    -------
    DesignReport

    Raises
    ------
    ParameterError
        For a batched drive, an invalid box or tuned range, or invalid simulation times.

    Examples
    --------
    >>> from leadscrew.report import design_report
    >>> rep = design_report("threads", simulation=False)
    >>> rep.verdict, rep.mechanism.mode_coupling
    ('unstable', True)
    """
    if isinstance(model, str):
        model = get_model(model)
    d = model.drive
    if d.shape != ():
        raise ParameterError("drive", "a design report needs a single drive, not a batch")
    if not (np.isfinite(t_end) and t_end > 0):
        raise ParameterError("t_end", f"must be a positive number of seconds, got {t_end!r}")
    if not 0 <= discard < t_end:
        raise ParameterError("discard", f"must lie in [0, t_end = {t_end:g}) s, got {discard!r}")
    if not (np.isfinite(required_margin) and required_margin > 0):
        raise ParameterError("required_margin",
                             f"must be a positive decay rate in 1/s, got {required_margin!r}")
    box = UncertaintyBox.from_mapping(default_uncertainty(model) if uncertain is None else uncertain, model)
    box_text = describe_box(model, box, default=uncertain is None)
    timings: dict[str, float] = {}
    clock = [time.perf_counter()]

    def stage(message: str) -> None:
        if progress:
            print(f"leadscrew report: {message}", file=sys.stderr, flush=True)

    def done(name: str) -> None:
        now = time.perf_counter()
        timings[name] = now - clock[0]
        clock[0] = now

    stage(f"linear analysis of steady sliding ({model.title})")
    an = model.linearize().analyze()
    undamped = _undamped(model).linearize().analyze()
    done("linear")

    stiff = _stiffness(model)
    stage(f"eigenvalue loci in {stiff} and mu, stability map {stiff} x mu "
          f"({_MAP_SHAPE[1]} x {_MAP_SHAPE[0]})")
    kv = _stiffness_values(float(getattr(d, stiff)), _LOCUS_POINTS)
    mv = _mu_values(d, 301)
    stiff_sweep = eigenvalue_loci(model, stiff, kv)
    mu_sweep = eigenvalue_loci(model, "mu", mv)
    map_ = stability_map(model, (stiff, _stiffness_values(float(getattr(d, stiff)), _MAP_SHAPE[1])),
                         ("mu", _mu_values(d, _MAP_SHAPE[0])))
    ix = int(np.flatnonzero(map_.x == getattr(d, stiff))[0])
    iy = int(np.flatnonzero(map_.y == d.mu)[0])
    done("loci_and_map")

    stage("mechanism at the design point and the distance to the nearest stability boundary")
    flags = int(map_.mechanism[iy, ix])
    modes, partner = _mode_numbers(an)
    crit = _criteria(model, undamped)
    rows = {r["mode"]: r for r in mode_rows(an)}
    fastest = max(modes, key=lambda j: rows[j]["eigenvalue"][0]) if modes else None
    mech = Mechanism(
        flags=flags, names=tuple(MECHANISMS[f] for f in sorted(MECHANISMS) if flags & f),
        unstable_modes=tuple(modes), partner_mode=partner,
        frequency_hz=rows[fastest]["frequency_hz"] if fastest else float("nan"),
        growth_rate=an.spectral_abscissa, criteria=crit,
        explanation=explain_mechanism(model, an, flags, modes, partner, crit),
    )
    boundaries = tuple(_boundary(model, n) for n in BOUNDARY_PARAMETERS if n in model.parameters)
    fixes = _fixes(model, required_margin)
    done("mechanism_and_boundaries")

    tune = dict(tune) if tune is not None else default_tuning(model)
    stage(f"damper sizing ({', '.join(tune)}) over {box_text}: the largest margin, and the least damping "
          f"for {required_margin:g} 1/s")
    damping = optimize_damping(model, tune, box.as_dict(), objective="max-margin")
    least = None
    if damping.margin >= required_margin:
        least = optimize_damping(model, tune, box.as_dict(), objective="min-damping",
                                 min_margin=required_margin, weights=least_damping_weights(tune))
        if least.margin < required_margin * (1 - 1e-3):  # not verified: no recommendation
            least = None
    damping_note = note_on_damping(damping)
    done("damping")

    sim, sim_note = None, ""
    if an.verdict != "unstable":
        sim_note = "Not simulated: steady sliding is not unstable, so small disturbances do not grow."
    elif not simulation:
        sim_note = "Not simulated (switched off)."
    elif d.T0 != 0 or d.F0 != 0:
        sim_note = "Not simulated: the stick-slip simulator needs T0 = F0 = 0."
    else:
        stage(f"stick-slip simulation, {t_end:g} s (the first {discard:g} s discarded)")
        sim = simulate(model, t_end=t_end, backend=backend)
        sim_note = sim.message if sim.success else f"The simulation stopped early: {sim.message}"
        done("simulation")
    orbit = None
    if sim is not None:  # affine modes: exact derivatives; mu(v): IDAS forward sensitivities
        from ..orbits import periodic_orbit

        stage("periodic orbit of the stick-slip vibration (shooting, Floquet multipliers)")
        orbit = periodic_orbit(model, t_end=1.0)
        done("orbit")

    answer = short_answer(d, an, mech, fixes, sim, sim_note, discard, damping, least, required_margin,
                          box_text)
    return DesignReport(
        model=model.name, title=model.title, drive=d, analysis=an, undamped=undamped, mechanism=mech,
        stiffness=stiff, stiffness_sweep=stiff_sweep, mu_sweep=mu_sweep, stability_map=map_,
        design_index=(iy, ix), boundaries=boundaries, simulation=sim, simulation_note=sim_note,
        discard=float(discard), damping=damping, least_damping=least, required_margin=float(required_margin),
        fixes=fixes, damping_note=damping_note, uncertain=box.as_dict(),
        box_text=box_text, orbit=orbit, friction=model.friction,
        answer=answer, timings=timings,
    )


# ---------------------------------------------------------------------------------------- helpers
def default_uncertainty(model: LeadScrewModel) -> dict[str, tuple[float, float, bool]]:
    """The documented default uncertainty box around a design (:data:`DEFAULT_BOX_TEXT`).

    mu within +-30 % of its nominal value (kept below cot(lam) and at most a given mu_s; left out
    when mu is 0)
    and the stiffness kc (k1 for the support model) within a factor 3 either way, on a
    log scale.

    Parameters
    ----------
    model : LeadScrewModel
        The model and its (single) drive.

    Returns
    -------
    dict of str to (float, float, bool)
        ``{name: (lo, hi, log)}``, SI units, as :func:`leadscrew.design.optimize_damping` takes it.
    """
    d = model.drive
    box: dict[str, tuple[float, float, bool]] = {}
    if d.mu > 0:
        box["mu"] = (0.7 * d.mu, min(1.3 * d.mu, 0.99 / d.tan_lam, _upper_limit(d, "mu")), False)
    stiff = _stiffness(model)
    p = float(getattr(d, stiff))
    box[stiff] = (p / 3.0, 3.0 * p, True)
    return box


def default_tuning(model: LeadScrewModel) -> dict[str, tuple[float, float]]:
    """Default bounds of the damping coefficients the report tunes (:data:`DEFAULT_TUNE_BOUNDS`).

    Parameters
    ----------
    model : LeadScrewModel
        The model; its damping coefficients among c, cc, c1 are tuned, each upper
        bound raised to ten times the nominal value when that is larger.

    Returns
    -------
    dict of str to (float, float)
        ``{name: (lo, hi)}``, SI units.
    """
    out = {}
    for name in DAMPING_COEFFICIENTS:
        if name in model.parameters:
            lo, hi = DEFAULT_TUNE_BOUNDS[name]
            out[name] = (lo, max(hi, 10.0 * float(getattr(model.drive, name))))
    return out


def least_damping_weights(tune: Mapping[str, tuple[float, float]]) -> dict[str, float]:
    """Cost weights of the least-damping design: what a damper costs in steady sliding.

    ``c`` (the screw's rotational damping) drags in steady sliding, ``c Omega`` [N m];
    ``cc`` and ``c1`` act on rates that are zero there and dissipate only while the drive
    vibrates. The min-damping objective (cost ``sum(w_i value_i / hi_i)``) therefore
    weighs c with 1 and cc, c1 with 0.1, so that the least damping is the least drag.

    Parameters
    ----------
    tune : mapping of str to (float, float)
        The tuned coefficients and their bounds.

    Returns
    -------
    dict of str to float
        ``{name: weight}`` [-].
    """
    return {k: (1.0 if k == "c" else 0.1) for k in tune}


def _stiffness(model: LeadScrewModel) -> str:
    return "kc" if "kc" in model.parameters else "k1"


def _undamped(model: LeadScrewModel) -> LeadScrewModel:
    zero = {n: 0.0 for n in DAMPING_COEFFICIENTS if n in model.parameters}
    return type(model)(model.drive.replace(**zero))


def _upper_limit(d: Drive, name: str) -> float:
    """Where a parameter's range ends by the drive's rules: mu < cot(lam), and mu <= mu_s when given."""
    if name != "mu":
        return np.inf
    return min(1.0 / float(d.tan_lam), float(d.mu_s) if "mu_s" in d.given() else np.inf)


def _mu_values(d: Drive, n: int) -> np.ndarray:
    """mu from 0 to twice the design value (0.4 for mu = 0), below cot(lam), through the design.

    A breakaway coefficient given apart from mu (``mu_s`` in :meth:`Drive.given`) caps the
    range: the law needs ``mu <= mu_s``.
    """
    hi = min(2.0 * d.mu if d.mu > 0 else 0.4, 0.95 / d.tan_lam, _upper_limit(d, "mu"))
    values = np.linspace(0.0, hi, n)
    values[int(np.argmin(np.abs(values - d.mu)))] = d.mu
    return values


def _stiffness_values(p: float, n: int) -> np.ndarray:
    """A factor 100 either way, log-spaced, with the design value exactly at the centre."""
    values = p * np.geomspace(1.0 / _STIFFNESS_SPAN, _STIFFNESS_SPAN, n | 1)
    values[values.size // 2] = p
    return values


def _boundary(model: LeadScrewModel, name: str) -> BoundaryDistance:
    """Nearest boundaries of one parameter: loop margins, else the exact unstable intervals."""
    d = model.drive
    p0 = float(getattr(d, name))
    limit = _upper_limit(d, name)
    try:
        mg = parameter_loop(model, name).margins()
        lower, upper, method = mg.lower, mg.upper, "loop margins"
    except ParameterError:  # not rank-one affine (mu in the support model) or a zero nominal value
        ref = p0 if p0 > 0 else abs(DEFAULTS[name])
        lo, hi = ref / _BOUNDARY_SPAN, min(ref * _BOUNDARY_SPAN, 0.999 * limit)
        intervals = unstable_intervals(model, name, lo, hi, log=True, n=801)
        edges = np.array([e for iv in intervals for e in iv if e not in (lo, hi)])
        below, above = edges[edges < p0], edges[edges > p0]
        lower = float(below.max()) if below.size else float("nan")
        upper = float(above.min()) if above.size else float("nan")
        method = "unstable intervals"
    if upper >= limit * (1 - 1e-6):  # mu -> cot(lam): where the models stop being valid, not a boundary
        upper = float("nan")
    factor = (lambda v: v / p0) if p0 > 0 else (lambda v: float("nan"))
    return BoundaryDistance(name, UNITS[name], p0, lower, upper, factor(lower), factor(upper), method)


def _alpha(model: LeadScrewModel, name: str, values: np.ndarray) -> np.ndarray:
    """Decay margin -max Re(lambda) [1/s] of the design with one parameter replaced."""
    return margins(model, {name: np.asarray(values, dtype=float)})[0]


def _move(model: LeadScrewModel, name: str, target: float) -> Fix | None:
    """The smallest change of one parameter (on a log scale) that reaches the margin ``target``."""
    d = model.drive
    p0 = float(getattr(d, name))
    if p0 == 0:
        return None
    sign = np.sign(p0)
    hi_limit = _upper_limit(d, name) * (0.999 if name == "mu" else 1.0)
    if name == "lam_deg":
        hi_limit = 0.999 * float(np.degrees(np.arctan(1.0 / d.mu))) if d.mu > 0 else 89.0
    span = 100.0 if name in ("Omega", "R", "lam_deg") else _BOUNDARY_SPAN
    best = None
    for direction in (1.0, -1.0):
        factors = np.geomspace(1.0, span**direction, 241)
        values = p0 * factors
        values = values[np.abs(values) <= hi_limit]
        if values.size < 2:
            continue
        alpha = _alpha(model, name, values)
        hit = np.flatnonzero(alpha >= target)
        if not hit.size:
            continue
        i = int(hit[0])
        if i == 0:
            return None  # the design already reaches the margin
        a, b = np.log(abs(values[i - 1])), np.log(abs(values[i]))
        root = brentq(lambda u: float(_alpha(model, name, [sign * np.exp(u)])[0]) - target, a, b, xtol=1e-10)
        value = float(sign * np.exp(root))
        # the root is on the near side of the margin; step just inside it so the margin is met
        value *= (1 + 1e-9) ** direction
        if best is None or abs(np.log(value / p0)) < abs(np.log(best / p0)):
            best = value
    if best is None:
        return None
    unit = UNITS[name]
    u = "" if unit == "-" else f" {unit}"
    change = f"{name} x{fmt(best / p0)} (to {fmt(best)}{u})"
    if name == "lam_deg":
        change = f"lead angle {fmt(best)} deg"
        if d.self_locking and np.tan(np.radians(best)) >= d.mu:
            change += " (not self-locking)"
    return Fix(name, unit, p0, best, best / p0, float(_alpha(model, name, [best])[0]), change)


def _reversal(model: LeadScrewModel, name: str) -> Fix:
    """The design with the sign of R or Omega reversed (the load against the nut's motion)."""
    p0 = float(getattr(model.drive, name))
    alpha = float(_alpha(model, name, [-p0])[0])
    what = "the axial load" if name == "R" else "the direction of travel"
    return Fix(name, UNITS[name], p0, -p0, -1.0, alpha, f"reverse {what} ({name} = {fmt(-p0)} {UNITS[name]})")


def _fixes(model: LeadScrewModel, target: float) -> tuple[Fix, ...]:
    """Single changes that make every mode decay at ``target`` 1/s at the design, smallest moves first.

    Each rank-one parameter of :data:`BOUNDARY_PARAMETERS` the model has, the lead angle and
    the speed are scanned a factor 1e4 (100 for the lead angle and the speed) either way
    and the crossing of the margin refined; reversing the load or the speed (one point
    each) is listed when it reaches the margin. A parameter whose change never reaches
    the margin is left out.
    """
    moves = []
    for name in (*BOUNDARY_PARAMETERS, "lam_deg", "Omega"):
        if name in model.parameters or name in FIX_PARAMETERS:
            fix = _move(model, name, target)
            if fix is not None:
                moves.append(fix)
    moves.sort(key=lambda f: abs(np.log(f.factor)))
    reversals = [f for f in (_reversal(model, "R"), _reversal(model, "Omega")) if f.margin >= target]
    return tuple(moves + reversals)


def _mode_numbers(an: ModalAnalysis) -> tuple[list[int], int | None]:
    """Growing modes (1-based) and, for the fastest one, the nearest stable mode in frequency."""
    rows = mode_rows(an)
    growing = [r["mode"] for r in rows if r["growing"]]
    if not growing:
        return [], None
    fastest = max((r for r in rows if r["growing"]), key=lambda r: r["eigenvalue"][0])
    others = [r for r in rows if not r["growing"]]
    if not others:
        return growing, None
    partner = min(others, key=lambda r: abs(r["natural_frequency_hz"] - fastest["natural_frequency_hz"]))
    return growing, partner["mode"]


def _criteria(model: LeadScrewModel, undamped: ModalAnalysis) -> dict[str, Any]:
    """The model's closed-form criteria and the natural frequencies and verdict without damping."""
    return {**model.closed_form_criteria(),
            "undamped_natural_frequencies_hz": [r["natural_frequency_hz"] for r in mode_rows(undamped)],
            "undamped_verdict": undamped.verdict}
