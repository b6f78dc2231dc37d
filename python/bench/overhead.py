"""Overhead of the Python binding, measured side by side (not a test).

1. Stepping: N spheres (default 131072, the dem lattice, dt 2e-5) for 100
   steps through `Simulation.step` against the same run through the Rust
   API (`cargo run --release --example step`), interleaved, REPEATS each;
   prints the median seconds of each and their ratio.
2. Reading `positions` of 1 M spheres against one plain copy of the same
   bytes (`np.copy` of an N×3 float32 array): how many copies a read costs.

Build both in release first (the guide's Python chapter, docs/src/python.md, says how):
    cargo build --release --example step
    pip install ./python
    python python/bench/overhead.py [N] [REPEATS] [ENGINE]
"""

import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import jostle

root = Path(__file__).resolve().parents[2]
n = int(sys.argv[1]) if len(sys.argv) > 1 else 131072
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
engine = sys.argv[3] if len(sys.argv) > 3 else "cpu-grid"
steps = 100
example = root / "target" / "release" / "examples" / "step"
assert example.exists(), f"{example} missing: cargo build --release --example step"

# The falling dem lattice (few contacts: cheap steps, so the per-call cost
# shows most) and the paper's random scene (a third of the spheres colliding).
for scene, response in [("lattice", "dem"), ("random", "none")]:
    # Both in one process each, REPEATS runs, so both reuse warm memory.
    out = subprocess.run([str(example), str(n), str(steps), engine, str(repeats), scene, response],
                         check=True, capture_output=True, text=True).stdout
    rust = [float(line.split("seconds=")[1].split()[0]) for line in out.splitlines()]
    python = []
    for _ in range(repeats):
        kw = {"dt": 2e-5} if response == "dem" else {}
        sim = jostle.Simulation(n=n, scene=scene, response=response, engine=engine, **kw)
        t = time.perf_counter()
        stats = sim.step(steps)
        python.append(time.perf_counter() - t)
    r, p = statistics.median(rust), statistics.median(python)
    print(f"step: {engine}, {scene}/{response}, N = {n}, {steps} steps, "
          f"{stats['colliding'].mean():.0f} colliding, median of {repeats}: "
          f"Rust API {r:.4f} s, Python {p:.4f} s, ratio {p / r:.4f}")

m = 1_000_000
sim = jostle.Simulation(n=m, scene="lattice", engine=engine)
sim.step(1)
reads, copies = [], []
for _ in range(repeats):
    sim.step(1)  # a fresh state: the read-back is part of the cost
    t = time.perf_counter()
    p = sim.positions
    reads.append(time.perf_counter() - t)
    t = time.perf_counter()
    np.copy(p)
    copies.append(time.perf_counter() - t)
rd, cp = statistics.median(reads), statistics.median(copies)
print(f"positions: N = {m}, median of {repeats}: read {rd * 1e3:.2f} ms, "
      f"one copy of the N×3 float32 array {cp * 1e3:.2f} ms, ratio {rd / cp:.2f}")
