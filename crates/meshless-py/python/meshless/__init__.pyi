"""Type stubs of `meshless` (the docstrings in `__init__.py` state the formulas)."""

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt
import scipy.sparse

from ._meshless import SolverError as SolverError

__version__: str

Domain = Union[None, str, Dict[str, Any]]
Case = Union[str, "os.PathLike[str]", Dict[str, Any]]
Array = npt.NDArray[np.float64]

def cloud(
    domain: Domain = None,
    kind: str = "halton",
    n: int = 2500,
    seed: int = 0,
    jitter: float = 0.5,
    layers: int = 2,
    stokes_target: float = 1.0,
    max_iterations: int = 100_000,
) -> Array:
    """About `n` nodes of placement `kind` in `domain`, an `(n, D)` array; `blue-noise`
    maximises `V_tot` (thesis §3.6) until the Stokes error is at most `stokes_target`."""

def cloud_quality(points: npt.ArrayLike, domain: Domain = None) -> Dict[str, float]:
    """`separation` d_s, `fill` d_f and `quasi_uniformity` d_f/d_s (Def. 2.2)."""

class Operators:
    """`V_i ∇_i f = Σ_j A_ij f_j`: `gradient[k] @ f / volumes` is `∂_k f` at the nodes."""

    @property
    def points(self) -> Array: ...
    @property
    def volumes(self) -> Array: ...
    @property
    def h(self) -> float: ...
    @property
    def dim(self) -> int: ...
    @property
    def report(self) -> Dict[str, Any]: ...
    @property
    def gradient(self) -> List[scipy.sparse.csr_array]: ...
    @property
    def boundary(self) -> List[scipy.sparse.csr_array]: ...
    def stokes_error(self) -> float:
        """`‖∇*1‖_{L²(C)} = (Σ_j V_j |∇*_j 1|²)^{1/2}` (eq. 2.36)."""
    def consistency(self) -> Dict[str, float]: ...
    def dual(self) -> List[scipy.sparse.csr_array]:
        """`A*_ij = −A_ji + Γ_ji` (eq. 2.30)."""
    def correct(self, target: Optional[float] = None, solver: str = "direct") -> "Operators":
        """Least-norm correction (Defs. 2.21–2.22), full or partial down to `target`."""

def operators(
    points: npt.ArrayLike,
    gradient: str = "dmls",
    order: int = 1,
    h: Optional[float] = None,
    volumes: str = "uniform",
    boundary: Union[None, str, Tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike]] = None,
    *,
    domain: Domain = None,
    weight: str = "regular",
    kernel: str = "wendland-c2",
    support_factor: Optional[float] = None,
    spacing_factor: Optional[float] = None,
    boundary_nodes: Optional[int] = None,
    project_boundary: bool = False,
    search: str = "cell-list",
) -> Operators: ...
def read_msh(
    path: Union[str, "os.PathLike[str]"], dim: Optional[int] = None
) -> Tuple[Array, Dict[str, npt.NDArray[np.uint64]]]:
    """Vertices and cells by meshio type of a gmsh `.msh` file."""

def build_mesh(
    mesh: Dict[str, Any], domain: Domain = None, n_nodes: Optional[int] = None
) -> Tuple[Array, Dict[str, npt.NDArray[np.uint64]]]:
    """Vertices and cells by meshio type of the mesh of a `[mesh]` table on a box domain."""

def to_meshio(vertices: Array, cells: Dict[str, npt.NDArray[Any]]) -> Any: ...
def from_meshio(mesh: Any, dim: Optional[int] = None) -> Tuple[Array, Dict[str, npt.NDArray[Any]]]: ...
def solve_case(
    case: Case, n: Optional[int] = None, out: Optional[Union[str, "os.PathLike[str]"]] = None
) -> Tuple[Dict[str, Any], Dict[str, Array]]:
    """`meshless solve --json` as a dict, and the fields as arrays."""

def study(
    case: Case,
    sizes: Optional[Sequence[int]] = None,
    stabilisations: Optional[Sequence[float]] = None,
) -> Dict[str, Any]:
    """`meshless study --json` as a dict."""
