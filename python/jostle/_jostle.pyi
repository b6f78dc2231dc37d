# Type stubs of the extension module jostle._jostle (python/src). Checked
# against the built module by `mypy.stubtest` in scripts/python.sh, and the
# guide's API section (docs/src/python.md) lists what these declare.
from os import PathLike
from typing import Any, Iterator, Literal, Mapping, Sequence, TypedDict, Union, final

from typing_extensions import Self

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "InvalidInputError",
    "NoAdapterError",
    "SimulationError",
    "ENGINES",
    "KEYWORDS",
    "Simulation",
    "Trajectory",
    "Frames",
    "read",
    "write",
    "adapters",
]
__version__: str
ENGINES: list[str]
KEYWORDS: list[str]

_Path = Union[str, PathLike[str]]
_Engine = Literal["auto", "cpu-seq", "cpu-grid", "gpu-brute", "gpu-grid"]

class InvalidInputError(ValueError): ...
class NoAdapterError(RuntimeError): ...
class SimulationError(RuntimeError): ...

class _StepStats(TypedDict):
    colliding: npt.NDArray[np.uint32]
    integrate: npt.NDArray[np.float64]
    detect: npt.NDArray[np.float64]

@final
class Simulation:
    def __new__(cls, n: int = 16384, *, engine: _Engine | str = "auto", **settings: Any) -> Self: ...
    @staticmethod
    def from_arrays(
        positions: npt.ArrayLike,
        radii: npt.ArrayLike | None = None,
        velocities: npt.ArrayLike | None = None,
        omega: npt.ArrayLike | None = None,
        masses: npt.ArrayLike | None = None,
        *,
        engine: _Engine | str = "auto",
        **settings: Any,
    ) -> Simulation: ...
    @staticmethod
    def from_file(
        path: _Path,
        frame: int = 0,
        *,
        format: str | None = None,
        engine: _Engine | str = "auto",
        **settings: Any,
    ) -> Simulation: ...
    @staticmethod
    def from_case(
        path: _Path, *, engine: _Engine | str | None = None, **settings: Any
    ) -> Simulation: ...
    @staticmethod
    def restart(path: _Path, *, engine: _Engine | str | None = None) -> Simulation: ...
    def checkpoint(self, path: _Path) -> int: ...
    def step(self, steps: int = 1, *, thermo: int | None = None) -> _StepStats: ...
    @property
    def n(self) -> int: ...
    def __len__(self) -> int: ...
    @property
    def steps_done(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def wall_forces(self) -> list[dict[str, Any]]: ...
    @property
    def outlets(self) -> list[dict[str, Any]]: ...
    @property
    def thermo(self) -> dict[str, npt.NDArray[Any]]: ...
    @property
    def engine(self) -> str: ...
    @property
    def device(self) -> str: ...
    @property
    def note(self) -> str | None: ...
    @property
    def origin(self) -> str: ...
    @property
    def params(self) -> dict[str, Any]: ...
    @property
    def positions(self) -> npt.NDArray[np.float32]: ...
    @positions.setter
    def positions(self, value: npt.ArrayLike) -> None: ...
    @property
    def velocities(self) -> npt.NDArray[np.float32]: ...
    @velocities.setter
    def velocities(self, value: npt.ArrayLike) -> None: ...
    @property
    def omega(self) -> npt.NDArray[np.float32]: ...
    @omega.setter
    def omega(self, value: npt.ArrayLike) -> None: ...
    @property
    def radii(self) -> npt.NDArray[np.float32]: ...
    @radii.setter
    def radii(self, value: npt.ArrayLike) -> None: ...
    @property
    def masses(self) -> npt.NDArray[np.float32]: ...
    @masses.setter
    def masses(self, value: npt.ArrayLike) -> None: ...
    @property
    def collided(self) -> npt.NDArray[np.bool_]: ...
    def frame(self) -> dict[str, Any]: ...
    def render(
        self,
        mode: str = "impostor",
        width: int = 640,
        height: int = 480,
        color_by: str = "own",
        colormap: str = "viridis",
        yaw: float | None = None,
        pitch: float | None = None,
        zoom: float | None = None,
        legend: bool = True,
        walls: bool = True,
    ) -> npt.NDArray[np.uint8]: ...
    def _repr_png_(self) -> bytes: ...

@final
class Trajectory:
    def __new__(cls, path: _Path, *, format: str | None = None) -> Self: ...
    def __len__(self) -> int: ...
    def __getitem__(self, k: int, /) -> dict[str, Any]: ...
    def __iter__(self) -> Frames: ...
    @property
    def path(self) -> str: ...
    @property
    def format(self) -> str: ...

def read(path: _Path, frame: int = 0, *, format: str | None = None) -> dict[str, Any]: ...
def write(
    path: _Path,
    frames: Mapping[str, Any] | Sequence[Mapping[str, Any]],
    *,
    format: str | None = None,
    ascii: bool = False,
    dump_time: bool = False,
) -> str: ...
def adapters() -> list[dict[str, Any]]: ...

@final
class Frames:
    def __iter__(self) -> Self: ...
    def __next__(self) -> dict[str, Any]: ...
