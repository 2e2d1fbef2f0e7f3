#!/usr/bin/env python3
"""The plate with a hole (thesis §4.3.5, Figs 4.25–4.26) in the finite-element peers: the
reference value of the stress concentration for this exact geometry and the time each peer
needs to come within 1 % of it.

Geometry and data (digest ch4 §(c)): the quarter `[0,1]² ∖ B(0, 0.2)` of a square plate of
half-width 1 with a centred hole of radius 0.2, uniaxial tension σ = 1 on x = 1, symmetry
(normal displacement zero) on x = 0 and y = 0, traction-free top edge and hole; plane stress,
Y = 1, ν = 0.3 (the stresses of this traction problem do not depend on them). The stress
concentration is `σ_xx(0, 0.2) / σ`, the maximum principal stress at the top of the hole.

    bash bench/peers/plate_hole.sh [--json FILE]

(which creates the virtualenv of the pinned peers, as `poisson.sh` does).

- NGSolve: netgen meshes of the OCC geometry with the hole curved to the element order
  (`mesh.Curve(k)`), `VectorH1` of order 1, 2 and (for the reference) 4, sparse Cholesky.
  The reference is the order-4 value on the finest mesh; the table shows how it settles.
- scikit-fem: the same netgen triangles with straight edges (the hole is a polygon through
  vertices on the circle), `ElementVector(ElementTriP1/P2)`, SuperLU.
- σ_xx is projected in L² onto the continuous scalar space of the element order and evaluated
  at (0, 0.2) (the usual smoothed nodal stress; a raw element value at that vertex depends on
  which of its elements is picked).
- Times: `time.perf_counter` around meshing + space + assembly + solve (single-threaded), the
  stress projection and evaluation excluded.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time

import numpy as np

RADIUS = 0.2
YOUNG, NU = 1.0, 0.3
MU = YOUNG / (2 * (1 + NU))
LAMBDA_PLANE_STRESS = YOUNG * NU / (1 - NU**2)  # 2λμ/(λ+2μ), eq. 4.56
SIZES = (0.2, 0.14, 0.1, 0.07, 0.05, 0.035, 0.025, 0.018, 0.0125, 0.009, 0.0063)


def netgen_mesh(maxh: float):
    """The quarter plate meshed by netgen, edges named left/bottom/right/top/hole."""
    from netgen.occ import OCCGeometry, WorkPlane, X, Y

    plate = WorkPlane().Rectangle(1, 1).Face()
    hole = WorkPlane().Circle(0, 0, RADIUS).Face()
    shape = plate - hole
    shape.edges.Min(X).name = "left"
    shape.edges.Min(Y).name = "bottom"
    shape.edges.Max(X).name = "right"
    shape.edges.Max(Y).name = "top"
    for edge in shape.edges:
        if edge.name is None or edge.name == "":
            edge.name = "hole"
    return OCCGeometry(shape, dim=2).GenerateMesh(maxh=maxh, grading=0.3)


def run_ngsolve(maxh: float, order: int) -> dict:
    import ngsolve as ng

    start = time.perf_counter()
    mesh = ng.Mesh(netgen_mesh(maxh))
    mesh.Curve(order)
    fes = ng.VectorH1(mesh, order=order, dirichletx="left", dirichlety="bottom")
    u, v = fes.TnT()

    def stress(w):
        strain = ng.Sym(ng.Grad(w))
        return 2 * MU * strain + LAMBDA_PLANE_STRESS * ng.Trace(strain) * ng.Id(2)

    a = ng.BilinearForm(ng.InnerProduct(stress(u), ng.Sym(ng.Grad(v))) * ng.dx).Assemble()
    f = ng.LinearForm(v[0] * ng.ds("right")).Assemble()
    solution = ng.GridFunction(fes)
    solution.vec.data = a.mat.Inverse(fes.FreeDofs(), inverse="sparsecholesky") * f.vec
    seconds = time.perf_counter() - start
    # σ_xx projected in L² onto the continuous scalar space of the same order, at the point.
    scalar = ng.H1(mesh, order=order)
    p, q = scalar.TnT()
    mass = ng.BilinearForm(p * q * ng.dx).Assemble()
    load = ng.LinearForm(stress(solution)[0, 0] * q * ng.dx).Assemble()
    sigma_xx = ng.GridFunction(scalar)
    sigma_xx.vec.data = mass.mat.Inverse(inverse="sparsecholesky") * load.vec
    concentration = sigma_xx(mesh(0.0, RADIUS))
    return {"tool": "ngsolve", "order": order, "maxh": maxh, "dofs": fes.ndof,
            "stress_concentration": concentration, "seconds": seconds}


def run_skfem(maxh: float, order: int) -> dict:
    import skfem
    from scipy.sparse.linalg import spsolve
    from skfem.models.elasticity import linear_elasticity, linear_stress

    start = time.perf_counter()
    ngmesh = netgen_mesh(maxh)
    points = np.array([p.p[:2] for p in ngmesh.Points()])
    triangles = np.array([[v.nr - 1 for v in e.vertices] for e in ngmesh.Elements2D()])
    mesh = skfem.MeshTri(points.T, triangles.T)
    element = skfem.ElementVector(skfem.ElementTriP1() if order == 1 else skfem.ElementTriP2())
    basis = skfem.Basis(mesh, element, intorder=2 * order)
    # plane stress: the plane-strain form with λ* = 2λμ/(λ+2μ)
    K = linear_elasticity(LAMBDA_PLANE_STRESS, MU).assemble(basis)
    right = basis.boundary(lambda x: np.isclose(x[0], 1.0))
    f = skfem.LinearForm(lambda v, w: v[0]).assemble(right)
    fixed = np.concatenate([
        basis.get_dofs(lambda x: np.isclose(x[0], 0.0)).all("u^1"),
        basis.get_dofs(lambda x: np.isclose(x[1], 0.0)).all("u^2"),
    ])
    u = skfem.solve(*skfem.condense(K, f, D=fixed), solver=spsolve)
    seconds = time.perf_counter() - start
    # σ_xx projected in L² onto the continuous scalar space of the same order, at the point.
    scalar = basis.with_element(skfem.ElementTriP1() if order == 1 else skfem.ElementTriP2())
    C = linear_stress(LAMBDA_PLANE_STRESS, MU)
    strain = basis.interpolate(u).grad
    sigma = C(0.5 * (strain + np.transpose(strain, (1, 0, 2, 3))))
    projected = scalar.project(sigma[0, 0])
    point = np.array([[0.0], [RADIUS]])
    concentration = float((scalar.probes(point) @ projected)[0])
    return {"tool": "scikit-fem", "order": order, "maxh": maxh, "dofs": int(K.shape[0]),
            "stress_concentration": concentration, "seconds": seconds}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", help="write every run to this file")
    arguments = parser.parse_args()
    runs = []
    reference_runs = [run_ngsolve(h, 4) for h in SIZES[4:9]]
    reference = reference_runs[-1]["stress_concentration"]
    runs += reference_runs
    for tool in (run_ngsolve, run_skfem):
        for order in (1, 2):
            runs += [tool(h, order) for h in SIZES]
    print(f"reference σ_max/σ = {reference:.5f} (NGSolve P4, curved, maxh {SIZES[8]}); "
          f"P4 ladder: " + ", ".join(f"{r['stress_concentration']:.5f}" for r in reference_runs))
    print(f"{'tool':<11} {'order':>5} {'maxh':>7} {'dofs':>8} {'σ_max/σ':>9} {'error':>8} {'seconds':>8}")
    for run in runs:
        error = run["stress_concentration"] / reference - 1
        print(f"{run['tool']:<11} {run['order']:>5} {run['maxh']:>7.4f} {run['dofs']:>8} "
              f"{run['stress_concentration']:>9.5f} {100 * error:>7.2f}% {run['seconds']:>8.3f}")
    print("time to within 1 % of the reference (the coarsest run from which every finer run "
          "of the ladder stays within 1 %):")
    for tool in ("ngsolve", "scikit-fem"):
        for order in (1, 2):
            ladder = [r for r in runs if r["tool"] == tool and r["order"] == order]
            within = [abs(r["stress_concentration"] / reference - 1) <= 0.01 for r in ladder]
            settled = next((k for k in range(len(ladder)) if all(within[k:])), None)
            if settled is None:
                print(f"  {tool} P{order}: not reached")
            else:
                first = ladder[settled]
                print(f"  {tool} P{order}: {first['seconds']:.3f} s at {first['dofs']} dofs")
    if arguments.json:
        with open(arguments.json, "w") as out:
            json.dump({"reference": reference, "machine": platform.platform(),
                       "python": sys.version, "runs": runs}, out, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
