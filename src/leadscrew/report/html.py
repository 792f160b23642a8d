"""The design report as one self-contained HTML page.

:func:`render_html` lays out a :class:`~leadscrew.report.DesignReport` it is given and
embeds the PNG figures it is given (drawn by :mod:`leadscrew.plotting.report` when
omitted); it imports nothing of the analysis, and the command line it quotes comes
from the caller.

Figures are PNG images embedded as base64 ``data:`` URIs, the style sheet is inline and
there is no external resource of any kind, so the file opens offline in any browser.
Every image carries ``onload``/``onerror`` handlers that set ``data-loaded="1"`` (or
``"0"``) on it, so a headless browser can tell from the DOM whether each figure
rendered (the browser test relies on it).
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import __version__
from ..params import DESCRIPTIONS, UNITS
from ._format import fmt, load_direction

if TYPE_CHECKING:  # pragma: no cover
    from .results import DesignReport

__all__ = ["render_html"]

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 0;
       color: #1d2329; background: #f4f5f7; line-height: 1.45; }
main { max-width: 1120px; margin: 0 auto; padding: 24px 32px 48px; background: #fff; }
h1 { font-size: 1.7em; margin: 0.2em 0 0.1em; }
h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 2px solid #e1e4e8; padding-bottom: 4px; }
.subtitle { color: #57606a; margin-top: 0; }
.answer { border-radius: 8px; padding: 14px 20px; margin: 18px 0; border-left: 8px solid; }
.answer.bad { background: #fff1f0; border-color: #cf222e; }
.answer.good { background: #eefbf1; border-color: #1a7f37; }
.answer.edge { background: #fff8e5; border-color: #bf8700; }
.answer dt { font-weight: 700; margin-top: 8px; }
.answer dd { margin: 2px 0 6px 0; }
.verdict { font-weight: 700; text-transform: uppercase; }
.scroll { overflow-x: auto; max-width: 100%; -webkit-overflow-scrolling: touch; }
table { border-collapse: collapse; margin: 8px 0 12px; font-size: 0.92em; }
th, td { border: 1px solid #d0d7de; padding: 3px 9px; text-align: left; vertical-align: top; }
th { background: #f6f8fa; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.grow td { background: #fff1f0; }
.cols { display: flex; gap: 28px; flex-wrap: wrap; align-items: flex-start; }
.cols > div { min-width: 0; max-width: 100%; }
figure { margin: 12px 0 18px; }
figure img { max-width: 100%; height: auto; border: 1px solid #e1e4e8; cursor: zoom-in; }
figure.full { position: fixed; inset: 0; margin: 0; z-index: 10; overflow: auto; background: #fff;
              padding: 8px; }
figure.full img { max-width: none; cursor: zoom-out; }
figure.full figcaption { display: none; }
figcaption { font-size: 0.9em; color: #424a53; max-width: 1000px; }
.note { color: #57606a; font-size: 0.9em; }
.assumption { background: #fff8e5; border-left: 4px solid #bf8700; padding: 6px 12px; }
.pin { color: #cf222e; font-weight: 600; white-space: nowrap; }
h3 { font-size: 1.05em; margin-top: 1.4em; }
code { background: #f6f8fa; padding: 1px 4px; border-radius: 3px; overflow-wrap: anywhere; }
p, dd, figcaption { overflow-wrap: break-word; }
@media (max-width: 640px) { main { padding: 12px 12px 32px; } h1 { font-size: 1.35em; } }
footer { margin-top: 2.5em; font-size: 0.85em; color: #57606a; }
"""

