"""The design report: will a drive chatter, why, and what fixes it, in one result.

:func:`design_report` composes the toolkit's analyses of one drive and one model into a
frozen :class:`DesignReport`:

* the linear analysis about steady sliding (:meth:`leadscrew.LinearModel.analyze`) and,
  for comparison, the same model without damping;
* the mechanism at the design point, read from the stability map's classification
  (:mod:`leadscrew.maps`: mode coupling, the (7.21)-type condition or the kinematic
  constraint) together with the chapter's closed-form criteria
  (:mod:`leadscrew.criteria`);
* the eigenvalue loci in the stiffness (``kc``; ``k1`` for the support model) and in
  ``mu`` (:func:`leadscrew.sweep.sweep`) and a stability map over both around the
  design (:func:`leadscrew.maps.stability_map`);
* the nearest stability boundary in each rank-one parameter
  (:meth:`leadscrew.locus.ParameterLoop.margins`, or
  :func:`leadscrew.sweep.unstable_intervals` where the parameter does not enter
  affinely or its nominal value is zero);
* a stick-slip run when steady sliding is unstable
  (:func:`leadscrew.simulation.simulate`);
* a recommended damping with its verified worst-case margin over an uncertainty box
  (:func:`leadscrew.design.optimize_damping`), by default :func:`default_uncertainty`.

:meth:`DesignReport.summary` gives every number as plain data (``summary.json``),
:meth:`DesignReport.write_html` a self-contained HTML page (:mod:`leadscrew.report_html`).
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__, criteria
from .design import DAMPING_COEFFICIENTS, DampingDesign, UncertaintyBox, optimize_damping
from .errors import ParameterError
from .linear import ModalAnalysis
from .locus import parameter_loop
from .maps import (
    KINEMATIC_CONSTRAINT,
    MECHANISMS,
    MODE_COUPLING,
    NEGATIVE_SQUARED_FREQUENCY,
    StabilityMap,
    stability_map,
)
from .models import LeadScrewModel, get_model
from .params import DEFAULTS, DESCRIPTIONS, UNITS, Drive
from .simulation import SimulationResult, default_ic, simulate
from .sweep import EigenSweep, sweep, unstable_intervals

__all__ = [
    "DesignReport",
    "Mechanism",
    "BoundaryDistance",
    "Answer",
    "design_report",
    "default_uncertainty",
    "default_tuning",
    "load_direction",
    "fmt",
    "BOUNDARY_PARAMETERS",
    "DEFAULT_TUNE_BOUNDS",
    "DEFAULT_BOX_TEXT",
]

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


@dataclass(frozen=True)
class Mechanism:
    """What destabilizes (or would destabilize) steady sliding at the design point.

    Attributes
    ----------
    flags : int
        Sum of the :data:`leadscrew.maps.MECHANISMS` flags of the stability map at the
        design point (0 when not unstable).
    names : tuple of str
        Their descriptions.
    unstable_modes : tuple of int
        Numbers (1-based, by ascending natural frequency) of the growing modes.
    partner_mode : int or None
        For mode coupling: the stable mode nearest in frequency to the growing one.
    frequency_hz : float, [Hz]
        Damped frequency of the fastest-growing mode (NaN when stable).
    growth_rate : float, [1/s]
        Its real part, the spectral abscissa (negative when stable: the decay rate).
    criteria : dict of str to float
        The chapter's closed-form quantities: Routh-Hurwitz D1 .. D5 (2-DOF models,
        (7.30)-(7.34), (7.38)-(7.42)); for the thread model the undamped flutter range
        of kc (7.25) [N/m]; the undamped natural frequencies [Hz].
    explanation : str
        The mechanism in plain language.
    """

    flags: int
    names: tuple[str, ...]
    unstable_modes: tuple[int, ...]
    partner_mode: int | None
    frequency_hz: float
    growth_rate: float
    criteria: dict[str, Any]
    explanation: str

    @property
    def mode_coupling(self) -> bool:
        """True when the map classifies the design as mode coupling (flutter)."""
        return bool(self.flags & MODE_COUPLING)


@dataclass(frozen=True)
class BoundaryDistance:
    """The nearest stability boundary below and above the nominal value of one parameter.

    Attributes
    ----------
    param, unit : str
        The parameter and its unit.
    nominal : float, [unit]
        Its value in the design.
    lower, upper : float, [unit]
        Nearest boundary below / above (NaN when there is none within a factor 1e4, or,
        for mu, below cot(lam) where the models stop being valid).
    lower_factor, upper_factor : float, [-]
        ``lower / nominal`` and ``upper / nominal`` (NaN for a zero nominal value).
    method : str
        "loop margins" (:meth:`leadscrew.locus.ParameterLoop.margins`) or
        "unstable intervals" (:func:`leadscrew.sweep.unstable_intervals`).
    """

    param: str
    unit: str
    nominal: float
    lower: float
    upper: float
    lower_factor: float
    upper_factor: float
    method: str

    def nearest(self) -> tuple[str, float, float] | None:
        """The closer of the two boundaries as (side "lower"/"upper", value [unit], factor [-]).

        Closer means the smaller move on a log scale; None when neither exists or the
        nominal value is zero and only an absolute value is known.
        """
        options = [(side, getattr(self, side), getattr(self, f"{side}_factor"))
                   for side in ("lower", "upper")]
        options = [o for o in options if np.isfinite(o[1])]
        if not options:
            return None
        known = [o for o in options if np.isfinite(o[2]) and o[2] > 0]
        if not known:
            return options[0]
        return min(known, key=lambda o: abs(np.log(o[2])))


@dataclass(frozen=True)
class Answer:
    """The report's short answer in plain language.

    Attributes
    ----------
    will_chatter : bool
        True when steady sliding is unstable (small disturbances grow into vibration).
    chatter : str
        "Will it chatter?" answered, with the growth rate and, if simulated, the
        amplitude and frequency of the stick-slip motion.
    why : str
        "Why?": the mechanism.
    fix : str
        "What fixes it?": the recommended damping and the smallest single-parameter
        changes that restore stability (or, for a stable drive, the margins).
    """

    will_chatter: bool
    chatter: str
    why: str
    fix: str


@dataclass(frozen=True, eq=False)
class DesignReport:
    """Everything the design report says about one drive and model (from :func:`design_report`).

    Attributes
    ----------
    model : str
        Model name ("threads", "supports" or "3dof").
    title : str
        Its human-readable title.
    drive : Drive
        The analysed drive (SI units).
    analysis : ModalAnalysis
        Eigenvalues [1/s], frequencies [Hz], damping ratios and verdict of steady sliding.
    undamped : ModalAnalysis
        The same model with every damping coefficient (c, cc, c1) set to zero.
    mechanism : Mechanism
        The mechanism at the design point.
    stiffness : str
        The stiffness of the loci and the map: "kc", or "k1" for the support model.
    stiffness_sweep, mu_sweep : EigenSweep
        Eigenvalue loci over a factor 100 either way in the stiffness (log) and over
        mu from 0 to twice its value (below cot(lam)).
    stability_map : StabilityMap
        Verdict and mechanism over (stiffness, mu) on the same ranges.
    design_index : tuple of int
        (row, column) of the design point in the map (the grids contain it exactly).
    boundaries : tuple of BoundaryDistance
        Nearest boundary in each of :data:`BOUNDARY_PARAMETERS` that the model has.
    simulation : SimulationResult or None
        The stick-slip run (only when steady sliding is unstable and it was requested).
    simulation_note : str
        Why there is no run, or how it ended.
    discard : float, [s]
        Transient left out of the simulation's amplitude, frequency and stick fraction.
    damping : DampingDesign or None
        The recommended damping and its verified worst-case margin over the box.
    damping_note : str
        What the recommendation means (bounds reached, infeasible, ...).
    uncertain : dict of str to tuple
        The uncertainty box {name: (lo, hi, log)}, SI units.
    box_text : str
        The box in words.
    answer : Answer
        The plain-language answer.
    timings : dict of str to float
        Wall time of each stage [s].
    """

    model: str
    title: str
    drive: Drive
    analysis: ModalAnalysis
    undamped: ModalAnalysis
    mechanism: Mechanism
    stiffness: str
    stiffness_sweep: EigenSweep
    mu_sweep: EigenSweep
    stability_map: StabilityMap
    design_index: tuple[int, int]
    boundaries: tuple[BoundaryDistance, ...]
    simulation: SimulationResult | None
    simulation_note: str
    discard: float
    damping: DampingDesign | None
    damping_note: str
    uncertain: dict[str, tuple]
    box_text: str
    answer: Answer
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def verdict(self) -> str:
        """"stable", "marginal" or "unstable" (exact test on the characteristic polynomial)."""
        return self.analysis.verdict

    def modes(self) -> list[dict[str, Any]]:
        """One entry per mode (eigenvalues in the upper half plane, real ones each).

        Returns
        -------
        list of dict
            ``mode`` (1-based, ascending natural frequency), ``eigenvalue`` [re, im]
            [1/s], ``frequency_hz``, ``natural_frequency_hz`` [Hz], ``damping_ratio``
            [-] and ``growing`` (real part > 0).
        """
        return _modes(self.analysis)

    def summary(self) -> dict[str, Any]:
        """Every number of the report as plain JSON data (the content of ``summary.json``)."""
        d = self.drive
        an = self.analysis
        m = self.mechanism
        sim = None
        if self.simulation is not None:
            s = self.simulation.summary(self.discard)
            sim = {k: s[k] for k in ("dominant_frequency_hz", "amplitude_rad", "mean_amplitude_rad",
                                     "stick_fraction", "n_events", "success", "status", "message", "wall_s")}
            sim |= {"poincare_points": len(s["poincare"]), "t_end_s": float(self.simulation.t[-1]),
                    "discard_s": self.discard, "initial_condition": default_ic(get_model(self.model, d))}
        damping = None
        if self.damping is not None:
            damping = self.damping.summary()
            damping["box"] = self.box_text
        map_ = self.stability_map
        iy, ix = self.design_index
        out = {
            "leadscrew_version": __version__,
            "model": self.model,
            "model_title": self.title,
            "parameters": {n: {"value": float(getattr(d, n)), "unit": UNITS[n],
                               "description": DESCRIPTIONS[n]} for n in get_model(self.model, d).parameters},
            "derived": {
                "self_locking": bool(d.self_locking), "tan_lam": float(d.tan_lam),
                "s": float(d.s), "load_along_motion": bool(d.s > 0),
                "load_direction": load_direction(d),
                **{k: float(v) for k, v in d.derived().items() if k not in ("self_locking", "s")},
            },
            "verdict": an.verdict,
            "will_chatter": self.answer.will_chatter,
            "spectral_abscissa_per_s": an.spectral_abscissa,
            "modes": self.modes(),
            "undamped_modes": _modes(self.undamped),
            "mechanism": {
                "flags": m.flags, "names": list(m.names), "unstable_modes": list(m.unstable_modes),
                "partner_mode": m.partner_mode, "frequency_hz": m.frequency_hz,
                "growth_rate_per_s": m.growth_rate, "criteria": m.criteria, "explanation": m.explanation,
            },
            "loci": {self.stiffness: self.stiffness_sweep.summary(), "mu": self.mu_sweep.summary()},
            "stability_map": {
                **map_.summary(), "x_range": [float(map_.x[0]), float(map_.x[-1])],
                "y_range": [float(map_.y[0]), float(map_.y[-1])], "x_log": map_.x_log,
                "design": {map_.x_name: float(map_.x[ix]), map_.y_name: float(map_.y[iy])},
                "design_verdict": int(map_.verdict[iy, ix]), "design_mechanism": int(map_.mechanism[iy, ix]),
            },
            "boundaries": [vars(b) for b in self.boundaries],
            "simulation": sim,
            "simulation_note": self.simulation_note,
            "damping": damping,
            "damping_note": self.damping_note,
            "uncertain": {k: list(v) for k, v in self.uncertain.items()},
            "answer": {"will_chatter": self.answer.will_chatter, "chatter": self.answer.chatter,
                       "why": self.answer.why, "fix": self.answer.fix},
            "timings_s": dict(self.timings),
        }
        return _jsonable(out)

    def to_json(self) -> str:
        """:meth:`summary` as a JSON document (NaN written as null)."""
        return json.dumps(self.summary(), indent=2) + "\n"

    def write_html(self, path: str | Path) -> Path:
        """Write the self-contained HTML report (figures embedded, no external resources).

        Parameters
        ----------
        path : str or Path
            The HTML file; parent folders are created.

        Returns
        -------
        Path
        """
        from .report_html import render_html

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(render_html(self), encoding="utf-8")
        return path

    def save(self, directory: str | Path) -> tuple[Path, Path]:
        """Write ``report.html`` and ``summary.json`` into a folder.

        Parameters
        ----------
        directory : str or Path
            Output folder (created).

        Returns
        -------
        html, json : Path
        """
        directory = Path(directory)
        html = self.write_html(directory / "report.html")
        summary = directory / "summary.json"
        summary.write_text(self.to_json())
        return html, summary


# ---------------------------------------------------------------------------------------- helpers
def _jsonable(obj: Any) -> Any:
    """Plain JSON data (:func:`leadscrew.cli._common.to_jsonable`), NaN and infinity as None."""
    from .cli._common import to_jsonable

    def strict(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: strict(v) for k, v in x.items()}
        if isinstance(x, list):
            return [strict(v) for v in x]
        return None if isinstance(x, float) and not np.isfinite(x) else x

    return strict(to_jsonable(obj))


def load_direction(drive: Drive) -> str:
    """Which way the axial load acts relative to the nut's motion, in words.

    The chapter's Lemmas 7.3 and 7.4 and Remark 7.3: ``R Omega > 0`` means the load acts
    in the direction of the nut's translation (the only case in which friction can
    destabilize steady sliding), ``R Omega < 0`` that it acts against it.

    Parameters
    ----------
    drive : Drive
        A single drive.
    """
    if drive.s > 0:
        return "the axial load acts in the direction of the nut's motion (R Omega > 0)"
    return "the axial load acts against the nut's motion (R Omega < 0)"


def _modes(an: ModalAnalysis) -> list[dict[str, Any]]:
    ev = an.eigenvalues
    keep = ev.imag >= 0
    rows = []
    for i in np.flatnonzero(keep):
        rows.append({"eigenvalue": [float(ev[i].real), float(ev[i].imag)],
                     "frequency_hz": float(an.frequencies_hz[i]),
                     "natural_frequency_hz": float(an.natural_frequencies_hz[i]),
                     "damping_ratio": float(an.damping_ratios[i]), "growing": bool(ev[i].real > 0)})
    rows.sort(key=lambda r: r["natural_frequency_hz"])
    for j, r in enumerate(rows):
        r["mode"] = j + 1
    return [{"mode": r.pop("mode"), **r} for r in rows]


def default_uncertainty(model: LeadScrewModel) -> dict[str, tuple[float, float, bool]]:
    """The documented default uncertainty box around a design (:data:`DEFAULT_BOX_TEXT`).

    mu within +-30 % of its nominal value (kept below cot(lam); left out when mu is 0)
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
        box["mu"] = (0.7 * d.mu, min(1.3 * d.mu, 0.99 / d.tan_lam), False)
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


