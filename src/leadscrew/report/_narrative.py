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

from ..mechanisms import KINEMATIC_CONSTRAINT, MODE_COUPLING, NEGATIVE_SQUARED_FREQUENCY
from ..params import UNITS
from ._format import fmt
from .results import Answer, BoundaryDistance, Mechanism, mode_rows

if TYPE_CHECKING:  # pragma: no cover
    from ..design import DampingDesign, UncertaintyBox
    from ..linear import ModalAnalysis
    from ..models import LeadScrewModel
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
    if not parts:
        parts.append(f"Unstable: {grow}.")
    return " ".join(parts)


def short_answer(an: ModalAnalysis, mech: Mechanism, boundaries: tuple[BoundaryDistance, ...],
                 sim: SimulationResult | None, sim_note: str, discard: float, damping: DampingDesign | None,
                 damping_note: str, box_text: str) -> Answer:
    """Will it chatter, why, and what fixes it: the report's :class:`Answer`.

    Parameters
    ----------
    an : ModalAnalysis
        The linear analysis about steady sliding.
    mech : Mechanism
        The mechanism at the design point (its explanation is the answer's "why").
    boundaries : tuple of BoundaryDistance
        The nearest boundaries; the four smallest moves are quoted.
    sim : SimulationResult or None
        The stick-slip run, if any.
    sim_note : str
        Why there is no run, or how it ended.
    discard : float, [s]
        Transient left out of the run's numbers.
    damping : DampingDesign or None
        The damper sizing.
    damping_note : str
        Its note (:func:`note_on_damping`).
    box_text : str
        The uncertainty box in words (:func:`describe_box`).

    Returns
    -------
    Answer
    """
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
