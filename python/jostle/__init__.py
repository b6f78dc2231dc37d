"""jostle from Python: a GPU particle simulator (spheres under gravity, DEM
contacts) on any GPU through wgpu, or on the CPU, with NumPy arrays in and
out.

>>> import jostle
>>> sim = jostle.Simulation(n=4096, scene="lattice", response="dem", engine="cpu-grid")
>>> stats = sim.step(100)           # dict of NumPy arrays, one entry per step
>>> sim.positions.shape             # (4096, 3) float32
(4096, 3)

The Rust library does the work; this package is a thin binding over it
(python/src in the jostle repository). See ``help(jostle.Simulation)``,
:func:`read`, :func:`write`, :class:`Trajectory` and :func:`adapters`.
"""

from ._jostle import (
    ENGINES,
    KEYWORDS,
    Frames,
    InvalidInputError,
    NoAdapterError,
    Simulation,
    SimulationError,
    Trajectory,
    __version__,
    adapters,
    read,
    write,
)

__all__ = [
    "ENGINES",
    "KEYWORDS",
    "Frames",
    "InvalidInputError",
    "NoAdapterError",
    "Simulation",
    "SimulationError",
    "Trajectory",
    "__version__",
    "adapters",
    "read",
    "write",
]