def _box_text(model: LeadScrewModel, box: UncertaintyBox, *, default: bool) -> str:
    """The uncertainty box in words, with its ranges."""
    d = model.drive
    parts = []
    for n, (lo, hi, log) in box.as_dict().items():
        unit = "" if UNITS[n] == "-" else f" {UNITS[n]}"
        rng = f"{fmt(lo, 4)} .. {fmt(hi, 4)}{unit}" + (", log-scanned" if log else "")
        if default and n == "mu":
            parts.append(f"mu within +-30 % of its nominal {fmt(d.mu, 4)} ({rng})")
        elif default:
            parts.append(f"{n} within a factor 3 of its nominal {fmt(float(getattr(d, n)), 4)}{unit} ({rng})")
        else:
            parts.append(f"{n} in {rng}")
    return " and ".join(parts)


def _stiffness(model: LeadScrewModel) -> str:
    return "kc" if "kc" in model.parameters else "k1"


def _undamped(model: LeadScrewModel) -> LeadScrewModel:
    zero = {n: 0.0 for n in DAMPING_COEFFICIENTS if n in model.parameters}
    return type(model)(model.drive.replace(**zero))


def _mu_values(d: Drive, n: int) -> np.ndarray:
    """mu from 0 to twice the design value (0.4 for mu = 0), below cot(lam), through the design."""
    hi = min(2.0 * d.mu if d.mu > 0 else 0.4, 0.95 / d.tan_lam)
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
    limit = 1.0 / d.tan_lam if name == "mu" else np.inf  # the models assume mu < cot(lam)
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


