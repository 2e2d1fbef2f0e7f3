"""Type stubs of the native module `meshless._meshless` (PyO3). Use the public wrappers of
`meshless` (`meshless/__init__.py`); these signatures are what they call."""

from typing import List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class SolverError(RuntimeError):
    """A linear solve of the library failed or did not converge."""

_Parts = Tuple[npt.NDArray[np.int32], npt.NDArray[np.int32], List[npt.NDArray[np.float64]]]

def cloud(
    domain: Optional[str] = None,
    kind: str = "halton",
    n: int = 2500,
    seed: int = 0,
    jitter: float = 0.5,
    layers: int = 2,
    stokes_target: float = 1.0,
    max_iterations: int = 100_000,
) -> npt.NDArray[np.float64]: ...
def cloud_quality(
    points: npt.NDArray[np.float64], domain: Optional[str] = None
) -> dict[str, float]: ...

class Operators:
    """`(V, Γ, A)` of a cloud: `V_i ∇_i f = Σ_j A_ij f_j` (Def. 2.9),
    `∮ f u = Σ_ij f_i Γ_ij · u_j` (Def. 2.7)."""

    @property
    def points(self) -> npt.NDArray[np.float64]: ...
    @property
    def volumes(self) -> npt.NDArray[np.float64]: ...
    @property
    def h(self) -> float: ...
    @property
    def dim(self) -> int: ...
    def report_json(self) -> str: ...
    def stokes_error(self) -> float:
        """`‖∇*1‖_{L²(C)} = (Σ_j V_j |∇*_j 1|²)^{1/2}` (eq. 2.36)."""
    def consistency(self) -> dict[str, float]: ...
    def gradient_parts(self) -> _Parts: ...
    def boundary_parts(self) -> _Parts: ...
    def dual_parts(self) -> _Parts:
        """`A* = (Γ − A)ᵀ` (eq. 2.30)."""
    def correct(self, target: Optional[float] = None, solver: str = "direct") -> "Operators":
        """The least-norm correction (Defs. 2.21–2.22), full or partial to `target`."""

def operators(
    points: npt.NDArray[np.float64],
    domain: Optional[str] = None,
    gradient: str = "dmls",
    order: int = 1,
    weight: str = "regular",
    kernel_name: str = "wendland-c2",
    volumes: str = "uniform",
    h: Optional[float] = None,
    support_factor: Optional[float] = None,
    spacing_factor: Optional[float] = None,
    boundary: str = "none",
    boundary_nodes: Optional[int] = None,
    project_boundary: bool = False,
    boundary_indices: Optional[Sequence[int]] = None,
    boundary_normals: Optional[npt.NDArray[np.float64]] = None,
    boundary_weights: Optional[npt.NDArray[np.float64]] = None,
    search: str = "cell-list",
) -> Operators: ...
def read_msh(
    path: str, dim: Optional[int] = None
) -> Tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[np.uint64]]]: ...
def build_mesh(
    mesh: str, domain: Optional[str] = None, n_nodes: Optional[int] = None
) -> Tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[np.uint64]]]: ...
def solve_case(
    path: Optional[str] = None,
    json: Optional[str] = None,
    base: Optional[str] = None,
    n: Optional[int] = None,
    out: Optional[str] = None,
) -> Tuple[str, dict[str, npt.NDArray[np.float64]]]: ...
def study(
    path: Optional[str] = None,
    json: Optional[str] = None,
    base: Optional[str] = None,
    sizes: Optional[Sequence[int]] = None,
    stabilisations: Optional[Sequence[float]] = None,
) -> str: ...
