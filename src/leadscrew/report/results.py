"""The design report's results: what :func:`leadscrew.report.design_report` returns.

:class:`DesignReport` carries every result the report composes (the modal analysis,
the eigenvalue loci, the stability map, the nearest boundaries, the stick-slip run and
the damper sizing) with the :class:`Mechanism` at the design point and the plain-language
:class:`Answer`. :meth:`DesignReport.summary` gives every number as plain data
(``summary.json``); :meth:`DesignReport.write_html` hands the report to
:func:`leadscrew.report.html.render_html`, which reads it and imports nothing back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from .._json import to_jsonable
from ..design import DampingDesign
from ..linear import ModalAnalysis
from ..loci import EigenvalueLoci
from ..maps import StabilityMap
from ..mechanisms import MODE_COUPLING
from ..models import get_model
from ..params import DESCRIPTIONS, UNITS, Drive
from ..polynomials import RTOL
from ..simulation import SimulationResult
from ._format import load_direction

__all__ = ["DesignReport", "Mechanism", "BoundaryDistance", "Fix", "Answer"]


def mode_rows(analysis: ModalAnalysis) -> list[dict[str, Any]]:
    """One entry per mode of a modal analysis (eigenvalues in the upper half plane, real ones each).

    Parameters
    ----------
    analysis : ModalAnalysis
        The linear analysis of steady sliding.

    Returns
    -------
    list of dict
        ``mode`` (1-based, ascending natural frequency), ``eigenvalue`` [re, im]
        [1/s], ``frequency_hz``, ``natural_frequency_hz`` [Hz], ``damping_ratio``
        [-] and ``growing``: the real part is positive beyond the tolerance of the
        verdict (:data:`leadscrew.polynomials.RTOL` relative to ``|lambda|``) and the
        verdict is "unstable", so that a mode of a marginal (undamped) drive whose real
        part is a round-off 1e-13 1/s is not called growing.
    """
    ev = analysis.eigenvalues
    unstable = analysis.verdict == "unstable"
    keep = ev.imag >= 0
    rows = []
    for i in np.flatnonzero(keep):
        rows.append({"eigenvalue": [float(ev[i].real), float(ev[i].imag)],
                     "frequency_hz": float(analysis.frequencies_hz[i]),
                     "natural_frequency_hz": float(analysis.natural_frequencies_hz[i]),
                     "damping_ratio": float(analysis.damping_ratios[i]),
                     "growing": bool(unstable and ev[i].real > RTOL * abs(ev[i]))})
    rows.sort(key=lambda r: r["natural_frequency_hz"])
    for j, r in enumerate(rows):
        r["mode"] = j + 1
    return [{"mode": r.pop("mode"), **r} for r in rows]


def _cost(design: DampingDesign) -> dict[str, Any]:
    """The steady-sliding cost of a damper sizing's design, for ``summary.json``."""
    return {"steady_drag": design.steady_drag, "steady_power_W": design.steady_power,
            "steady_power_total_W": float(sum(design.steady_power.values())),
            "wind_up_rad": design.wind_up, "nominal_wind_up_rad": design.nominal_wind_up,
            "at_bound": design.at_bound}


