"""Compatible meshless discretisation of PDEs on point clouds: numpy in, scipy.sparse out.

A thin layer over the Rust library ``meshless`` (every computation is the library's). The
conventions are the thesis's (Ch. 2):

- volume integration ``∫_C f = Σ_i V_i f_i`` (Def. 2.6);
- primal gradient ``V_i ∇_i f = Σ_j A_ij f_j`` (Def. 2.9; the factor ``V_i`` is part of ``A``),
  so ``gradient[k] @ f / volumes`` is the k-th derivative of ``f`` at the nodes;
- boundary integration ``∮ f u = Σ_ij f_i Γ_ij · u_j`` (Def. 2.7), flux/test side on the left;
- dual gradient ``A*_ij = −A_ji + Γ_ji`` (eq. 2.30); compatibility ``Σ_i A_ij = Σ_i Γ_ij``
  (Def. 2.18), measured by the Stokes error ``‖∇*1‖ = (Σ_i V_i |∇*_i 1|²)^{1/2}``;
- ``h`` is the kernel's support radius.

Quick start::

    import meshless
    report, fields = meshless.solve_case("examples/poisson-square.toml")
    print(report["errors"]["l2_cloud"])
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import scipy.sparse

from . import _meshless
from ._meshless import SolverError, __version__

__all__ = [
    "__version__",
    "SolverError",
    "Operators",
    "cloud",
    "cloud_quality",
    "operators",
    "read_msh",
    "build_mesh",
    "to_meshio",
    "from_meshio",
    "solve_case",
    "study",
]

Domain = Union[None, str, Dict[str, Any]]

# The named domains of the CLI's `--domain` (crates/meshless-cli/src/commands/common.rs).
_NAMED_DOMAINS = {
    "unit-square": {"box": [0.0, 0.0, 1.0, 1.0]},
    "unit-cube": {"box": [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]},
    "disk": {"ball": {"center": [0.5, 0.5], "radius": 0.4}},
    "ball": {"ball": {"center": [0.5, 0.5, 0.5], "radius": 0.4}},
}


def _domain_json(domain: Domain) -> Optional[str]:
    """A domain as the JSON of a case file's ``[domain]`` table (``None``: the unit box)."""
    if domain is None:
        return None
    if isinstance(domain, str):
        if domain not in _NAMED_DOMAINS:
            names = ", ".join(_NAMED_DOMAINS)
            raise ValueError(
                f"unknown domain {domain!r}: expected {names} or a dict such as "
                "{'box': [x0, y0, x1, y1]}"
            )
        domain = _NAMED_DOMAINS[domain]
    if not isinstance(domain, dict):
        raise ValueError(f"domain must be a name or a dict, got {type(domain).__name__}")
    return json.dumps(domain)


