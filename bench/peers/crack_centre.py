#!/usr/bin/env python3
"""The centre-cracked plate (thesis §4.4, Figs 4.27–4.29) in NGSolve: a boundary-fitted
reference for the stress intensity factor of this exact geometry, the square plate, which the
closed forms do not give (Rooke–Cartwright's 1.0208 and Tada/Isida's 1.0245 are for a strip
that is long in the load direction).

Geometry and data (digest ch4 §(d), the frame of `examples/crack-centre.toml`): the quarter
`[0, L] × [0, 1]` of a plate with a centred crack of half-length a = 0.2 along the y axis, the
tip at (0, a); the crack face {x = 0, y < a} traction-free, the ligament {x = 0, y > a} and
y = 0 symmetry planes (normal displacement zero), the traction σ e_x = e_x on x = L, y = 1 free;
plane stress, Y = 1, ν = 0.3. L = 1 is the square plate; L = 4 the long strip, which checks the
method against Tada/Isida's 1.0245.

Discretisation: netgen triangles with hp refinement towards the tip (`hpref`, `RefineHP`),
`VectorH1` of order 2 … 5, sparse Cholesky. K is the theta method (4.60)–(4.61) with the
thesis's θ = q(r) e_y and its 36 pairs (r₁, r₂), as `meshless` computes it, integrated
exactly enough (order 2p + 4): G = ∫ σ_ij u_{i,2} ∂_j q − ½ σ:ε ∂_2 q, K = (2 Y G)^{1/2} (the
quarter holds half of the tip's neighbourhood), reported as K/(σ√(πa)), mean and relative
standard deviation over the pairs.

    bash bench/peers/crack_centre.sh [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import time

A = 0.2
YOUNG, NU = 1.0, 0.3
MU = YOUNG / (2 * (1 + NU))
LAMBDA_PLANE_STRESS = YOUNG * NU / (1 - NU**2)
R1 = [0.05 + 0.01 * k for k in range(6)]
R2 = [0.12 + 0.01 * k for k in range(6)]
# (order, maxh, hp levels)
RUNS = [(2, 0.05, 0), (2, 0.05, 6), (3, 0.05, 8), (4, 0.03, 10), (5, 0.03, 12)]


def sif(length: float, order: int, maxh: float, levels: int) -> dict:
    from netgen.occ import OCCGeometry, WorkPlane
    from ngsolve import (CF, BilinearForm, GridFunction, Grad, Id, InnerProduct, IfPos,
                         Integrate, LinearForm, Mesh, Sym, Trace, VectorH1, ds, dx, sqrt, x, y)

    start = time.perf_counter()
    face = (WorkPlane().MoveTo(0, 0).LineTo(length, 0, "bottom").LineTo(length, 1, "right")
            .LineTo(0, 1, "top").LineTo(0, A, "ligament").LineTo(0, 0, "crack").Face())
    face.vertices.Nearest((0, A, 0)).hpref = 1
    mesh = Mesh(OCCGeometry(face, dim=2).GenerateMesh(maxh=maxh))
    if levels:
        mesh.RefineHP(levels=levels, factor=0.15)
    fes = VectorH1(mesh, order=order, dirichletx="ligament", dirichlety="bottom")
    u, v = fes.TnT()

    def eps(w):
        return Sym(Grad(w))

    def sigma(w):
        return LAMBDA_PLANE_STRESS * Trace(eps(w)) * Id(2) + 2 * MU * eps(w)

    a = BilinearForm(InnerProduct(sigma(u), eps(v)) * dx).Assemble()
    f = LinearForm(CF((1, 0)) * v * ds("right")).Assemble()
    gf = GridFunction(fes)
    gf.vec.data = a.mat.Inverse(fes.FreeDofs(), inverse="sparsecholesky") * f.vec
    seconds = time.perf_counter() - start

    gu, s = Grad(gf), sigma(gf)
    energy = InnerProduct(s, eps(gf))
    values = []
    for r1 in R1:
        for r2 in R2:
            r = sqrt(x**2 + (y - A) ** 2)
            t = (r - r1) / (r2 - r1)
            dq = IfPos(r1 - r, 0.0, IfPos(r2 - r, -4 * t * (1 - t**2) / (r2 - r1), 0.0))
            grad_q = (dq * x / r, dq * (y - A) / r)
            integrand = sum(s[i, j] * gu[i, 1] * grad_q[j] for i in range(2) for j in range(2))
            integrand = integrand - 0.5 * energy * grad_q[1]
            g = Integrate(integrand, mesh, order=2 * order + 4)
            values.append(math.sqrt(2 * YOUNG * abs(g)) / math.sqrt(math.pi * A))
    mean = statistics.mean(values)
    return {"length": length, "order": order, "maxh": maxh, "hp_levels": levels,
            "ndof": fes.ndof, "mean": mean, "rel_std": statistics.pstdev(values) / mean,
            "seconds": seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="write the results to this file")
    args = parser.parse_args()
    rows = []
    for length in (1.0, 4.0):
        for order, maxh, levels in RUNS:
            row = sif(length, order, maxh, levels)
            rows.append(row)
            print(f"L = {length:g}  P{order}  maxh {maxh}  hp {levels:2d}  {row['ndof']:6d} dofs  "
                  f"K/(σ√(πa)) = {row['mean']:.5f}  rel_std {row['rel_std']:.1e}  "
                  f"{row['seconds']:.1f} s", flush=True)
    square = [r for r in rows if r["length"] == 1.0][-1]["mean"]
    strip = [r for r in rows if r["length"] == 4.0][-1]["mean"]
    print(f"reference, square plate: {square:.4f}; long strip: {strip:.4f} "
          f"(Tada/Isida 1.0245, Rooke–Cartwright 1.0208)")
    if args.json:
        with open(args.json, "w") as out:
            json.dump({"machine": platform.node(), "date": time.strftime("%Y-%m-%d"),
                       "square_reference": square, "strip_reference": strip, "runs": rows},
                      out, indent=2)


if __name__ == "__main__":
    main()