@dataclass(frozen=True)
class Mechanism:
    """What destabilizes (or would destabilize) steady sliding at the design point.

    Attributes
    ----------
    flags : int
        Sum of the :data:`leadscrew.mechanisms.MECHANISMS` flags of the stability map at the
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
        The chapter's closed-form quantities of the model
        (:meth:`leadscrew.models.LeadScrewModel.closed_form_criteria`: Routh-Hurwitz
        D1 .. D5 of the 2-DOF models, (7.31)-(7.34) and (7.38)-(7.42); for the thread
        model the undamped criteria (7.21)-(7.25), the flutter range of kc in N/m), then
        ``undamped_natural_frequencies_hz`` [Hz] and ``undamped_verdict`` of the model
        without damping.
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
        "unstable intervals" (:func:`leadscrew.loci.unstable_intervals`).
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
class Fix:
    """One change of the design, alone, that makes steady sliding decay at a required margin.

    Attributes
    ----------
    param : str
        The parameter changed (``lam_deg``, ``R`` and ``Omega`` included).
    unit : str
        Its unit.
    nominal : float, [unit]
        Its value in the design.
    value : float, [unit]
        The value at which every mode decays at the required margin (for a sign change:
        the nominal value reversed).
    factor : float, [-]
        ``value / nominal`` (-1 for a sign change).
    margin : float, [1/s]
        The decay margin ``-max Re(lambda)`` at ``value``: the required margin for a
        move, whatever the reversal gives for a sign change.
    change : str
        The change in words, e.g. ``"mu x0.55 (to 0.12)"``.
    """

    param: str
    unit: str
    nominal: float
    value: float
    factor: float
    margin: float
    change: str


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
    """Everything the design report says about one drive and model.

    Made by :func:`leadscrew.report.design_report`.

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
    stiffness_sweep, mu_sweep : EigenvalueLoci
        Eigenvalue loci over a factor 100 either way in the stiffness (log) and over
        mu from 0 to twice its value (below cot(lam)).
    stability_map : StabilityMap
        Verdict and mechanism over (stiffness, mu) on the same ranges.
    design_index : tuple of int
        (row, column) of the design point in the map (the grids contain it exactly).
    boundaries : tuple of BoundaryDistance
        Nearest boundary in each of :data:`leadscrew.report.BOUNDARY_PARAMETERS` that
        the model has.
    simulation : SimulationResult or None
        The stick-slip run (only when steady sliding is unstable and it was requested).
    simulation_note : str
        Why there is no run, or how it ended.
    friction : str
        The sliding law of the thread friction ("book" or "exact"; it matters where the
        coefficient has a slope mu'_ss).
    orbit : PeriodicOrbit or None
        The limit cycle of the run found as a periodic orbit (:func:`leadscrew.orbits.periodic_orbit`):
        period, amplitude, Floquet multipliers, stable or not; ``success`` is False where the motion is
        not periodic (period above 8 returns, irregular). None without a run.
    discard : float, [s]
        Transient left out of the simulation's amplitude, frequency and stick fraction.
    damping : DampingDesign or None
        The damping with the largest verified worst-case margin over the box.
    least_damping : DampingDesign or None
        The least damping (min-damping objective) whose verified worst-case margin over
        the box reaches ``required_margin``; None when the largest margin does not reach
        it or there is no damper sizing.
    required_margin : float, [1/s]
        The decay margin the report asks of a fix (the least damping and ``fixes``).
    fixes : tuple of Fix
        Single changes that reach ``required_margin``, smallest moves first.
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
    stiffness_sweep: EigenvalueLoci
    mu_sweep: EigenvalueLoci
    stability_map: StabilityMap
    design_index: tuple[int, int]
    boundaries: tuple[BoundaryDistance, ...]
    simulation: SimulationResult | None
    simulation_note: str
    discard: float
    damping: DampingDesign | None
    least_damping: DampingDesign | None
    required_margin: float
    fixes: tuple[Fix, ...]
    damping_note: str
    uncertain: dict[str, tuple]
    box_text: str
    answer: Answer
    timings: dict[str, float] = field(default_factory=dict)
    orbit: Any = None
    friction: str = "book"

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
        return mode_rows(self.analysis)

    def summary(self) -> dict[str, Any]:
        """Every number of the report as plain JSON data (the content of ``summary.json``)."""
        d = self.drive
        an = self.analysis
        m = self.mechanism
        sim = None
        if self.simulation is not None:
            s = self.simulation.summary(self.discard)
            sim = {k: s[k] for k in ("dominant_frequency_hz", "amplitude_rad", "mean_amplitude_rad",
                                     "stick_fraction", "n_events", "success", "status", "message", "wall_s",
                                     "amplitude_about_mean_rad", "nut_amplitude_m", "contact_force_min_N",
                                     "contact_force_max_N", "flank_reversal_fraction", "regularity", "period",
                                     "distinct_maxima")}
            sim["steady_contact_force_N"] = float(d.N0)
            sim |= {"poincare_points": len(s["poincare"]), "t_end_s": float(self.simulation.t[-1]),
                    "discard_s": self.discard, "initial_condition": get_model(self.model, d).default_ic()}
        damping = None
        if self.damping is not None:
            damping = self.damping.summary() | _cost(self.damping)
            damping["box"] = self.box_text
        least = None
        if self.least_damping is not None:
            least = self.least_damping.summary() | _cost(self.least_damping)
            least["box"] = self.box_text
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
            "undamped_modes": mode_rows(self.undamped),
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
            "orbit": None if self.orbit is None else self.orbit.summary(),
            "friction": self.friction,
            "damping": damping,
            "damping_note": self.damping_note,
            "least_damping": least,
            "required_margin_per_s": self.required_margin,
            "fixes": [vars(f) for f in self.fixes],
            "uncertain": {k: list(v) for k, v in self.uncertain.items()},
            "answer": {"will_chatter": self.answer.will_chatter, "chatter": self.answer.chatter,
                       "why": self.answer.why, "fix": self.answer.fix},
            "timings_s": dict(self.timings),
        }
        return to_jsonable(out)

    def to_json(self) -> str:
        """:meth:`summary` as a JSON document (NaN written as null)."""
        return json.dumps(self.summary(), indent=2) + "\n"

    def write_html(self, path: str | Path, *, command: str | None = None) -> Path:
        """Write the self-contained HTML report (figures embedded, no external resources).

        A convenience for :func:`leadscrew.report.html.render_html`, which draws the
        figures (:mod:`leadscrew.plotting.report`) and lays out the page.

        Parameters
        ----------
        path : str or Path
            The HTML file; parent folders are created.
        command : str, optional
            The command that reproduces the report, quoted in the page's footer (the
            ``leadscrew report`` CLI passes its own); none is quoted when omitted.

        Returns
        -------
        Path
        """
        from .html import render_html

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(render_html(self, command=command), encoding="utf-8")
        return path

    def save(self, directory: str | Path, *, command: str | None = None) -> tuple[Path, Path]:
        """Write ``report.html`` and ``summary.json`` into a folder.

        Parameters
        ----------
        directory : str or Path
            Output folder (created).
        command : str, optional
            The command that reproduces the report, for the page (:meth:`write_html`).

        Returns
        -------
        html, json : Path
        """
        directory = Path(directory)
        html = self.write_html(directory / "report.html", command=command)
        summary = directory / "summary.json"
        summary.write_text(self.to_json())
        return html, summary