def _mode_numbers(an: ModalAnalysis) -> tuple[list[int], int | None]:
    """Growing modes (1-based) and, for the fastest one, the nearest stable mode in frequency."""
    rows = _modes(an)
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
    d = model.drive
    out: dict[str, Any] = {}
    if model.name in ("threads", "supports"):
        rh_of = criteria.routh_hurwitz_threads if model.name == "threads" else criteria.routh_hurwitz_supports
        rh = rh_of(d)
        out |= {f"D{i}": float(getattr(rh, f"D{i}")) for i in range(1, 6)}
    if model.name == "threads":
        lo, hi = criteria.flutter_kc(d)
        und = criteria.undamped_threads(d)
        out |= {"undamped_flutter_kc": [float(lo), float(hi)],
                "undamped_a2": float(und.a2), "undamped_discriminant": float(und.discriminant)}
    out["undamped_natural_frequencies_hz"] = [r["natural_frequency_hz"] for r in _modes(undamped)]
    out["undamped_verdict"] = undamped.verdict
    return out


def _explain(model: LeadScrewModel, an: ModalAnalysis, flags: int, modes: list[int], partner: int | None,
             crit: dict[str, Any]) -> str:
    """The mechanism in words, from the map's flags and the closed-form criteria."""
    d = model.drive
    rows = {r["mode"]: r for r in _modes(an)}
    lock = (f"the drive is self-locking (mu = {fmt(d.mu)} > tan(lam) = {fmt(d.tan_lam)})" if d.self_locking
            else f"the drive is not self-locking (mu = {fmt(d.mu)} <= tan(lam) = {fmt(d.tan_lam)})")
    if an.verdict != "unstable":
        why = []
        if d.s < 0:
            why.append("the load acts against the nut's motion (R Omega < 0), and then steady sliding is "
                       "always stable (Lemma 7.3)")
        elif not d.self_locking:
            why.append(f"{lock}, and with R Omega > 0 that makes steady sliding stable (Lemma 7.4)")
        else:
            why.append(f"{lock} and the load acts in the direction of the motion (R Omega > 0), the "
                       "conditions under which friction can couple the modes (Lemma 7.1), but the damping "
                       "keeps every mode decaying")
        if an.verdict == "marginal":
            why.append("without damping the modes are at best neutrally stable (marginal)")
        return "Steady sliding is " + an.verdict + ": " + "; ".join(why) + "."
    parts = []
    fast = rows[max(modes, key=lambda j: rows[j]["eigenvalue"][0])]
    grow = (f"mode {fast['mode']} ({fmt(fast['frequency_hz'], 4)} Hz) grows at "
            f"{fmt(fast['eigenvalue'][0], 4)} 1/s "
            f"(damping ratio {fmt(fast['damping_ratio'])})")
    if flags & KINEMATIC_CONSTRAINT:
        parts.append(f"Kinematic constraint (7.48): D1 = I (m + m1) - m m1 xi0 rm^2 tan(lam) = "
                     f"{fmt(crit.get('D1', float('nan')))} <= 0, so the accelerations are not determined by "
                     "the state (a Painleve-type paradox of the friction contact).")
    if flags & MODE_COUPLING:
        pair = (f"modes {min(partner, fast['mode'])} and {max(partner, fast['mode'])}" if partner
                else "two modes")
        freqs = ""
        if partner:
            fa, fb = sorted((rows[partner]["frequency_hz"], fast["frequency_hz"]))
            freqs = f" ({fmt(fa, 4)} and {fmt(fb, 4)} Hz)"
        text = (f"Mode coupling (flutter): friction in the threads makes the stiffness and damping matrices "
                f"asymmetric and couples {pair}{freqs}; {grow}. Friction can do this only in a self-locking "
                "drive with the load acting in the direction of the nut's motion (Lemmas 7.1, 7.3, 7.4); "
                f"here mu = {fmt(d.mu)} > tan(lam) = {fmt(d.tan_lam)} and R Omega > 0.")
        if model.name == "threads":
            lo, hi = crit["undamped_flutter_kc"]
            fu = crit["undamped_natural_frequencies_hz"]
            if np.isnan(lo):
                text += " Without damping the thread model has no flutter range in kc (7.25)."
            elif lo < d.kc < hi:
                text += (f" Without damping the model flutters for {fmt(lo)} < kc < {fmt(hi)} N/m (7.25), "
                         f"which contains kc = {fmt(d.kc)} N/m.")
            else:
                text += (f" Without damping the modes would be neutrally stable at {fmt(fu[0], 4)} and "
                         f"{fmt(fu[1], 4)} Hz: kc = {fmt(d.kc)} N/m lies outside the undamped flutter range "
                         f"{fmt(lo)} .. {fmt(hi)} "
                         "N/m of (7.25), so it is the damping acting through the asymmetric coupling that "
                         "destabilizes them")
                failing = [k for k in ("D4", "D5") if crit[k] <= 0]
                eqs = {"D4": "(7.33)", "D5": "(7.34)"}
                text += (": the Routh-Hurwitz " + ("condition " if len(failing) == 1 else "conditions ")
                         + " and ".join(f"{k} > 0 {eqs[k]}" for k in failing)
                         + (" fails." if len(failing) == 1 else " fail.") if failing else ".")
        elif model.name == "supports":
            failing = [k for k in ("D4", "D5") if crit[k] <= 0]
            if failing:
                text += (" All coefficients (7.38)-(7.40) are positive; the Routh-Hurwitz "
                         + ("condition " if len(failing) == 1 else "conditions ")
                         + " and ".join(f"{k} > 0" for k in failing) + " of (7.41)-(7.42) "
                         + ("fails" if len(failing) == 1 else "fail") + "; the boundary is (7.49).")
        parts.append(text)
    if flags & NEGATIVE_SQUARED_FREQUENCY:
        parts.append("(7.21)-type condition: a coefficient of the characteristic polynomial is not positive "
                     "((7.31)-(7.32), the damped form of a2 > 0 in (7.21)); a squared frequency has a "
                     f"negative real part; {grow}.")
    if not parts:
        parts.append(f"Unstable: {grow}.")
    return " ".join(parts)


