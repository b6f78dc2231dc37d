"""Read a LAMMPS dump, change it, and simulate it again.

Takes a dump (the argument, or a small one made here with the CLI's scene)
frame by frame through jostle.Trajectory, picks its last frame, lifts every
sphere 0.5 m and drops the heap again under DEM physics, then writes the new
run next to it.

    python examples/resimulate_dump.py [traj.dump]   # writes resimulated.dump
"""

import os
import sys

import numpy as np

import jostle

quick = os.environ.get("JOSTLE_EXAMPLE_QUICK") == "1"

if len(sys.argv) > 1:
    source = sys.argv[1]
else:
    # A short run to read back: a heap of 500 spheres settling.
    sim = jostle.Simulation(n=500, scene="lattice", response="dem", dt=2e-5, engine="auto")
    frames = []
    for _ in range(3):
        sim.step(100 if quick else 1000)
        frames.append(sim.frame())
    source = jostle.write("heap.dump", frames)

trajectory = jostle.Trajectory(source)
print(f"{source}: {len(trajectory)} frames ({trajectory.format})")
for k, frame in enumerate(trajectory):
    print(f"  frame {k}: timestep {frame['timestep']}, {len(frame['positions'])} spheres, "
          f"columns {sorted(c for c in frame if c not in ('positions', 'box'))}")

last = trajectory[-1]
last["positions"] = last["positions"] + [0.0, 0.5, 0.0]
jostle.write("lifted.dump", last)

again = jostle.Simulation.from_file("lifted.dump", response="dem", dt=2e-5, engine="auto")
out = [again.frame()]
for _ in range(3):
    again.step(200 if quick else 2000)
    out.append(again.frame())
print(f"dropped again for {again.time:.3f} s on {again.engine}: "
      f"mean height {again.positions[:, 1].mean():.3f} m")
print("wrote", jostle.write("resimulated.dump", out))