def _points(points: Any, what: str = "points") -> np.ndarray:
    """Coordinates as a float64 array (the native layer checks the shape and finiteness)."""
    try:
        return np.ascontiguousarray(points, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{what} must be an (n, 2) or (n, 3) array of numbers: {error}") from None


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def _csr_list(parts: Tuple[np.ndarray, np.ndarray, List[np.ndarray]]) -> List[Any]:
    """The ``D`` components of a vector-valued operator as ``scipy.sparse.csr_array``s that
    share one pattern (``indptr`` and ``indices`` are the same arrays for every component)."""
    indptr, indices, data = parts
    # The indices are the library's buffer: read-only, so that no scipy method changes it in
    # place (copy a matrix to modify its pattern).
    _read_only(indices)
    _read_only(indptr)
    n = indptr.shape[0] - 1
    matrices = []
    for values in data:
        matrix = scipy.sparse.csr_array((values, indices, indptr), shape=(n, n), copy=False)
        # The library's rows are sorted and free of duplicates.
        matrix.has_sorted_indices = True
        matrices.append(matrix)
    return matrices


def cloud(
    domain: Domain = None,
    kind: str = "halton",
    n: int = 2500,
    seed: int = 0,
    jitter: float = 0.5,
    layers: int = 2,
    stokes_target: float = 1.0,
    max_iterations: int = 100_000,
) -> np.ndarray:
    """About ``n`` nodes of placement ``kind`` in ``domain``, an ``(n, D)`` array in Morton order.

    ``kind`` is ``cartesian``, ``halton`` (skipping ``seed`` points), ``hammersley``,
    ``random`` (seeded), ``jittered`` (a lattice moved by at most ``jitter`` half-spacings) or
    ``blue-noise`` (thesis §3.6, Fig. 3.4: Halton nodes inside ``layers`` motionless
    confinement layers, moved to maximise ``V_tot`` until the Stokes error ``‖∇*1‖`` is at most
    ``stokes_target``; a placement still above it after ``max_iterations`` accepted steps
    raises :class:`SolverError`);
    ``domain`` is ``unit-square`` (default), ``unit-cube``, ``disk``, ``ball`` or a case-file
    ``[domain]`` dict such as ``{"box": [0, 0, 2, 1]}``.
    """
    return _meshless.cloud(
        _domain_json(domain), kind, int(n), int(seed), float(jitter), int(layers),
        float(stokes_target), int(max_iterations),
    )


def cloud_quality(points: Any, domain: Domain = None) -> Dict[str, float]:
    """Separation distance ``d_s = ½ min_{i≠j} |x_i − x_j|``, fill distance
    ``d_f = sup_{x∈Ω} min_i |x − x_i|`` (estimated on a lattice) and ``d_f / d_s`` (Def. 2.2),
    under the keys ``separation``, ``fill`` and ``quasi_uniformity`` of ``meshless cloud --json``."""
    return _meshless.cloud_quality(_points(points), _domain_json(domain))


class Operators:
    """Volumes ``V_i``, gradient ``A_ij`` and boundary ``Γ_ij`` of a cloud (thesis Ch. 2).

    Attributes
    ----------
    points : (n, D) array, the nodes (with the boundary row when ``boundary="row"`` added one).
    volumes : (n,) array, ``V_i`` of ``∫_C f = Σ_i V_i f_i``.
    gradient : list of D ``scipy.sparse.csr_array`` (n × n), component ``k`` holding ``(A_ij)_k``,
        so that ``gradient[k] @ f / volumes`` is ``∂_k f`` at the nodes (``V_i ∇_i f = Σ_j A_ij f_j``).
    boundary : list of D ``csr_array``, ``(Γ_ij)_k`` of ``∮ f u = Σ_ij f_i Γ_ij · u_j``.
    h : the support radius.
    report : dict, the report of ``meshless operators --json`` (consistency, Stokes error, …).

    The arrays are read-only views of the library's buffers; the object is immutable
    (:meth:`correct` returns a new one).
    """

    def __init__(self, native: Any):
        self._native = native
        self._gradient: Optional[List[Any]] = None
        self._boundary: Optional[List[Any]] = None

    @property
    def points(self) -> np.ndarray:
        return _read_only(self._native.points)

    @property
    def volumes(self) -> np.ndarray:
        return _read_only(self._native.volumes)

    @property
    def h(self) -> float:
        return self._native.h

    @property
    def dim(self) -> int:
        return self._native.dim

    @property
    def report(self) -> Dict[str, Any]:
        return json.loads(self._native.report_json())

    @property
    def gradient(self) -> List[Any]:
        if self._gradient is None:
            self._gradient = _csr_list(self._native.gradient_parts())
        return self._gradient

    @property
    def boundary(self) -> List[Any]:
        if self._boundary is None:
            self._boundary = _csr_list(self._native.boundary_parts())
        return self._boundary

    def stokes_error(self) -> float:
        """The Stokes error ``‖∇*1‖_{L²(C)} = (Σ_j V_j |∇*_j 1|²)^{1/2}`` (eq. 2.36), with
        ``V_j ∇*_j 1 = Σ_i (Γ_ij − A_ij)``: zero exactly for a compatible triple."""
        return self._native.stokes_error()

    def consistency(self) -> Dict[str, float]:
        """Relative consistency residuals of ``A``: ``order0 = max_i |Σ_j A_ij| h / V_i``,
        ``order1 = max_i |Σ_j A_ij ⊗ (x_j − x_i) − V_i I| / V_i`` and
        ``order2 = max_i |Σ_j A_ij m(x_j − x_i)| / (V_i h)`` over quadratic monomials ``m``."""
        return self._native.consistency()

    def dual(self) -> List[Any]:
        """The dual gradient ``A*_ij = −A_ji + Γ_ji`` (eq. 2.30), D ``csr_array``s, so that
        ``dual()[k] @ f / volumes`` is ``∇*_k f`` and ``∫ f ∇·u + u·∇*f = ∮ f u``."""
        return _csr_list(self._native.dual_parts())

    def correct(self, target: Optional[float] = None, solver: str = "direct") -> "Operators":
        """A new triple whose gradient is the least-norm correction of this one (Defs.
        2.21–2.22): ``Σ_i A_ij = Σ_i Γ_ij`` to round-off, or with ``target`` a partial
        correction that stops once the Stokes error is at most ``target``. ``solver`` is
        ``direct``, ``cg`` or ``amg``; a solve that does not converge raises ``SolverError``."""
        return Operators(self._native.correct(target, solver))

    def __repr__(self) -> str:
        n = self.volumes.shape[0]
        return f"<meshless.Operators {self.dim}-D, {n} nodes, h = {self.h:.4g}>"


def operators(
    points: Any,
    gradient: str = "dmls",
    order: int = 1,
    h: Optional[float] = None,
    volumes: str = "uniform",
    boundary: Union[None, str, Tuple[Any, Any, Any]] = None,
    *,
    domain: Domain = None,
    weight: str = "regular",
    kernel: str = "wendland-c2",
    support_factor: Optional[float] = None,
    spacing_factor: Optional[float] = None,
    boundary_nodes: Optional[int] = None,
    project_boundary: bool = False,
    search: str = "cell-list",
) -> Operators:
    """Builds the operator triple of the nodes ``points`` (an ``(n, D)`` array, D = 2 or 3).

    Parameters
    ----------
    gradient : ``sph`` (eq. 2.44), ``rsph0`` (2.49), ``rsph1`` (2.25–2.26), ``dmls`` (Def. D.5),
        ``fmls`` (Def. D.6) or ``volume`` (``A_ij = ∂V_i/∂x_j`` of a volume function, Def. 3.4).
    order : 1 or 2 (``dmls``, ``fmls``).
    h : the support radius; or ``support_factor`` F, ``h = F (|Ω|/(ω_D n))^{1/D}``, or
        ``spacing_factor`` F_s, ``h = F_s (|Ω|/n)^{1/D}`` (default F_s = 4/√π in 2-D, 2 in 3-D).
    volumes : ``uniform`` (``|Ω|/n``) or ``sph`` (``m/ρ``, 2.47); with ``gradient="volume"`` the
        volume function ``sph``, ``det``, ``det-affine``, ``voronoi``, ``rkhs`` or ``rkhs-implicit``.
    boundary : ``None`` (``Γ = 0``); ``"row"``, a row of boundary nodes of ``domain`` appended to
        the points with ``Γ_i = (|∂Ω|/n_bou) n(x_i)`` (eq. 4.32); or ``(indices, normals,
        weights)`` of boundary nodes among the points, ``Γ_i = w_i n_i``. ``project_boundary``
        projects ``Γ`` onto the conditions of Prop. 2.3.
    domain : ``unit-square``/``unit-cube`` (default, by dimension), ``disk``, ``ball`` or a
        case-file ``[domain]`` dict; every node must lie in it.
    weight : ``regular`` or ``singular`` (DMLS least-squares weight ``(1−q)²/q²``).
    kernel : ``wendland-c2``, ``wendland-c4`` or ``cubic-spline``.

    Raises ``ValueError`` for a wrong-shaped array, a NaN coordinate, duplicate nodes, an
    unknown name or a node whose neighbourhood cannot support the basis.
    """
    given = (None, None, None)
    if boundary is None or isinstance(boundary, str):
        kind = "none" if boundary is None else boundary
        if kind not in ("none", "row"):
            raise ValueError(
                f"unknown boundary {boundary!r}: expected None, \"row\" or a tuple "
                "(indices, normals, weights)"
            )
    else:
        try:
            indices, normals, weights = boundary
        except (TypeError, ValueError):
            raise ValueError(
                "boundary must be None, \"row\" or a tuple (indices, normals, weights)"
            ) from None
        kind = "given"
        given = (
            [int(i) for i in np.asarray(indices).ravel()],
            _points(normals, "boundary normals"),
            np.ascontiguousarray(weights, dtype=np.float64),
        )
    native = _meshless.operators(
        _points(points),
        _domain_json(domain),
        gradient,
        int(order),
        weight,
        kernel,
        volumes,
        None if h is None else float(h),
        None if support_factor is None else float(support_factor),
        None if spacing_factor is None else float(spacing_factor),
        kind,
        boundary_nodes,
        bool(project_boundary),
        *given,
        search,
    )
    return Operators(native)


def read_msh(
    path: Union[str, "os.PathLike[str]"], dim: Optional[int] = None
) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
    """Reads a gmsh ``.msh`` file (format 4.1) into the library's cell-tuple mesh (Ch. 1) and
    returns ``(vertices, cells)``: an ``(n, dim)`` array and ``{"triangle": (m, 3) array, …}``
    with meshio's cell names. A malformed file raises ``ValueError`` naming the line."""
    return _meshless.read_msh(os.fspath(path), dim)


def build_mesh(
    mesh: Dict[str, Any], domain: Domain = None, n_nodes: Optional[int] = None
) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
    """Builds the integration mesh of a case file's ``[mesh]`` table on a box ``domain``
    (default the unit square, or the unit cube for three ``cells`` or the ``tetrahedra``
    builder) and returns ``(vertices, cells)`` as :func:`read_msh` does.

    ``mesh`` takes the table's keys: ``builder`` (``structured`` triangles or hexahedra,
    ``tetrahedra`` (3-D, six Kuhn tetrahedra per box), ``delaunay`` (2-D)) and exactly one of
    ``size`` (target cell size), ``cells`` (boxes per axis) and ``cells_per_node`` (with
    ``n_nodes``), e.g. ``build_mesh({"builder": "delaunay", "size": 0.05})``. A bad table
    raises ``ValueError`` naming the key."""
    if not isinstance(mesh, dict):
        raise ValueError(f"mesh must be a dict of [mesh] keys, got {type(mesh).__name__}")
    count = None if n_nodes is None else int(n_nodes)
    return _meshless.build_mesh(json.dumps(mesh), _domain_json(domain), count)


def to_meshio(vertices: np.ndarray, cells: Dict[str, np.ndarray]) -> Any:
    """A ``meshio.Mesh`` of vertices and cells (needs meshio)."""
    import meshio

    return meshio.Mesh(vertices, list(cells.items()))


def from_meshio(mesh: Any, dim: Optional[int] = None) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
    """``(vertices, cells)`` of a ``meshio.Mesh``, keeping the first ``dim`` coordinates
    (default: drop a third coordinate that is zero everywhere), e.g. to use its vertices as a
    cloud: ``meshless.operators(from_meshio(mesh)[0])``."""
    points = np.asarray(mesh.points, dtype=np.float64)
    if dim is None:
        dim = 2 if points.shape[1] == 3 and not np.any(points[:, 2]) else points.shape[1]
    cells = {block.type: np.asarray(block.data) for block in mesh.cells}
    return np.ascontiguousarray(points[:, :dim]), cells


Case = Union[str, "os.PathLike[str]", Dict[str, Any]]


def _case_arguments(case: Case) -> Dict[str, Optional[str]]:
    if isinstance(case, dict):
        return {"path": None, "json": json.dumps(case), "base": os.getcwd()}
    if isinstance(case, (str, os.PathLike)):
        return {"path": os.fspath(case), "json": None, "base": None}
    raise ValueError(
        f"a case is a TOML file path or a dict with the case-file schema, got {type(case).__name__}"
    )


def solve_case(
    case: Case, n: Optional[int] = None, out: Optional[Union[str, "os.PathLike[str]"]] = None
) -> Tuple[Dict[str, Any], Dict[str, np.ndarray]]:
    """Solves a case (a TOML case file, or a dict with the same schema) as ``meshless solve``.

    Returns ``(report, fields)``: ``report`` is the dict of ``meshless solve --json``
    (``dimension``, ``n_nodes``, ``h``, ``n_cells``, ``nnz``, ``errors {l2_cloud, l2_mesh,
    h1_cloud, absolute}``, ``solver``, ``timings``, …); ``fields`` holds ``points`` (n, D),
    ``solution`` ((n,) for Poisson, (n, D) displacements for elasticity), ``exact`` when the
    case has an exact solution, and with an integration mesh ``reconstruction`` (the MLS
    reconstruction at the cell centroids, what ``l2_mesh`` integrates) and ``exact_cells``.
    ``n`` overrides the interior cloud size; ``out`` writes ``solution.vtu`` and
    ``reconstruction.vtu`` there. Bad set-ups raise ``ValueError`` naming the key; a solve that
    fails raises ``SolverError``.
    """
    arguments = _case_arguments(case)
    report, fields = _meshless.solve_case(
        n=None if n is None else int(n),
        out=None if out is None else os.fspath(out),
        **arguments,
    )
    return json.loads(report), fields


def study(
    case: Case,
    sizes: Optional[Sequence[int]] = None,
    stabilisations: Optional[Sequence[float]] = None,
) -> Dict[str, Any]:
    """Runs the refinement study of a case (its ``[study]`` table, or ``sizes`` and
    ``stabilisations``) as ``meshless study --json``: ``runs`` (one run report each),
    ``rates`` (least-squares slopes of the absolute errors against ``h`` for the first δ) and
    ``series`` (``{stabilisation, rates}`` per δ)."""
    report = _meshless.study(
        sizes=None if sizes is None else [int(s) for s in sizes],
        stabilisations=None if stabilisations is None else [float(s) for s in stabilisations],
        **_case_arguments(case),
    )
    return json.loads(report)
