"""The eigenvalues of the compliant-thread model as the contact stiffness kc varies.

kc enters the characteristic polynomial affinely, a0(s) + kc a1(s), so the eigenvalue
locus in kc is the root locus of the loop L(s) = a1(s) / a0(s) under the gain kc, and
the Nyquist plot of L crosses the negative real axis at -1 / kc* for each stability
boundary kc*. The drive is the one of Fig. 7.9 (m = 1 kg, c = 4e-4 N m s/rad,
cc = 100 N s/m), whose unstable range the chapter gives as 2.1e5 .. 6.6e5 N/m.
"""

import numpy as np

import leadscrew
from leadscrew.loci import eigenvalue_loci, unstable_intervals
from leadscrew.locus import parameter_loop
from leadscrew.plotting import new_axes, save_figure

model = leadscrew.CompliantThreads(leadscrew.Drive(m=1.0, c=4e-4, cc=100.0, kc=1e5))

# Exact boundaries from the loop: the negative-real-axis crossings of L(i w).
loop = parameter_loop(model, "kc")
crossings = loop.crossings()
for kc_star, f in zip(crossings.p_star, crossings.frequency_hz, strict=True):
    print(f"Nyquist crossing: kc* = {kc_star:.4g} N/m, eigenvalues +-i 2 pi {f:.1f} Hz")

# The same boundaries from the exact verdict on a grid, bisected.
for lo, hi in unstable_intervals(model, "kc", 1e4, 1e7, log=True):
    print(f"unstable for {lo:.4g} < kc < {hi:.4g} N/m")

# Tracked eigenvalue branches over the range, for plotting against kc.
result = eigenvalue_loci(model, "kc", np.geomspace(1e4, 1e7, 300))
print("max real part over the sweep:", f"{result.spectral_abscissa.max():.1f} 1/s")

fig, axes = new_axes(ncols=2, figsize=(10, 4.2))
ax_locus, ax_nyq = axes.flat
loop.plot_locus(ax=ax_locus)
loop.plot_nyquist(ax=ax_nyq)
save_figure(fig, "root_locus.png", dpi=90)
