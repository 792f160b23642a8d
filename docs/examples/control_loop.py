"""A PI loop on the motor angle around the linearized drive, with control.interconnect.

The plant is the compliant-thread model linearized about steady sliding. Its inputs
are deviations of the motor angle ``theta_i`` [rad], the axial load ``R`` [N] and a
disturbance torque ``T_d`` [N m]; its outputs the screw angle ``theta`` [rad], the nut
displacement ``x`` [m] and the contact force ``N`` [N]. A PI controller corrects the
motor angle from the nut position error: ``theta_i = C(s) (x_ref - x)``.
"""

import control
import numpy as np

import leadscrew
from leadscrew.plotting import new_axes, save_figure

# The drive of Fig. 7.9 (m = 1 kg, c = 4e-4 N m s/rad, cc = 100 N s/m) with a contact
# stiffness above its unstable range (2.2e5 .. 6.6e5 N/m): steady sliding is stable.
drive = leadscrew.Drive(m=1.0, c=4e-4, cc=100.0, kc=2e6)
lin = leadscrew.CompliantThreads(drive).linearize()
print("open loop:", lin.analyze().verdict)

plant = lin.to_statespace()  # inputs theta_i, R, T_d; outputs theta, x, N

# PI controller from the position error e [m] to the motor angle theta_i [rad].
# At low frequencies x = rm tan(lam) theta_i (the lead), so the loop gain is about
# C(s) rm tan(lam): ki puts the crossover near 5 Hz, well below the 96 Hz mode whose
# resonance (five times the static gain) is what limits the gain margin.
lead = drive.rm * drive.tan_lam  # [m/rad]
kp, ki = 0.05 / lead, 2 * np.pi * 5 / lead  # [rad/m], [rad/(m s)]
pi = control.ss(control.tf([kp, ki], [1, 0]), inputs="e", outputs="theta_i", name="pi")
error = control.summing_junction(inputs=["x_ref", "-x"], output="e", name="error")

# Signals connect by name: pi.theta_i -> plant.theta_i, plant.x -> error.-x.
loop = control.interconnect(
    [plant, pi, error],
    inplist=["x_ref", "R", "T_d"],
    outlist=["x", "theta", "N", "theta_i"],
    name="position_loop",
)
poles = control.poles(loop)
print(f"closed loop: {loop.nstates} states, largest real part of a pole "
      f"{poles.real.max():.1f} 1/s")

# Margins of the loop broken at the controller output (plant from theta_i to x).
gm, pm, wcg, wcp = control.margin(pi * plant[1, 0])
print(f"gain margin {gm:.2f} at {wcg / (2 * np.pi):.1f} Hz, "
      f"phase margin {pm:.1f} deg at {wcp / (2 * np.pi):.1f} Hz")

# Step of 10 um in the position reference: nut position and contact force deviations.
t = np.linspace(0.0, 0.3, 3001)
step = control.step_response(loop, t, input=0, squeeze=False)  # input 0 is x_ref
y = step.outputs[:, 0, :] * 1e-5  # the step is 1 m; scale the linear response to 10 um
x, force = y[0], y[2]  # outputs in outlist order: x, theta, N, theta_i
print(f"x after 0.3 s: {x[-1] * 1e6:.2f} um (reference 10 um), "
      f"peak contact-force deviation {np.abs(force).max():.2f} N")

fig, axes = new_axes(nrows=2, figsize=(6.4, 4.8))
ax_x, ax_n = axes.flat
ax_x.plot(t, x * 1e6)
ax_x.set_ylabel("x deviation [um]")
ax_x.set_title("10 um position step, PI loop on the motor angle")
ax_n.plot(t, force)
ax_n.set_ylabel("N deviation [N]")
ax_n.set_xlabel("time [s]")
save_figure(fig, "control_loop.png", dpi=100)
