"""Parameter sweep: the coefficient of restitution e against how high a
dropped heap settles, with a matplotlib plot.

A lattice of 800 spheres falls onto the ground under the DEM response; for
each e (`restitution_coeff`, which sets the contact dampings so a normal
impact rebounds with exactly e) we run 0.6 s and record the spheres' mean
height over time. Bouncier spheres take longer to settle and pile looser.

    python examples/restitution_sweep.py      # writes restitution_sweep.png
"""

import os

import matplotlib.pyplot as plt
import numpy as np

import jostle

quick = os.environ.get("JOSTLE_EXAMPLE_QUICK") == "1"  # the test suite's short run
n = 200 if quick else 800
seconds = 0.05 if quick else 0.6
dt = 2e-5
every = 250  # steps between samples

fig, (ax_t, ax_e) = plt.subplots(1, 2, figsize=(10, 4))
settled = []
coefficients = [0.1, 0.5, 0.9] if quick else [0.1, 0.3, 0.5, 0.7, 0.9]
for e in coefficients:
    sim = jostle.Simulation(n=n, scene="lattice", response="dem", restitution_coeff=e,
                            tangential="history", dt=dt, engine="auto", seed=1)
    t, height = [], []
    while sim.time < seconds:
        sim.step(every)
        t.append(sim.time)
        height.append(float(sim.positions[:, 1].mean()))
    settled.append(height[-1])
    ax_t.plot(t, height, label=f"e = {e}")
    print(f"e = {e:.1f}: mean height after {sim.time:.2f} s = {height[-1]:.4f} m ({sim.engine})")

ax_t.set(xlabel="time (s)", ylabel="mean sphere height (m)", title=f"{n} spheres dropped")
ax_t.legend()
ax_e.plot(coefficients, settled, "o-")
ax_e.set(xlabel="coefficient of restitution e", ylabel=f"mean height at t = {seconds} s (m)")
fig.tight_layout()
fig.savefig("restitution_sweep.png", dpi=120)
print("wrote restitution_sweep.png")
