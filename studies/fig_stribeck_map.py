"""Stribeck friction: stability of the Table 7.1 drive over motor speed and contact stiffness, by mechanism.

Beyond the chapter (the physics page, "Velocity-dependent friction"): the thread
friction coefficient falls from a breakaway value mu_s = 1.3 mu to mu = 0.218 with
Stribeck velocity v_s = 1e-2 m/s and rises again with a small viscous slope
mu_v = 0.05 s/m, typical magnitudes for a lubricated steel-on-bronze thread. With a
constant coefficient the default drive's stability does not depend on the motor speed
Omega; now it does. The map over (Omega, kc) shows two regions side by side:

* at low speed the negative slope mu'_ss < 0 of the Stribeck branch feeds energy into
  the motion: negative damping, unstable for every kc up to an Omega that barely
  depends on kc, a little below the speed at which mu'_ss changes sign (the physical
  damping c, cc has to be overcome);
* above it the chapter's mode coupling (flutter) band in kc, from kc ~ 5e5 N/m up,
  which the slope leaves almost unchanged (its onset moves with mu_ss only).

Where both act (low speed, large kc) the map shows mode coupling: the drive is unstable
there with mu'_ss = 0 too.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from leadscrew import Drive, get_model
from leadscrew.loci import unstable_intervals
from leadscrew.maps import MODE_COUPLING, NEGATIVE_SLOPE, stability_map

MU = 0.218
DRIVE = dict(mu=MU, mu_s=1.3 * MU, v_s=1e-2, mu_v=0.05)
OMEGA = (0.05, 100.0)  # [rad/s]
KC = (1e4, 1e8)  # [N/m]
KC_LOW = 1e5  # [N/m], below the mode coupling band


def main(out_dir: Path, *, full: bool = False) -> dict:
    drive = Drive(**DRIVE)
    n = 800 if full else 300
    model = get_model("threads", drive)
    result = stability_map(model, ("Omega", np.geomspace(*OMEGA, n)), ("kc", np.geomspace(*KC, n)))

    # the speed at which the slope mu'_ss changes sign, and the refined negative-slope boundary
    omega_zero_slope = brentq(lambda w: float(drive.replace(Omega=w).dmu_ss), 0.5, 50.0, xtol=1e-12)
    low = get_model("threads", drive.replace(kc=KC_LOW))
    slope_runs = unstable_intervals(low, "Omega", *OMEGA, log=True)
    omega_boundary = slope_runs[0][1]
    v_boundary = float(drive.replace(Omega=omega_boundary).v_ss)
    # mode coupling onset in kc at the default speed, with and without the Stribeck curve
    fast = get_model("threads", drive.replace(Omega=40.0))
    onset = unstable_intervals(fast, "kc", *KC, log=True)[0][0]
    onset_constant = unstable_intervals(get_model("threads", Drive(mu=MU)), "kc", *KC, log=True)[0][0]
    # the rule of the flag: a point of the low-speed region is stable once mu'_ss is zeroed
    point = get_model("threads", drive.replace(kc=KC_LOW, Omega=1.0))
    flips = (point.linearize().analyze().verdict, point.without_slope().linearize().analyze().verdict)

    h = result.plot(style="mechanism", title="Stribeck thread friction: threads model, Table 7.1")
    ax = h.axes.flat[0]
    line = ax.axvline(omega_zero_slope, color="k", ls="--", lw=1.2, label=r"$\mu'_{ss} = 0$")
    ax.legend(handles=[*ax.get_legend().legend_handles, line], loc="lower right", fontsize="small",
              framealpha=0.9)  # the map's own key has the stability boundary
    path = h.savefig(Path(out_dir) / "fig_stribeck_map.png")

    slope_fraction = float(result.has_mechanism(NEGATIVE_SLOPE).mean())
    coupling_fraction = float(result.has_mechanism(MODE_COUPLING).mean())
    print("Stribeck map (threads model, Table 7.1 drive, mu_s = 1.3 mu, v_s = 1e-2 m/s, mu_v = 0.05 s/m)")
    print(f"  v_ss at the default Omega = 40 rad/s: {float(Drive().v_ss):.4g} m/s (physics page: 0.208)")
    print(f"  mu'_ss changes sign at Omega = {omega_zero_slope:.4g} rad/s; negative-slope instability at "
          f"kc = {KC_LOW:g} N/m for Omega < {omega_boundary:.4g} rad/s (v_ss < {v_boundary:.3g} m/s)")
    print(f"  at kc = {KC_LOW:g} N/m, Omega = 1 rad/s: {flips[0]} with the slope, {flips[1]} with "
          "mu'_ss = 0 at the same mu_ss")
    print(f"  mode coupling onset at Omega = 40 rad/s: kc = {onset:.4g} N/m (constant mu = {MU}: "
          f"{onset_constant:.4g} N/m)")
    print(f"  grid fractions: negative slope {slope_fraction:.3f}, mode coupling {coupling_fraction:.3f}")
    print(f"  {result.shape[0]} x {result.shape[1]} map in {result.wall_s:.3g} s; wrote {path}")
    return {"omega_zero_slope": omega_zero_slope, "omega_negative_slope_boundary": omega_boundary,
            "v_ss_negative_slope_boundary": v_boundary, "verdict_with_and_without_slope": list(flips),
            "mode_coupling_onset_kc": onset, "mode_coupling_onset_kc_constant_mu": onset_constant,
            "negative_slope_fraction": slope_fraction, "mode_coupling_fraction": coupling_fraction,
            "mechanisms_drawn": sorted(int(f) for f in np.unique(result.mechanism) if f),
            "figure": str(path)}


if __name__ == "__main__":
    main(Path("out"))
