"""Type stubs of sdfbake (the extension module sdfbake._sdfbake)."""

from os import PathLike
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike]
_Points = npt.ArrayLike  # (n, 3) float32 or float64

class Mesh:
    """A validated triangle mesh (float32 positions, uint32 triangles). Immutable."""

    def __init__(self, vertices: npt.ArrayLike, triangles: npt.ArrayLike) -> None: ...
    @property
    def vertices(self) -> npt.NDArray[np.float32]: ...
    @property
    def triangles(self) -> npt.NDArray[np.uint32]: ...
    @property
    def bounds(self) -> Tuple[Tuple[float, float, float], Tuple[float, float, float]]: ...
    def info(self) -> Dict[str, Any]:
        """The fields of ``sdfbake info --json``."""
    def __len__(self) -> int: ...

class MeshSdf:
    """A mesh prepared for queries (trees, winding data, orientation repair), built once and
    queried any number of times from any number of threads. ``query`` returns exactly what
    ``sdfbake.query(mesh, points, sign, ...)`` returns, without preparing the mesh again."""

    def __init__(self, mesh: Mesh, sign: str = "fast-winding") -> None: ...
    def query(
        self, points: _Points, *, closest: bool = False, winding: bool = False
    ) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[Any], ...]]: ...
    @property
    def sign(self) -> str: ...
    @property
    def prepare_seconds(self) -> float: ...
    @property
    def is_closed(self) -> bool: ...

class Grid:
    """A signed distance grid, dense or a narrow band of bricks. Immutable."""

    @property
    def values(self) -> npt.NDArray[np.float32]:
        """Read-only (nz, ny, nx) float32 view of a dense grid's samples (no copy)."""
    def to_dense(self) -> "Grid": ...
    def bricks(self) -> Dict[str, Any]: ...
    @property
    def origin(self) -> Tuple[float, float, float]: ...
    @property
    def voxel_size(self) -> float: ...
    @property
    def dims(self) -> Tuple[int, int, int]:
        """(nx, ny, nz)."""
    @property
    def shape(self) -> Tuple[int, int, int]:
        """(nz, ny, nx)."""
    @property
    def is_sparse(self) -> bool: ...
    @property
    def band(self) -> Optional[float]: ...
    @property
    def seconds(self) -> Optional[float]: ...
    @property
    def meta(self) -> Dict[str, Any]: ...
    def sample(self, points: _Points) -> npt.NDArray[np.float32]: ...
    def save(self, path: _Path, dtype: str = "f32") -> None:
        """Writes .sdfb, .npy (+ .npy.json sidecar) or .exr, atomically."""

def load_mesh(path: _Path) -> Mesh: ...
def load_grid(path: _Path) -> Grid: ...
def bake(
    mesh: Mesh,
    res: int = 128,
    *,
    dims: Optional[Tuple[int, int, int]] = None,
    voxel: Optional[float] = None,
    pad: float = 2.0,
    band: Optional[float] = None,
    sign: str = "fast-winding",
    threads: Optional[int] = None,
    max_memory: Optional[int] = None,
) -> Grid: ...
def query(
    mesh: Mesh,
    points: _Points,
    sign: str = "fast-winding",
    *,
    closest: bool = False,
    winding: bool = False,
) -> Union[npt.NDArray[np.float32], Tuple[npt.NDArray[Any], ...]]:
    """Signed distances (n,); with closest/winding a tuple
    (distances[, closest_points, triangle_ids][, winding])."""
def sample_near_surface(
    mesh: Mesh,
    n: int,
    *,
    sigmas: Sequence[float] = (0.0707106781, 0.0223606798),
    uniform_fraction: float = 0.06,
    seed: int = 0,
    sign: str = "fast-winding",
) -> Tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
def render(
    field: Union[Grid, Mesh],
    size: Tuple[int, int] = (512, 512),
    method: str = "sphere",
    *,
    eye: Optional[Sequence[float]] = None,
    target: Optional[Sequence[float]] = None,
    up: Optional[Sequence[float]] = None,
    fov: Optional[float] = None,
    aov: str = "shaded",
    shadows: str = "soft",
    ao: bool = True,
    max_steps: int = 256,
    relaxation: float = 1.6,
    res: int = 128,
) -> npt.NDArray[np.uint8]:
    """(h, w, 3) uint8 image, as ``sdfbake render`` writes it."""
def evaluate(
    grid: Grid,
    reference: Union[Mesh, str],
    *,
    samples: int = 20000,
    band: float = 2.0,
    seed: int = 1,
) -> Dict[str, Any]:
    """``sdfbake eval --json`` as a dict."""
