"""Size the dampers of the default drive for stability over a range of mu and kc.

The default drive (Table 7.1, m = 5 kg, kc = 2e7 N/m) flutters. The friction
coefficient and the contact stiffness are uncertain: mu in 0.15 .. 0.3 and kc in
1e5 .. 1e7 N/m (log-scanned). We choose the screw-support damping c and the contact
damping cc within bounds, first for the largest worst-case decay margin, then for the
least damping that still guarantees a decay rate of 20 1/s.
"""

import leadscrew
from leadscrew.design import optimize_damping
from leadscrew.plotting import save_figure

model = leadscrew.CompliantThreads(leadscrew.Drive())
tune = {"c": (0.0, 0.05), "cc": (0.0, 5000.0)}  # [N m s/rad], [N s/m]
uncertain = {"mu": (0.15, 0.3), "kc": (1e5, 1e7, True)}  # [-], [N/m] on a log axis

best = optimize_damping(model, tune, uncertain)
print(best.message)
print(f"nominal damping {best.nominal_damping}:")
print(f"  worst-case margin {best.nominal_margin:.1f} 1/s")
c, cc = best.damping["c"], best.damping["cc"]
print(f"max-margin damping c = {c:.4g} N m s/rad, cc = {cc:.4g} N s/m:")
print(f"  worst-case margin {best.margin:.1f} 1/s at mu = {best.worst_case['mu']:.3g}, "
      f"kc = {best.worst_case['kc']:.3g} N/m")

# An independent check: the eigenvalues of the recommended drive at the worst point.
worst_drive = best.drive.replace(**best.worst_case)
worst = leadscrew.CompliantThreads(worst_drive).linearize().analyze()
print(f"  check: spectral abscissa there {worst.spectral_abscissa:.1f} 1/s "
      f"({worst.verdict})")

cheap = optimize_damping(model, tune, uncertain, objective="min-damping",
                         min_margin=20.0)  # [1/s]
c, cc = cheap.damping["c"], cheap.damping["cc"]
print(f"least damping for a margin of 20 1/s: c = {c:.4g} N m s/rad, "
      f"cc = {cc:.4g} N s/m")
print(f"  verified margin {cheap.margin:.1f} 1/s ({cheap.status})")

save_figure(best.plot().figure, "damper_sizing.png", dpi=90)