# Marks broken images even if a load event fired before the handlers could run; a tap on a
# figure shows it full size (tap again to close); the page records its own width and the
# window's so that a headless browser can tell whether anything widens the page.
_SCRIPT = """
window.addEventListener("load", function () {
  document.querySelectorAll("img").forEach(function (img) {
    if (!img.dataset.loaded) { img.dataset.loaded = (img.complete && img.naturalWidth > 0) ? "1" : "0"; }
  });
  document.querySelectorAll("figure").forEach(function (fig) {
    fig.addEventListener("click", function () { fig.classList.toggle("full"); });
  });
  var wide = 0;
  document.querySelectorAll(".scroll").forEach(function (box) {
    if (box.scrollWidth > box.clientWidth) { wide += 1; }
  });
  document.body.dataset.pageWidth = String(document.documentElement.scrollWidth);
  document.body.dataset.windowWidth = String(window.innerWidth);
  document.body.dataset.scrollingTables = String(wide);
  document.body.dataset.imagesChecked = "1";
});
"""


def _data_uri(png: bytes) -> str:
    """PNG bytes as a ``data:image/png;base64,...`` URI."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _e(text: Any) -> str:
    return html.escape(str(text))


def _f(x: Any, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "&ndash;"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    return _e(fmt(float(x), digits))


def _unit(name: str) -> str:
    return "" if UNITS[name] == "-" else UNITS[name]


def _table(head: list[str], rows: list[list[str]], classes: list[str] | None = None) -> str:
    """A table inside a box that scrolls sideways on a narrow screen (the page never widens)."""
    out = ['<div class="scroll"><table><thead><tr>' + "".join(f"<th>{h}</th>" for h in head)
           + "</tr></thead><tbody>"]
    for i, row in enumerate(rows):
        cls = f' class="{classes[i]}"' if classes and classes[i] else ""
        out.append(f"<tr{cls}>" + "".join(row) + "</tr>")
    out.append("</tbody></table></div>")
    return "\n".join(out)


def _num(x: Any, digits: int = 4) -> str:
    return f'<td class="num">{_f(x, digits)}</td>'


def _txt(x: Any) -> str:
    return f"<td>{_e(x)}</td>"


def _figure(uri: str, alt: str, caption: str) -> str:
    return (f'<figure><img src="{uri}" alt="{_e(alt)}" onload="this.dataset.loaded=\'1\'" '
            f'onerror="this.dataset.loaded=\'0\'"><figcaption>{caption}</figcaption></figure>')


def _intervals(sw: Any) -> str:
    if not sw.unstable:
        return f"stable over the whole range of {sw.param}"
    unit = "" if sw.unit == "-" else f" {sw.unit}"
    first, last = sw.values[0], sw.values[-1]
    parts = []
    for lo, hi in sw.unstable:
        if lo == first and hi == last:
            parts.append("over the whole range")
        elif hi == last:
            parts.append(f"{sw.param} &gt; {_f(lo)}{unit} (to the end of the range)")
        elif lo == first:
            parts.append(f"{sw.param} &lt; {_f(hi)}{unit} (from the start of the range)")
        else:
            parts.append(f"{_f(lo)} &lt; {sw.param} &lt; {_f(hi)}{unit}")
    return "unstable for " + "; ".join(parts)


def _orbit_text(orbit: Any) -> str:
    """The limit cycle as a periodic orbit, in one sentence (or why there is none)."""
    if not orbit.success:
        return ("As a periodic orbit (shooting on y1' = 0, up to 8 returns per period): none found, "
                f"so the motion is not periodic to solver precision ({orbit.message}).")
    # the last stick_collapsed multipliers (smallest first out) are the directions a stick phase collapses:
    # zero up to rounding, not a measure of how strongly the cycle attracts
    k = orbit.stick_collapsed
    mults = ", ".join(f"{abs(m):.3g}" for m in orbit.multipliers[: orbit.multipliers.size - k])
    if k:
        mults += (f" and {k} of modulus ~0 (the stick phase collapses "
                  f"{'that direction' if k == 1 else 'those directions'})")
    state = ("stable: a disturbed cycle returns to it" if orbit.stable else
             "unstable: the motion only passes near it, one reason it need not be periodic")
    return (f"As a periodic orbit: period {_f(1e3 * orbit.period_s, 4)} ms ({_f(orbit.frequency_hz, 4)} Hz), "
            f"{len(orbit.sequence)} pieces ({', '.join(orbit.sequence)}), largest |y1| "
            f"{_f(orbit.amplitude_rad, 4)} rad; Floquet multipliers of modulus {mults}: {state} "
            f"(periodicity residual {orbit.residual:.1e}).")


def render_html(report: DesignReport, pngs: Mapping[str, bytes] | None = None, *,
                command: str | None = None) -> str:
    """The complete HTML page of a report.

    Parameters
    ----------
    report : DesignReport
        The report (:func:`leadscrew.report.design_report`).
    pngs : mapping of str to bytes, optional
        The figures as PNG images by name, as :func:`leadscrew.plotting.report.report_pngs`
        gives them ("loci", "map", "simulation" when the report has a run, "damping" when
        it has a damper sizing); drawn by it when omitted.
    command : str, optional
        The command that reproduces the report, quoted in the footer; none when omitted.

    Returns
    -------
    str
        One self-contained HTML document.
    """
    if pngs is None:
        from ..plotting.report import report_pngs

        pngs = report_pngs(report)
    d = report.drive
    an = report.analysis
    mech = report.mechanism
    ans = report.answer
    figs = {k: _data_uri(png) for k, png in pngs.items()}
    summary = report.summary()
    kind = {"unstable": "bad", "marginal": "edge"}.get(an.verdict, "good")
    out: list[str] = []
    w = out.append
    w("<!DOCTYPE html>")
    w('<html lang="en"><head><meta charset="utf-8">')
    w('<meta name="viewport" content="width=device-width, initial-scale=1">')
    w(f"<title>leadscrew design report: {_e(report.title)}</title>")
    w(f"<style>{_CSS}</style></head><body><main>")
    w("<h1>Will this lead screw drive chatter?</h1>")
    w(f'<p class="subtitle">Design report for the {_e(report.title)} model ("{_e(report.model)}"), '
      "Chapter 7 of Vahid-Araghi &amp; Golnaraghi, <em>Friction-Induced Vibration in Lead Screw Drives</em>. "
      "SI units throughout (lead angle in degrees). Tap or click a figure to see it full size.</p>")

    w(f'<section class="answer {kind}" id="answer"><dl>')
    w(f"<dt>Will it chatter?</dt><dd>{_e(ans.chatter)}</dd>")
    w(f"<dt>Why?</dt><dd>{_e(ans.why)}</dd>")
    w(f"<dt>What fixes it?</dt><dd>{_e(ans.fix)}</dd>")
    w("</dl></section>")

    # 1 the drive
    w('<h2 id="drive">1. The drive</h2><div class="cols"><div>')
    params = summary["parameters"]
    w(_table(["parameter", "value", "unit", "meaning"],
             [[f"<td><code>{_e(n)}</code></td>", _num(p["value"], 6), _txt(p["unit"]), _txt(p["description"])]
              for n, p in params.items()]))
    w("</div><div>")
    der = d.derived()
    lock = "yes" if d.self_locking else "no"
    rel = ">" if d.self_locking else "<="
    w(f"<p><strong>Self-locking: {lock}</strong> (mu = {_f(d.mu)} {_e(rel)} tan(lam) = {_f(d.tan_lam)}: "
      + ("the load alone cannot back-drive the screw" if d.self_locking
         else "the load can back-drive the screw")
      + f").<br><strong>Load direction:</strong> s = sgn(R Omega) = {d.s:+.0f}, {_e(load_direction(d))}.</p>")
    meanings = {"xi0": ("xi0, eq. (7.3)", "-"), "kbar_c": ("kbar_c = rm^2 sin^2(lam) kc, (7.14)", "N m/rad"),
                "cbar_c": ("cbar_c = rm^2 sin^2(lam) cc, (7.15)", "N m s/rad"),
                "mbar": ("mbar = rm^2 tan^2(lam) m, (7.16)", "kg m^2"),
                "G0": ("G0 = I - xi0 tan(lam) m rm^2, (7.23)", "kg m^2"),
                "N0": ("contact force at steady sliding N0", "N"),
                "u10": ("screw-angle offset u10, (7.2)", "rad"),
                "delta0": ("thread compression N0 / kc", "m"), "u20": ("support offset u20 = R / k1", "m")}
    rows = []
    for k, (label, unit) in meanings.items():
        if k == "delta0" and "kc" not in params or k == "u20" and "k1" not in params:
            continue
        rows.append([_txt(label), _num(der[k]), _txt(unit)])
    w(_table(["derived quantity", "value", "unit"], rows))
    w("</div></div>")

    # 2 steady sliding
    w('<h2 id="steady">2. Steady sliding: verdict and margins</h2>')
    w(f'<p>Steady sliding is <span class="verdict">{_e(an.verdict)}</span> (exact Routh-Hurwitz test on the '
      f"characteristic polynomial). Spectral abscissa (largest real part) {_f(an.spectral_abscissa)} 1/s"
      + (": the growth rate of the unstable mode." if an.verdict == "unstable" else
         ": every mode decays at least this fast." if an.verdict == "stable" else ".") + "</p>")
    modes = report.modes()
    und = {r["mode"]: r for r in summary["undamped_modes"]}
    w(_table(["mode", "Re &lambda; [1/s]", "Im &lambda; [1/s]", "damped frequency [Hz]",
              "natural frequency [Hz]", "damping ratio", "undamped model [Hz]", "state"],
             [[_num(r["mode"]), _num(r["eigenvalue"][0]), _num(r["eigenvalue"][1]), _num(r["frequency_hz"]),
               _num(r["natural_frequency_hz"]), _num(r["damping_ratio"], 3),
               _num(und[r["mode"]]["natural_frequency_hz"] if r["mode"] in und else None),
               _txt("growing" if r["growing"] else "decaying")] for r in modes],
             ["grow" if r["growing"] else "" for r in modes]))
    w('<p class="note">The undamped column is the same model with c, cc and c1 set to zero: its '
      f"steady sliding is {_e(report.undamped.verdict)}.</p>")

    # 3 mechanism
    w('<h2 id="mechanism">3. The mechanism</h2>')
    w(f"<p>{_e(mech.explanation)}</p>")
    if mech.names:
        w("<p>Classification of the stability map at the design point: "
          + "; ".join(_e(n) for n in mech.names) + ".</p>")
    crit_rows = []
    order = list(_CRITERIA)  # rows in the order of the glossary, quantities it does not know last
    for k, v in sorted(mech.criteria.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else 99):
        if k == "undamped_verdict":
            continue
        if isinstance(v, list):
            val = ", ".join(_f(x) for x in v)
        else:
            val = _f(v)
        crit_rows.append([f"<td><code>{_e(k)}</code></td>", f'<td class="num">{val}</td>',
                          _txt(_CRITERIA.get(k, ""))])
    w(_table(["quantity", "value", "meaning"], crit_rows))

    # 4 loci
    stiff = report.stiffness
    w(f'<h2 id="loci">4. Eigenvalue loci in {_e(stiff)} and mu</h2>')
    sweeps = (report.stiffness_sweep, report.mu_sweep)
    keys = ["One colour per mode (numbered as in the table of section 2)", "dotted red line: the design"]
    if any(len(sw.boundaries) for sw in sweeps):
        keys.append("dashed black lines: the stability boundaries")
    if any(sw.unstable for sw in sweeps):
        keys.append("grey: unstable ranges")
    if any(len(sw.coalescence) for sw in sweeps):
        keys.append("circles: coalescence points, where two eigenvalues meet")
    w(_figure(figs["loci"], "eigenvalue loci",
              f"Real parts and frequencies of the eigenvalues as {_e(stiff)} varies over a factor 100 either "
              f"way (left) and mu from 0 to {_f(report.mu_sweep.values[-1], 3)} (right), the other "
              "parameters "
              f"at the design. {'; '.join(keys)}. Along {_e(stiff)}: {_intervals(report.stiffness_sweep)}. "
              f"Along mu: {_intervals(report.mu_sweep)}."))

    # 5 map
    m = report.stability_map
    w('<h2 id="map">5. Stability map around the design</h2>')
    w(_figure(figs["map"], "stability map",
              f"Stability of steady sliding over {_e(m.x_name)} and mu ({m.shape[1]} x "
              f"{m.shape[0]} points); hatched: unstable, by mechanism; solid line: the exact stability "
              f"boundary; dashed: mu = tan(lam) (self-locking above); star: the design. "
              f"{100 * m.unstable_fraction:.3g} % of the map is unstable."))

    # 6 boundaries
    w('<h2 id="boundaries">6. Distance to the nearest stability boundary</h2>')
    state = "stable" if an.verdict == "stable" else "not stable"
    w(f"<p>How far each parameter alone can move (the others fixed) before the verdict changes; the design "
      f"is {state}, so crossing the nearest boundary makes it "
      f"{'unstable' if an.verdict == 'stable' else 'stable'}. Factors are value / nominal; "
      "&ndash; means no boundary within a factor 10<sup>4</sup> (or, for mu, below cot(lam)).</p>")
    rows = []
    for b in report.boundaries:
        near = b.nearest()
        rows.append([f"<td><code>{_e(b.param)}</code></td>", _txt(DESCRIPTIONS[b.param]),
                     f'<td class="num">{_f(b.nominal)} {_e(_unit(b.param))}</td>',
                     _num(b.lower), _num(b.lower_factor, 3), _num(b.upper), _num(b.upper_factor, 3),
                     _txt(near[0] if near else "none")])
    w(_table(["parameter", "meaning", "nominal", "boundary below", "factor", "boundary above", "factor",
              "nearest"], rows))
    target = report.required_margin
    w(f"<h3>One change that restores stability with a margin of {_f(target)} 1/s</h3>")
    w("<p>A change quoted at the boundary above leaves zero margin: there the growth rate is zero and the "
      f"smallest disturbance or drift takes the drive back. Each change below makes every mode decay at "
      f"{_f(target)} 1/s or faster at the design (the other parameters fixed), which includes the lead angle "
      "(a lead that is not self-locking, tan(lam) &gt; mu, cannot flutter), the direction of the load "
      "relative to the motion and the speed (it matters only with velocity-dependent friction; with constant "
      "friction no speed reaches the margin). Smallest moves first.</p>")
    if report.fixes:
        w(_table(["change", "parameter", "nominal", "new value", "factor", "decay margin [1/s]"],
                 [[_txt(f.change), f"<td><code>{_e(f.param)}</code></td>",
                   f'<td class="num">{_f(f.nominal)} {_e(_unit(f.param))}</td>',
                   f'<td class="num">{_f(f.value)} {_e(_unit(f.param))}</td>', _num(f.factor, 3),
                   _num(f.margin)] for f in report.fixes]))
    else:
        w("<p>No single change within a factor 10<sup>4</sup> reaches it.</p>")

    # 7 stick-slip
    w('<h2 id="simulation">7. Stick-slip vibration</h2>')
    if report.simulation is not None:
        sim = report.simulation
        dsc = report.discard
        w(f"<p>Nonlinear hybrid simulation (slip and stick modes, Sect. 7.4) from the chapter's initial "
          f"condition (screw-rate deviation -Omega/2), {_f(sim.t[-1], 3)} s, the first {dsc:g} s "
          f"discarded. Simulator: {_e(report.simulation_note.rstrip('.'))}.</p>")
        reg = sim.regularity(dsc)
        lo, hi = sim.contact_force_range(dsc)
        f_dom = sim.dominant_frequency(dsc)
        w(_table(["quantity", "value"], [
            [_txt("motion (from the maxima of y1 at y1' = 0)"),
             _txt(f"{reg['regularity']}, {reg['distinct_maxima']} distinct maxima of {reg['maxima']}")],
            [_txt("amplitude about the mean, largest |y1 - mean y1| [rad]"),
             _num(sim.amplitude_about_mean(dsc))],
            [_txt("largest |y1| (includes the mean offset) [rad]"), _num(sim.amplitude(dsc))],
            [_txt("averaged amplitude of y1 (Fig. 7.15) [rad]"), _num(sim.mean_amplitude(dsc))],
            [_txt("nut amplitude about its mean motion [um]"), _num(1e6 * sim.nut_amplitude(dsc))],
            [_txt("contact force N, smallest .. largest [N]"),
             f'<td class="num">{_f(lo)} .. {_f(hi)}</td>'],
            [_txt("steady contact force N0 [N]"), _num(float(d.N0))],
            [_txt("fraction of time with N < 0 (other flank) [-]"),
             _num(sim.flank_reversal_fraction(dsc), 3)],
            [_txt("dominant frequency [Hz]"), _num(f_dom)],
            [_txt("frequency of the growing linear mode [Hz]"), _num(mech.frequency_hz)],
            [_txt("fraction of time stuck [-]"), _num(sim.stick_fraction(dsc), 3)],
            [_txt("mode switches"), _num(len(sim.events))],
        ]))
        w(f"<p>{_e(_regularity_text(reg, f_dom, mech.frequency_hz))}</p>")
        if report.orbit is not None:
            w(f"<p>{_e(_orbit_text(report.orbit))}</p>")
        if lo < 0:
            w(f'<p class="assumption"><strong>The contact force reverses.</strong> N swings from {_f(lo)} to '
              f"{_f(hi)} N about its steady {_f(float(d.N0))} N and is negative "
              f"{_f(100 * sim.flank_reversal_fraction(dsc), 2)} % of the time: the nut then bears on the "
              "other "
              "flank of the thread. The models assume a bilateral contact without backlash (docs: physics, "
              "'Assumptions and where the models stop being valid'); a nut with backlash would lift off "
              "and hit the other flank instead, which they do not describe, so the numbers of this run are "
              "those of a preloaded, backlash-free nut.</p>")
        w(_figure(figs["simulation"], "stick-slip phase portrait",
                  "Left: phase portrait of the screw-angle deviation y1 (rad) and its rate after the "
                  "discarded "
                  "transient; stick segments lie on the line y1' = -Omega. Right: amplitude spectrum of y1, "
                  "the dominant frequency and the growing linear mode marked."))
        w(_figure(figs["contact"], "contact force",
                  "The last 50 ms of the run: the contact force N(t) (top) with its steady value N0 and "
                  "the part below zero (the other flank) shaded, and the screw-angle deviation y1(t) with "
                  "its mean (bottom)."))
    else:
        w(f"<p>{_e(report.simulation_note)}</p>")

    # 8 damping
    w('<h2 id="damping">8. Recommended damping</h2>')
    dd = report.damping
    if dd is not None:
        least = report.least_damping
        target = report.required_margin
        w("<p>Damping chosen over the uncertainty box: <strong>" + _e(report.box_text) + "</strong>. "
          + (f"The least damping that makes every mode decay at {_f(target)} 1/s or faster everywhere in "
             "the box (min-damping objective, weighted by what each damper costs in steady sliding) "
             "comes first, the damping with the largest worst-case decay margin beside it. "
             if least is not None else
             f"No damping within the tuned bounds reaches a worst-case decay margin of {_f(target)} 1/s, so "
             "only the damping with the largest margin is given. ")
          + "Every margin is verified by a dense eigenvalue scan of the box, not only claimed by the "
          f"optimizer. Status: {_e(dd.status)}.</p>")
        designs = ([("least damping for " + fmt(target) + " 1/s", least)] if least is not None else [])
        designs.append(("largest margin", dd))
        head = ["", "nominal"] + [_e(n) for n, _ in designs] + ["allowed range", "unit"]
        rows = []
        for k in dd.damping:
            cells = [f"<td><code>{_e(k)}</code></td>", _num(dd.nominal_damping[k])]
            for _, des in designs:
                pin = des.at_bound.get(k)
                cells.append(f'<td class="num"><strong>{_f(des.damping[k])}</strong>'
                             + (f' <span class="pin">({pin} bound)</span>' if pin else "") + "</td>")
            bounds = f"{dd.tune_bounds[k][0]:g} .. {dd.tune_bounds[k][1]:g}"
            rows.append(cells + [_txt(bounds), _txt(UNITS[k])])
        nominal_drag = float(dd.nominal_damping.get("c", 0.0)) * float(d.Omega)

        def row(label, nominal, values, unit, digits=4):
            return ([_txt(label), _num(nominal, digits)] + [_num(v, digits) for v in values]
                    + [_txt(""), _txt(unit)])

        def margin_cell(alpha: float) -> str:  # a negative margin is a growth rate: say so
            grow = f'<br><span class="pin">modes grow at {_f(-alpha)} 1/s</span>' if alpha < 0 else ""
            return f'<td class="num">{_f(alpha)}{grow}</td>'

        rows.append([_txt("worst-case decay margin alpha"), margin_cell(dd.nominal_margin)]
                    + [margin_cell(x.margin) for _, x in designs] + [_txt(""), _txt("1/s")])
        def certified_cell(design) -> str:  # the proof over the whole box, or where it fails
            cert = design.certificate
            if cert is None:
                return _txt("not certified")
            if cert.margin_lower is None:
                where = ", ".join(f"{k} = {_f(v)}" for k, v in (cert.worst_point or {}).items())
                return _txt(f"{cert.verdict}: worst {_f(cert.margin_upper)} 1/s at {where}")
            return _txt(f"certified: {_f(cert.margin_lower)} .. {_f(cert.margin_upper)}")

        rows.append([_txt("certified margin bracket (proof over the box)"), _txt("")]
                    + [certified_cell(x) for _, x in designs] + [_txt(""), _txt("1/s")])
        rows.append(row("smallest damping ratio over the box", dd.nominal_scan.damping_ratio,
                        [x.damping_ratio for _, x in designs], "-", 3))
        rows.append(row("steady drag torque c Omega", nominal_drag,
                        [x.steady_drag.get("c", 0.0) for _, x in designs], "N m"))
        rows.append(row("steady power dissipated", nominal_drag * float(d.Omega),
                        [sum(x.steady_power.values()) for _, x in designs], "W"))
        rows.append(row("coupling wind-up |u10| (7.2)", dd.nominal_wind_up, [x.wind_up for _, x in designs],
                        "rad"))
        w(_table(head, rows))
        pinned = sorted({k for _, x in designs for k in x.at_bound})
        if pinned:
            w(f'<p class="assumption"><strong>{_e(", ".join(pinned))} on '
              f"{'its' if len(pinned) == 1 else 'their'} bound.</strong> The optimizer wanted more; the "
              "design is only as good as that bound is real (widen it with <code>--tune</code> if the "
              "hardware allows).</p>")
        w('<p class="note">Costs in steady sliding at Omega = ' + _f(abs(float(d.Omega))) + " rad/s: c "
                                                                                            "damps the "
          "screw's rotation against the frame, a drag torque c Omega and a power c Omega<sup>2</sup> that "
          "the "
          "motor supplies and the dampers turn into heat, and a steady twist of the coupling (the screw "
          "lags the "
          "motor by u10). cc damps the rate of thread compression and c1 the axial velocity of the supports: "
          "both are zero in steady sliding, so they cost no drag and dissipate only while the drive vibrates."
          "</p>")
        worst = ", ".join(f"{k} = {v:.4g}" for k, v in dd.worst_case.items())
        w(f"<p>Worst case of the largest-margin design: {_e(worst)}. {_e(report.damping_note)}</p>")
        lead = (f"the least damping for {fmt(target)} 1/s" if least is not None
                else "the largest-margin damping")
        w(_figure(figs["damping"], "damper sizing",
                  "Worst-case decay margin alpha over the uncertainty box for the nominal damping (left) "
                  f"and {lead} "
                  "(right), both on one colour scale (red: modes grow, blue: they decay); thin lines are "
                  "contours of "
                  "alpha, the thick black line is alpha = 0 where a panel crosses it, and the star marks the "
                  "worst point of the box for that design."))

    w("<footer>")
    total = sum(report.timings.values())
    w(f"<p>leadscrew {_e(__version__)}; the analysis took {total:.1f} s. Every number of this page is in "
      "<code>summary.json</code> beside it."
      + (f" Reproduce with <code>{_e(command)}</code>." if command else "") + "</p>")
    w("</footer></main>")
    w(f"<script>{_SCRIPT}</script>")
    w("</body></html>")
    return "\n".join(out) + "\n"


_CRITERIA = {
    "D1": "Routh-Hurwitz D1 = a4 (7.30 / 7.38); D1 <= 0 is the kinematic constraint (7.48)",
    "D2": "D2 = a3 (7.31 / 7.39)",
    "D3": "D3 = a2 (7.32 / 7.40)",
    "D4": "D4 (7.33 / 7.41) must be > 0",
    "D5": "D5 (7.34 / 7.42) must be > 0; D5 = 0 is the initial instability boundary (7.36 / 7.49)",
    "undamped_flutter_kc": "kc range [N/m] in which the undamped thread model flutters (7.25)",
    "undamped_a2": "a2 of the undamped frequency equation; a2 > 0 is (7.21)",
    "undamped_discriminant": "a2^2 - 4 a0 a4; < 0 is undamped flutter (7.22)",
    "undamped_natural_frequencies_hz": "natural frequencies of the undamped model [Hz]",
}


def _regularity_text(reg: dict[str, Any], f_dom: float, f_mode: float) -> str:
    """What the Poincare maxima and the spectrum say about the motion, in words."""
    kind = reg["regularity"]
    if kind == "irregular":
        text = (f"The motion is not periodic: its {reg['maxima']} maxima of y1 take {reg['distinct_maxima']} "
                "distinct values and no period of up to 8 oscillations repeats them (quasi-periodic or "
                "chaotic stick-slip, or a transient longer than the run).")
    elif kind.startswith("period-"):
        k = reg["period"]
        text = ("The motion is periodic: every maximum of y1 repeats the one before (period-1)." if k == 1
                else
                f"The motion is {kind}: the maxima of y1 take {k} values and repeat every {k} oscillations, "
                "so "
                f"the motion's period is {k} oscillations long.")
    else:
        text = f"The motion's maxima: {kind}."
    if np.isfinite(f_dom) and np.isfinite(f_mode) and f_mode > 0:
        r = f_mode / f_dom
        k = int(round(r))
        if k >= 2 and abs(r - k) < 0.05 * k:
            text += (f" The dominant frequency {fmt(f_dom, 4)} Hz is 1/{k} of the growing mode's "
                     f"{fmt(f_mode, 4)} "
                     f"Hz: a subharmonic. The mode still vibrates near its own frequency, but sticking and "
                     "the contact-force reversals vary from one oscillation to the next, so the motion "
                     "repeats "
                     f"(or nearly repeats) only every {k} oscillations, and that longer cycle carries the "
                     "largest peak of the spectrum.")
        elif abs(r - 1) < 0.05:
            text += f" The dominant frequency {fmt(f_dom, 4)} Hz is the growing mode's ({fmt(f_mode, 4)} Hz)."
        else:
            text += (f" The dominant frequency {fmt(f_dom, 4)} Hz differs from the growing mode's "
                     f"{fmt(f_mode, 4)} Hz: the nonlinear motion is not that of the linear mode.")
    return text


#: Names of 0.1 that moved to :mod:`leadscrew.plotting.report`, for one release.
_MOVED = {"report_figures": "leadscrew.plotting.report.report_figures",
          "png_data_uri": "leadscrew.plotting.report.figure_png"}


def __getattr__(name: str) -> Any:
    """The 0.1 names ``report_figures`` and ``png_data_uri``, for one release, with a warning."""
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import warnings

    from ..plotting import report as plots

    warnings.warn(f"leadscrew.report.html.{name} is deprecated and will be removed in 0.3: use "
                  f"{_MOVED[name]}", DeprecationWarning, stacklevel=2)
    if name == "png_data_uri":
        return lambda fig, *, dpi=100: _data_uri(plots.figure_png(fig, dpi=dpi))
    return lambda report: {k: h.figure for k, h in plots.report_figures(report).items()}
