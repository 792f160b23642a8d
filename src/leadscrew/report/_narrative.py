"""The report's prose: the mechanism, the short answer and the notes, generated from the results.

Every equation number quoted comes from the model
(:attr:`~leadscrew.models.LeadScrewModel.criteria_equations`) or names the chapter's
general results (Lemmas 7.1, 7.3, 7.4; (7.21) and (7.48)); which sentences apply
follows from the model's closed-form criteria
(:meth:`~leadscrew.models.LeadScrewModel.closed_form_criteria`) and the stability
map's classification, never from the model's name. docs/physics.rst derives them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..mechanisms import KINEMATIC_CONSTRAINT, MODE_COUPLING, NEGATIVE_SLOPE, NEGATIVE_SQUARED_FREQUENCY
from ..params import UNITS
from ._format import fmt
from .results import Answer, Fix, Mechanism, mode_rows

if TYPE_CHECKING:  # pragma: no cover
    from ..design import DampingDesign, UncertaintyBox
    from ..linear import ModalAnalysis
    from ..models import LeadScrewModel
    from ..params import Drive
    from ..simulation import SimulationResult

__all__: list[str] = []


def describe_box(model: LeadScrewModel, box: UncertaintyBox, *, default: bool) -> str:
    """The uncertainty box in words, with its ranges (the default box relative to the design)."""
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


def _hurwitz_failure(crit: dict[str, Any], equations: dict[str, str]) -> str:
    """"the Routh-Hurwitz condition(s) D4 > 0 ... fail(s)" for those of D4, D5 that fail ("" for none).

    Each condition is quoted with its own equation number where the model has one,
    else the pair with the model's range of Hurwitz equations.
    """
    failing = [k for k in ("D4", "D5") if crit[k] <= 0]
    if not failing:
        return ""
    one = len(failing) == 1
    if all(k in equations for k in failing):
        conditions = " and ".join(f"{k} > 0 {equations[k]}" for k in failing)
    else:
        conditions = " and ".join(f"{k} > 0" for k in failing) + f" of {equations['hurwitz']}"
    return ("the Routh-Hurwitz " + ("condition " if one else "conditions ") + conditions
            + (" fails" if one else " fail"))


def _closed_form_coupling(model: LeadScrewModel, crit: dict[str, Any]) -> str:
    """What the closed-form criteria add to a mode-coupling explanation ("" without any)."""
    d = model.drive
    eqs = model.criteria_equations
    if "undamped_flutter_kc" in crit:  # the undamped model has a closed-form flutter range of kc
        lo, hi = crit["undamped_flutter_kc"]
        fu = crit["undamped_natural_frequencies_hz"]
        if np.isnan(lo):
            return f" Without damping the thread model has no flutter range in kc {eqs['flutter']}."
        if lo < d.kc < hi:
            return (f" Without damping the model flutters for {fmt(lo)} < kc < {fmt(hi)} N/m "
                    f"{eqs['flutter']}, which contains kc = {fmt(d.kc)} N/m.")
        failure = _hurwitz_failure(crit, eqs)
        return (f" Without damping the modes would be neutrally stable at {fmt(fu[0], 4)} and "
                f"{fmt(fu[1], 4)} Hz: kc = {fmt(d.kc)} N/m lies outside the undamped flutter range "
                f"{fmt(lo)} .. {fmt(hi)} N/m of {eqs['flutter']}, so it is the damping acting through the "
                "asymmetric coupling that destabilizes them" + (f": {failure}." if failure else "."))
    if "D4" in crit:  # Routh-Hurwitz in closed form, no undamped criteria
        failure = _hurwitz_failure(crit, eqs)
        if failure:
            return (f" All coefficients {eqs['coefficients']} are positive; {failure}; the boundary is "
                    f"{eqs['boundary']}.")
    return ""


def explain_mechanism(model: LeadScrewModel, an: ModalAnalysis, flags: int, modes: list[int],
                      partner: int | None, crit: dict[str, Any]) -> str:
    """The mechanism in words, from the map's flags and the closed-form criteria.

    Parameters
    ----------
    model : LeadScrewModel
        The model and its drive.
    an : ModalAnalysis
        Its linear analysis about steady sliding.
    flags : int
        The stability map's mechanism flags at the design point.
    modes : list of int
        The growing modes (1-based).
    partner : int or None
        The stable mode nearest in frequency to the fastest-growing one.
    crit : dict
        :attr:`Mechanism.criteria`.

    Returns
    -------
    str
    """
    d = model.drive
    rows = {r["mode"]: r for r in mode_rows(an)}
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
        text += _closed_form_coupling(model, crit)
        parts.append(text)
    if flags & NEGATIVE_SQUARED_FREQUENCY:
        parts.append("(7.21)-type condition: a coefficient of the characteristic polynomial is not positive "
                     "((7.31)-(7.32), the damped form of a2 > 0 in (7.21)); a squared frequency has a "
                     f"negative real part; {grow}.")
    if flags & NEGATIVE_SLOPE:
        parts.append(f"Negative slope (the physics page, 'Velocity-dependent friction'): the drive is "
                     f"stable with mu'_ss set to 0 at the same mu_ss = {fmt(model.drive.mu_ss)} and unstable "
                     f"with mu'_ss = {fmt(model.drive.dmu_ss)} s/m; {grow}.")
    if not parts:
        parts.append(f"Unstable: {grow}.")
    return " ".join(parts)


def damper_cost(design: DampingDesign, *, short: bool = False) -> str:
    """The cost of a damper sizing's design in steady sliding, in words.

    Parameters
    ----------
    design : DampingDesign
        A result of :func:`leadscrew.design.optimize_damping`.
    short : bool, optional
        Numbers only, without the nominal wind-up.

    Returns
    -------
    str
        The drag torque ``c Omega`` [N m], the power ``c Omega**2`` [W] and the steady
        wind-up of the coupling ``|u10|`` [rad] beside its nominal value, e.g.
        ``"1.13 N m drag (45.1 W at 40 rad/s), coupling wind-up 1.16 rad (now 0.0691)"``.
    """
    drag = design.steady_drag.get("c", 0.0)
    power = sum(design.steady_power.values())
    omega = abs(float(design.drive.Omega))
    if short:
        return f"{fmt(drag)} N m, {fmt(power)} W, wind-up {fmt(design.wind_up)} rad"
    return (f"{fmt(drag)} N m drag ({fmt(power)} W at {fmt(omega)} rad/s), coupling wind-up "
            f"{fmt(design.wind_up)} rad (now {fmt(design.nominal_wind_up)})")


def _values(design: DampingDesign) -> str:
    pins = design.at_bound
    return ", ".join(f"{k} = {fmt(v)} {UNITS[k]}" + (f" ({pins[k]} bound)" if k in pins else "")
                     for k, v in design.damping.items())


def plain_mechanism(drive: Drive, an: ModalAnalysis, mech: Mechanism) -> str:
    """Why the drive chatters (or does not), in plain words without equation numbers.

    Parameters
    ----------
    drive : Drive
        The design.
    an : ModalAnalysis
        Its linear analysis about steady sliding.
    mech : Mechanism
        The mechanism at the design point (:attr:`Mechanism.explanation` has the
        lemmas, the Routh-Hurwitz conditions and the undamped flutter range).

    Returns
    -------
    str
    """
    lock = f"mu = {fmt(drive.mu)} > tan(lam) = {fmt(drive.tan_lam)}"
    if an.verdict != "unstable":
        if drive.s < 0:
            return ("The axial load acts against the nut's motion; thread friction then cannot feed a "
                    "vibration.")
        if not drive.self_locking:
            return (f"The lead is not self-locking (mu = {fmt(drive.mu)} <= tan(lam) = "
                    f"{fmt(drive.tan_lam)}); thread friction then cannot feed a vibration.")
        return (f"Thread friction could feed a vibration (a self-locking lead, {lock}, and the load along "
                "the nut's motion), but the damping "
                + ("takes out more energy than friction puts in." if an.verdict == "stable" else
                   "is zero, so the modes neither grow nor decay."))
    parts = []
    rows = {r["mode"]: r for r in mode_rows(an)}
    if mech.flags & MODE_COUPLING:
        pair = ""
        if mech.partner_mode and mech.unstable_modes:
            fa, fb = sorted(rows[j]["frequency_hz"] for j in (mech.partner_mode, max(
                mech.unstable_modes, key=lambda j: rows[j]["eigenvalue"][0])))
            pair = f" ({fmt(fa)} and {fmt(fb)} Hz)"
        parts.append(f"Friction in the self-locking threads ({lock}), with the load along the nut's motion, "
                     f"couples the two vibration modes{pair} so that one feeds the other: mode-coupling "
                     "flutter.")
    if mech.flags & KINEMATIC_CONSTRAINT:
        parts.append("Friction locks the nut's and the screw's accelerations together: the equations of "
                     "motion no longer have a unique solution (the kinematic constraint, a Painleve-type "
                     "paradox).")
    if mech.flags & NEGATIVE_SQUARED_FREQUENCY:
        parts.append("Friction takes away more stiffness than the drive has: one mode has no restoring force "
                     "left and runs away.")
    if mech.flags & NEGATIVE_SLOPE:
        parts.append(_negative_slope_text(drive))
    return " ".join(parts) or f"A mode grows at {fmt(an.spectral_abscissa)} 1/s."


def _negative_slope_text(drive: Drive) -> str:
    """The negative-slope mechanism in plain words, with the slope at steady sliding."""
    return (f"The thread friction falls as the nut slides faster (mu'_ss = {fmt(drive.dmu_ss)} s/m at "
            f"{fmt(drive.v_ss)} m/s, mu_ss = {fmt(drive.mu_ss)}): a falling coefficient is negative "
            "damping, which feeds the motion (the negative-slope mechanism, not mode coupling). A "
            "faster drive (out of the Stribeck range), more damping or a nut material with a flatter "
            "friction curve removes it.")


def _run_text(sim: SimulationResult, discard: float, f_mode: float) -> str:
    """The stick-slip run in one sentence: regularity, frequency, amplitudes, contact force."""
    reg = sim.regularity(discard)
    f_dom = sim.dominant_frequency(discard)
    kind = reg["regularity"]
    motion = "stick-slip" if sim.stick_fraction(discard) > 0 else "vibration without sticking"
    if kind.startswith("period-"):
        what = f"{'periodic' if reg['period'] == 1 else kind} {motion}"
    elif kind == "irregular":
        what = f"irregular {motion}"
    else:
        what = motion
    freq = f"at {fmt(f_dom)} Hz"
    ratio = f_dom / f_mode if f_mode > 0 and np.isfinite(f_dom) else float("nan")
    if np.isfinite(ratio) and 0 < ratio < 0.95:
        k = int(round(1.0 / ratio))
        if k >= 2 and abs(1.0 / ratio - k) < 0.05 * k:
            freq += " (half the mode's)" if k == 2 else f" (1/{k} of the mode's)"
    lo, hi = sim.contact_force_range(discard)
    swing = fmt(sim.amplitude_about_mean(discard), 2)
    nut = fmt(1e6 * sim.nut_amplitude(discard), 2)
    verb = "settles into" if kind.startswith("period-") else "turns into"
    text = (f"The run {verb} {what} {freq}: screw angle +-{swing} rad about its mean, nut +-{nut} um, "
            f"contact force up to {fmt(hi)} N (steady {fmt(float(sim.drive.N0))} N)")
    if lo < 0:
        text += f", negative {fmt(100 * sim.flank_reversal_fraction(discard), 2)} % of the time"
    return text + "."


def short_answer(drive: Drive, an: ModalAnalysis, mech: Mechanism, fixes: tuple[Fix, ...],
                 sim: SimulationResult | None, sim_note: str, discard: float, damping: DampingDesign | None,
                 least: DampingDesign | None, required_margin: float, box_text: str) -> Answer:
    """Will it chatter, why, and what fixes it: the report's :class:`Answer`, a few short lines.

    Parameters
    ----------
    drive : Drive
        The design.
    an : ModalAnalysis
        The linear analysis about steady sliding.
    mech : Mechanism
        The mechanism at the design point.
    fixes : tuple of Fix
        Single changes that reach ``required_margin``, smallest first (three are quoted).
    sim : SimulationResult or None
        The stick-slip run, if any.
    sim_note : str
        Why there is no run, or how it ended.
    discard : float, [s]
        Transient left out of the run's numbers.
    damping : DampingDesign or None
        The largest-margin damper sizing.
    least : DampingDesign or None
        The least damping that reaches ``required_margin`` over the box.
    required_margin : float, [1/s]
        The decay margin asked of a fix.
    box_text : str
        The uncertainty box in words (:func:`describe_box`); not quoted in the answer
        (section 8 of the page gives it).

    Returns
    -------
    Answer
    """
    unstable = an.verdict == "unstable"
    if unstable:
        chatter = f"Yes: disturbances grow at {fmt(an.spectral_abscissa)} 1/s at {fmt(mech.frequency_hz)} Hz."
        if sim is not None and sim.success:
            chatter += " " + _run_text(sim, discard, mech.frequency_hz)
        elif sim_note:
            chatter += f" {sim_note}"
    elif an.verdict == "marginal":
        chatter = ("On the edge: the modes neither grow nor decay; anything the model leaves out can tip it "
                   "into chatter.")
    else:
        chatter = (f"No: every mode decays at {fmt(-an.spectral_abscissa)} 1/s or faster (small "
                   "disturbances; a linear verdict).")
    why = plain_mechanism(drive, an, mech)
    fix = []
    if an.verdict == "stable":
        fix.append("Nothing at the design.")
    if least is not None and unstable:
        fix.append(f"{_values(least)}: every mode decays at {fmt(required_margin)} 1/s over the box, at "
                   f"{damper_cost(least)}.")
    elif least is not None:
        fix.append(f"To keep every mode decaying at {fmt(required_margin)} 1/s over the whole box: "
                   f"{_values(least)}, at {damper_cost(least)}.")
    better = damping is not None and (least is None or damping.margin > least.margin * 1.01)
    if damping is not None and damping.margin > 0 and better:
        fix.append(f"Largest margin {fmt(damping.margin)} 1/s: {_values(damping)} "
                   f"({damper_cost(damping, short=True)}).")
    elif damping is not None and damping.margin <= 0:
        fix.append(f"No damping within the tuned bounds keeps the whole box stable: the best, "
                   f"{_values(damping)}, still lets modes grow at {fmt(-damping.margin)} 1/s somewhere in "
                   "it.")
    if unstable and fixes:
        moves = [f.change for f in fixes if f.factor > 0][:3]
        reverse = [f for f in fixes if f.factor < 0]
        text = ("; ".join(moves) + ("; or reverse the load" if reverse else "")
                if moves else "reverse the load relative to the motion")
        fix.append(f"Or, without dampers, for {fmt(required_margin)} 1/s: {text}.")
    return Answer(unstable, chatter, why, " ".join(fix))


def note_on_damping(design: DampingDesign) -> str:
    """What a damper sizing's result means: tuned bounds reached, infeasible, not converged, worse.

    Parameters
    ----------
    design : DampingDesign
        The result of :func:`leadscrew.design.optimize_damping`.

    Returns
    -------
    str
        The notes, "" when there is nothing to add.
    """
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