def fmt(x: float, digits: int = 3) -> str:
    """A number for prose: ``digits`` significant digits, powers of ten as ``2e7``, not ``2e+07``.

    Parameters
    ----------
    x : float
        The number.
    digits : int, optional
        Significant digits.
    """
    if not np.isfinite(x):
        return str(x)
    text = f"{x:.{digits}g}"
    if "e" in text:
        mant, exp = text.split("e")
        text = f"{mant}e{int(exp)}"
    return text


def _answer(model: LeadScrewModel, an: ModalAnalysis, mech: Mechanism,
            boundaries: tuple[BoundaryDistance, ...],
            sim: SimulationResult | None, sim_note: str, discard: float, damping: DampingDesign | None,
            damping_note: str, box_text: str) -> Answer:
    unstable = an.verdict == "unstable"
    if unstable:
        chatter = ("Yes. Steady sliding is unstable: small disturbances grow at "
                   f"{fmt(an.spectral_abscissa, 4)} 1/s "
                   f"at {fmt(mech.frequency_hz, 4)} Hz.")
        if sim is not None and sim.success:
            chatter += (f" In the nonlinear run ({fmt(sim.t[-1])} s, the first {discard:g} s discarded) "
                        "the drive "
                        + ("settles into stick-slip vibration" if sim.stick_fraction(discard) > 0 else
                           "settles into a friction-induced vibration without sticking")
                        + ": screw-angle deviation up to "
                        f"{fmt(sim.amplitude(discard))} rad, dominant frequency "
                        f"{fmt(sim.dominant_frequency(discard), 4)} Hz "
                        f"(the growing linear mode: {fmt(mech.frequency_hz, 4)} Hz), "
                        f"stuck {fmt(100 * sim.stick_fraction(discard))} % of the time.")
        elif sim_note:
            chatter += f" {sim_note}"
    elif an.verdict == "marginal":
        chatter = ("On the edge: steady sliding is marginally stable (undamped modes neither grow nor "
                   "decay); "
                   "any destabilizing effect the model leaves out can make it chatter.")
    else:
        chatter = (f"No, not from small disturbances: steady sliding is stable, every mode decays at "
                   f"{fmt(-an.spectral_abscissa, 4)} 1/s or faster (smallest damping ratio "
                   f"{fmt(float(np.min(an.damping_ratios)))}). This is a linear verdict; large disturbances "
                   "are not covered.")
    why = mech.explanation
    moves = []
    for b in boundaries:
        near = b.nearest()
        if near is None:
            continue
        side, value, factor = near
        if np.isfinite(factor):
            unit = "" if b.unit == "-" else f" {b.unit}"
            moves.append((abs(np.log(factor)), f"{b.param} x{fmt(factor)} (to {fmt(value)}{unit})"))
        else:
            moves.append((np.inf, f"{b.param} to {fmt(value)} {b.unit}".rstrip(" -")))
    moves.sort(key=lambda m: m[0])
    move_text = ", ".join(m[1] for m in moves[:4])
    fixes = []
    if an.verdict == "stable":
        fixes.append("Nothing needs fixing at the nominal design; "
                     + (f"the nearest stability boundaries are at {move_text}." if move_text else
                        "no single parameter reaches a stability boundary within a factor 1e4."))
    if damping is not None:
        rec = ", ".join(f"{k} = {fmt(v)} {UNITS[k]}" for k, v in damping.damping.items())
        nominal = f"nominal damping: worst case {fmt(damping.nominal_margin)} 1/s"
        if damping.margin < damping.nominal_margin:
            fixes.append(f"The damper sizing found no damping within the tuned bounds that keeps {box_text} "
                         f"stable, and its result ({rec}, worst case {fmt(damping.margin)} 1/s) is worse "
                         f"than the nominal damping ({fmt(damping.nominal_margin)} 1/s): a failure of the "
                         "optimizer, "
                         "not a recommendation.")
        elif damping.margin > 0:
            fixes.append(f"{'For robustness, d' if an.verdict == 'stable' else 'D'}amping {rec} keeps steady "
                         f"sliding stable, every mode decaying at {fmt(damping.margin)} 1/s or faster, for "
                         f"{box_text} ({nominal}).")
            if damping_note:
                fixes.append(damping_note)
        else:
            fixes.append(f"No damping within the tuned bounds keeps the whole box ({box_text}) stable: the "
                         f"best found, {rec}, leaves a worst-case growth rate of {fmt(-damping.margin)} 1/s "
                         f"({nominal}).")
            if damping_note:
                fixes.append(damping_note)
    if unstable and move_text:
        fixes.append(f"One change alone that restores stability (the smallest moves first): {move_text}.")
    return Answer(unstable, chatter, why, " ".join(fixes))


