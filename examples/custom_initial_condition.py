"""A custom initial condition from NumPy: two clouds of spheres thrown at
each other, simulated with DEM contacts, written as a LAMMPS dump every 0.01 s
and drawn to a PNG.

    python examples/custom_initial_condition.py   # writes collision.dump, collision.png
"""

import os

import numpy as np

import jostle

quick = os.environ.get("JOSTLE_EXAMPLE_QUICK") == "1"
rng = np.random.default_rng(7)
n = 400 if quick else 4000

# Two balls of spheres, 1 m apart, flying at each other at 2 m/s.
centres = np.where(np.arange(n)[:, None] < n // 2, [-0.6, 1.0, 0.0], [0.6, 1.2, 0.0])
direction = rng.normal(size=(n, 3))
direction /= np.linalg.norm(direction, axis=1, keepdims=True)
spread = 0.35 * rng.uniform(size=(n, 1)) ** (1 / 3)
positions = centres + spread * direction
velocities = np.where(np.arange(n)[:, None] < n // 2, [2.0, 0.0, 0.0], [-2.0, 0.0, 0.0])
radii = rng.uniform(0.012, 0.02, n)

sim = jostle.Simulation.from_arrays(positions, radii, velocities, response="dem",
                                    tangential="history", friction=0.4, restitution_coeff=0.6,
                                    density=2500.0, dt=1e-5, engine="auto")
print(sim)

frames = [sim.frame()]
steps = 200 if quick else 1000  # 0.002 s / 0.01 s between frames
for _ in range(3 if quick else 30):
    stats = sim.step(steps)
    frames.append(sim.frame())
    print(f"t = {sim.time:.3f} s: {stats['colliding'][-1]} spheres in contact, "
          f"max |ω| = {np.linalg.norm(sim.omega, axis=1).max():.1f} rad/s")
print("wrote", jostle.write("collision.dump", frames))

try:
    import matplotlib.pyplot as plt
    plt.imsave("collision.png", sim.render(width=800, height=600, color_by="speed"))
    print("wrote collision.png")
except jostle.NoAdapterError as e:
    print(f"no image: {e}")
