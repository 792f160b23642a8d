"""Prove that a damped drive is stable over a whole box of mu and kc, and bracket its margin.

The design report recommends damping for the default drive over its default box (mu
within +-30 %, kc within a factor 3). Its dense scan samples the box; a certificate
proves every point of it, or finds a witness. Then a box that straddles the flutter
boundary of a drive with less contact damping: violated, with a witness whose
eigenvalues confirm it, and the subdivision over the stability map.
"""

import numpy as np

import leadscrew
from leadscrew.certify import certified_margin, certify, check_certificate
from leadscrew.design import optimize_damping
from leadscrew.plotting import save_figure
from leadscrew.report import default_tuning, default_uncertainty

model = leadscrew.CompliantThreads(leadscrew.Drive())
box = default_uncertainty(model)  # {"mu": (lo, hi, False), "kc": (lo, hi, True)}
damping = optimize_damping(model, default_tuning(model), box).damping
design = leadscrew.CompliantThreads(model.drive.replace(**damping))
print("recommended damping:", {k: round(v, 4) for k, v in damping.items()})

cert = certify(design, box)
print(f"stability over the box: {cert.verdict} ({cert.boxes} boxes, {cert.wall_s:.2f} s)")
margin = certified_margin(design, box)
print(f"worst-case decay rate in [{margin.margin_lower:.3f}, {margin.margin_upper:.3f}] 1/s, "
      f"upper bound at mu = {margin.worst_point['mu']:.4g}, kc = {margin.worst_point['kc']:.4g} N/m")
margin.save("certificate.json")
print("re-checked from the file:", check_certificate("certificate.json").verdict)

soft = leadscrew.CompliantThreads(leadscrew.Drive(cc=1000.0))  # [N s/m]
straddle = {"mu": (0.09, 0.13), "kc": (5e5, 5e6, True)}
flutter = certify(soft, straddle, max_boxes=400, exhaustive=True)
w = flutter.witness
ev = np.linalg.eigvals(leadscrew.CompliantThreads(soft.drive.replace(**w)).state_matrix())
print(f"{flutter.verdict}: witness mu = {w['mu']:.4g}, kc = {w['kc']:.4g} N/m, "
      f"max Re(lambda) = {ev.real.max():.3g} 1/s (NumPy)")
print(f"undecided at the limit of {flutter.boxes} boxes: {100 * flutter.undecided_fraction:.2g} % "
      "of the box, along the boundary")

save_figure(flutter.plot().figure, "certify.png", dpi=90)