def _damping_note(design: DampingDesign) -> str:
    notes = []
    at_bound = [k for k, v in design.damping.items() if v >= design.tune_bounds[k][1] * (1 - 1e-6)]
    if at_bound:
        notes.append(f"{', '.join(at_bound)} reached the upper bound of the tuned range "
                     f"({', '.join(f'{k} <= {design.tune_bounds[k][1]:g}' for k in at_bound)}): more of it "
                     "would raise the margin further (widen the range with --tune).")
    if not design.success:  # infeasible is an answer (with its mechanism), not a failure to converge
        notes.append(f"Damper sizing: {design.message}." if design.status == "infeasible" else
                     f"The damper sizing did not converge ({design.status}: {design.message}).")
    if design.margin < design.nominal_margin:
        notes.append(f"The recommended damping is worse over the box than the nominal damping "
                     f"({fmt(design.margin)} vs {fmt(design.nominal_margin)} 1/s): the optimizer found a "
                     "poor "
                     "local optimum; do not use it.")
    return " ".join(notes)


def design_report(model: LeadScrewModel | str, *, uncertain: Mapping[str, tuple] | None = None,
                  tune: Mapping[str, tuple[float, float]] | None = None, simulation: bool = True,
                  t_end: float = 4.0, discard: float = 2.0, progress: bool = False,
                  backend: str = "auto") -> DesignReport:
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
    box = UncertaintyBox.from_mapping(default_uncertainty(model) if uncertain is None else uncertain, model)
    box_text = _box_text(model, box, default=uncertain is None)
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
    stiff_sweep = sweep(model, stiff, kv)
    mu_sweep = sweep(model, "mu", mv)
    map_ = stability_map(model, (stiff, _stiffness_values(float(getattr(d, stiff)), _MAP_SHAPE[1])),
                         ("mu", _mu_values(d, _MAP_SHAPE[0])))
    ix = int(np.flatnonzero(map_.x == getattr(d, stiff))[0])
    iy = int(np.flatnonzero(map_.y == d.mu)[0])
    done("loci_and_map")

    stage("mechanism at the design point and the distance to the nearest stability boundary")
    flags = int(map_.mechanism[iy, ix])
    modes, partner = _mode_numbers(an)
    crit = _criteria(model, undamped)
    rows = {r["mode"]: r for r in _modes(an)}
    fastest = max(modes, key=lambda j: rows[j]["eigenvalue"][0]) if modes else None
    mech = Mechanism(
        flags=flags, names=tuple(MECHANISMS[f] for f in sorted(MECHANISMS) if flags & f),
        unstable_modes=tuple(modes), partner_mode=partner,
        frequency_hz=rows[fastest]["frequency_hz"] if fastest else float("nan"),
        growth_rate=an.spectral_abscissa, criteria=crit,
        explanation=_explain(model, an, flags, modes, partner, crit),
    )
    boundaries = tuple(_boundary(model, n) for n in BOUNDARY_PARAMETERS if n in model.parameters)
    done("mechanism_and_boundaries")

    tune = dict(tune) if tune is not None else default_tuning(model)
    stage(f"damper sizing ({', '.join(tune)}) over {box_text}")
    damping = optimize_damping(model, tune, box.as_dict(), objective="max-margin")
    damping_note = _damping_note(damping)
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

    answer = _answer(model, an, mech, boundaries, sim, sim_note, discard, damping, damping_note, box_text)
    return DesignReport(
        model=model.name, title=model.title, drive=d, analysis=an, undamped=undamped, mechanism=mech,
        stiffness=stiff, stiffness_sweep=stiff_sweep, mu_sweep=mu_sweep, stability_map=map_,
        design_index=(iy, ix), boundaries=boundaries, simulation=sim, simulation_note=sim_note,
        discard=float(discard), damping=damping, damping_note=damping_note, uncertain=box.as_dict(),
        box_text=box_text,
        answer=answer, timings=timings,
    )
