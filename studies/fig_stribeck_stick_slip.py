"""Stribeck friction: a stick-slip cycle driven by the negative slope, with the friction curve it runs on.

Beyond the chapter (the physics page, "Velocity-dependent friction"): the Stribeck
curve of ``fig_stribeck_map`` (mu_s = 1.3 mu, v_s = 1e-2 m/s, mu_v = 0.05 s/m) on the
Table 7.1 drive with kc = 1e5 N/m, below the mode-coupling band, at Omega = 4 rad/s,
in the negative-slope region of that map (v_ss = 2.08e-2 m/s, where mu(v) still
falls). With mu'_ss held at zero the drive is stable; with the slope, steady sliding
is unstable and the motion grows into a stick-slip cycle: the screw sticks (y1' =
-Omega), breaks away at mu_s |N| and slips along the falling branch of mu(v) up to a
few times v_ss before it sticks again. The slip modes are not affine in the state
here, so the run is on IDAS with the model's own residual (mu(v) inside).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fig_stribeck_map import DRIVE, KC_LOW
from leadscrew import Drive, get_model
from leadscrew.plotting import new_axes, save_figure
from leadscrew.simulation import simulate

OMEGA = 4.0  # [rad/s], in the negative-slope region of fig_stribeck_map (Omega < 4.556 at kc = 1e5)
T_END, DISCARD = 1.0, 0.5  # [s]
V_AXIS = (1e-4, 1.0)  # [m/s], speeds drawn (slip starts from rest: speeds far below are its first samples)


def stribeck_model():
    """The threads model of the study's drive (book friction law)."""
    return get_model("threads", Drive(**DRIVE, kc=KC_LOW, Omega=OMEGA))


def main(out_dir: Path, *, full: bool = False) -> dict:
    model = stribeck_model()
    d = model.drive
    lam = model.linearize().eigenvalues
    reference = get_model("threads", d.without_slope()).linearize().eigenvalues
    res = simulate(model, t_end=T_END)
    summary = res.summary(DISCARD)
    keep = res.t >= DISCARD
    speed = np.abs(res.v @ np.asarray(model.sliding_row()))  # sliding speed along the thread [m/s]
    slipping = keep & (res.mode != 0)
    drawn = slipping & (speed >= V_AXIS[0])

    fig, axes = new_axes(ncols=2, figsize=(11.0, 4.5))
    phase, curve = axes.flat
    ph = res.plot("phase", phase, discard=DISCARD, label=f"trajectory, t = {DISCARD:g}..{T_END:g} s",
                  title=f"Stick-slip at Omega = {OMEGA:g} rad/s, kc = {KC_LOW:g} N/m")
    ph.lines[-1].set_label(r"stick: $y_1' = -\Omega$")
    phase.legend(loc="upper right", fontsize="small")
    v = np.geomspace(*V_AXIS, 400)
    curve.semilogx(v, d.mu_at(v), color="k", lw=1.2, label=r"$\mu(v)$")
    curve.plot(speed[drawn], d.mu_at(speed[drawn]), ".", color="tab:orange", ms=2,
               label="speeds visited in slip")
    curve.axvline(float(d.v_ss), color="tab:blue", ls="--", lw=1.0,
                  label=rf"$v_{{ss}}$ = {float(d.v_ss):.3g} m/s")
    curve.axhline(d.mu_s, color="0.5", ls=":", lw=1.0, label=rf"$\mu_s$ = {d.mu_s:.3g} (holding limit)")
    curve.plot([float(d.v_ss)], [float(d.mu_ss)], "o", color="tab:blue",
               label=rf"$\mu_{{ss}}$ = {float(d.mu_ss):.4g}, $\mu'_{{ss}}$ = {float(d.dmu_ss):.3g} s/m")
    curve.set_xlabel("sliding speed v [m/s]")
    curve.set_ylabel(r"friction coefficient $\mu$ [-]")
    curve.set_title("Stribeck curve of fig_stribeck_map")
    curve.set_xlim(*V_AXIS)
    curve.legend(loc="lower left", fontsize="small")
    path = save_figure(fig, Path(out_dir) / "fig_stribeck_stick_slip.png")

    out = {
        "omega": OMEGA, "v_ss": float(d.v_ss), "mu_ss": float(d.mu_ss), "dmu_ss": float(d.dmu_ss),
        "max_real_eigenvalue": float(lam.real.max()),
        "max_real_eigenvalue_without_slope": float(reference.real.max()),
        "backend": res.backend, "success": res.success,
        **{k: summary[k] for k in ("dominant_frequency_hz", "amplitude_rad", "stick_fraction", "n_events",
                                   "wall_s")},
        "poincare_values": sorted(set(np.round(summary["poincare"], 5).tolist())),
        "max_slip_speed": float(speed[slipping].max()),
        "figure": str(path),
    }
    print(f"Stribeck stick-slip (threads model, kc = {KC_LOW:g} N/m, Omega = {OMEGA:g} rad/s, "
          f"v_ss = {out['v_ss']:.4g} m/s, mu'_ss = {out['dmu_ss']:.3g} s/m)")
    print(f"  linear: max Re(lambda) = {out['max_real_eigenvalue']:.4g} /s with the slope, "
          f"{out['max_real_eigenvalue_without_slope']:.4g} /s with mu'_ss = 0 (the chapter's rules: stable)")
    print(f"  nonlinear ({res.backend}): {res.message}; {out['dominant_frequency_hz']:.4g} Hz, "
          f"max |y1| {out['amplitude_rad']:.4g} rad, stuck {100 * out['stick_fraction']:.1f} % of "
          f"t >= {DISCARD:g} s, slip speeds up to {out['max_slip_speed']:.3g} m/s, "
          f"Poincare values {out['poincare_values']}; wall {out['wall_s']:.3g} s; wrote {path}")
    return out


if __name__ == "__main__":
    main(Path("out"))
