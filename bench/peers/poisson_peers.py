#!/usr/bin/env python3
"""Poisson side by side: meshless vs scikit-fem and NGSolve, P1 or P2, in 2-D or 3-D.

The problems are the peer problems of issues 11 and 18, Dirichlet data on the whole boundary:

    2-D: -Δu = s on (0,1)², u = sin(4πx) sin(8πy), s = 80π² u;
    3-D: -Δu = s on (0,1)³, u = sin(πx) sin(πy) sin(πz), s = 3π² u.

`--order 1` compares against P1 finite elements (targets 1e-3 and 5e-4 in relative L²),
`--order 2` against P2 (targets 1e-4 and 1e-5 in 2-D, 1e-4 and 5e-5 in 3-D); `--targets`
overrides. For each tool a ladder of resolutions is run (steps of 2^(1/4) = 1.19x in dofs)
until the relative L² error is below the finest target. Then the smallest run of each tool that
reaches each target is re-timed round-robin (every round runs every tool once, so that all
tools see the same machine load; the fastest round is kept and the median shown). The table
gives its time with and without mesh (or cloud) generation. Every run goes to a JSON file,
rewritten after every rung and every round: a run that is killed keeps what it measured, and
`--ladders-from` re-times its ladders.

Timings:
  * scikit-fem: `time.perf_counter` around mesh generation (`MeshTri/MeshTet.init_tensor`) and
    around basis + assembly + Dirichlet condensation + solve: for 2-D P1 sparse direct
    (`scipy.sparse.linalg.spsolve`, SuperLU, single-threaded), otherwise conjugate gradients
    preconditioned by pyamg's smoothed aggregation (as scikit-fem's ex09 does).
  * NGSolve: `time.perf_counter` around `unit_square/unit_cube.GenerateMesh(maxh)` (netgen) or
    `MakeStructured2DMesh/3DMesh` and around space + assembly + solve: in 2-D
    `Inverse(freedofs, "sparsecholesky")`, in 3-D CG preconditioned by its `h1amg` (P1) or
    Jacobi (`local`, P2) preconditioner; --ngsolve-threads 1 runs without a TaskManager (NGSolve's
    default, single-threaded), more inside a TaskManager of that many threads.
  * meshless: its own JSON timings (cloud, mesh, shape functions, assembly, solve; the error
    evaluation is left out as for the peers) and the wall time of the whole process. Rayon uses
    every core (RAYON_NUM_THREADS is passed through).
Every iterative solve (any tool) stops at a relative residual of 1e-8 (2-D meshless CG
configurations: their own tolerance). The error evaluation is never timed, for any tool.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_TARGETS = {
    (2, 1): (1e-3, 5e-4),
    (3, 1): (1e-3, 5e-4),
    (2, 2): (1e-4, 1e-5),
    (3, 2): (1e-4, 5e-5),
}
EXACT = {2: "sin(4*PI*x) * sin(8*PI*y)", 3: "sin(PI*x) * sin(PI*y) * sin(PI*z)"}
SOURCE = {2: 80 * math.pi**2, 3: 3 * math.pi**2}  # s = SOURCE · u
NORM_U = {2: 0.5, 3: 0.5**1.5}  # ||u||_L2: sqrt(1/2 · 1/2), sqrt(1/8)
ITERATIVE_TOLERANCE = 1e-8


def exact_np(*x):
    if len(x) == 2:
        return np.sin(4 * np.pi * x[0]) * np.sin(8 * np.pi * x[1])
    return np.sin(np.pi * x[0]) * np.sin(np.pi * x[1]) * np.sin(np.pi * x[2])


# --------------------------------------------------------------------------------------------
# scikit-fem
# --------------------------------------------------------------------------------------------


def run_skfem(cells: int, dim: int, order: int) -> dict:
    import skfem
    from skfem.helpers import dot, grad
    from scipy.sparse.linalg import cg, spsolve

    @skfem.BilinearForm
    def laplace(u, v, _):
        return dot(grad(u), grad(v))

    @skfem.LinearForm
    def load(v, w):
        return SOURCE[dim] * exact_np(*w.x) * v

    element = {
        (2, 1): skfem.ElementTriP1,
        (2, 2): skfem.ElementTriP2,
        (3, 1): skfem.ElementTetP1,
        (3, 2): skfem.ElementTetP2,
    }[(dim, order)]
    t0 = time.perf_counter()
    grid = np.linspace(0.0, 1.0, cells + 1)
    mesh = (skfem.MeshTri if dim == 2 else skfem.MeshTet).init_tensor(*[grid] * dim)
    t1 = time.perf_counter()
    basis = skfem.Basis(mesh, element())
    a = laplace.assemble(basis)
    b = load.assemble(basis)
    boundary = basis.get_dofs().flatten()
    x = np.zeros(basis.N)
    x[boundary] = exact_np(*basis.doflocs[:, boundary])
    a_i, b_i, x_i, interior = skfem.condense(a, b, x=x, D=boundary)
    if (dim, order) == (2, 1):
        # SuperLU with a symmetric ordering: 1.5x faster than the default COLAMD here. For P2
        # its fill grows too fast (at 148 k dofs it ran for more than 14 min), and pyamg CG
        # was 2x faster than SuperLU at 124 k dofs.
        x[interior] = spsolve(a_i, b_i, permc_spec="MMD_AT_PLUS_A")
        solver = "SuperLU"
    else:
        import pyamg

        amg = pyamg.smoothed_aggregation_solver(a_i.tocsr()).aspreconditioner()
        x[interior], info = cg(a_i, b_i, rtol=ITERATIVE_TOLERANCE, M=amg, maxiter=1000)
        if info != 0:
            raise RuntimeError(f"scikit-fem CG did not converge ({info})")
        solver = "pyamg CG"
    t2 = time.perf_counter()

    # Error with a 6th-order rule (not timed).
    fine = skfem.Basis(mesh, element(), intorder=6)
    uh = fine.interpolate(x)

    @skfem.Functional
    def err2(w):
        return (w.uh - exact_np(*w.x)) ** 2

    l2 = math.sqrt(err2.assemble(fine, uh=uh)) / NORM_U[dim]
    return {
        "tool": "scikit-fem",
        "variant": f"P{order} tensor mesh, {solver}",
        "resolution": cells,
        "dofs": int(basis.N),
        "free_dofs": int(len(interior)),
        "mesh_s": t1 - t0,
        "solve_s": t2 - t1,
        "total_s": t2 - t0,
        "l2": l2,
    }


# --------------------------------------------------------------------------------------------
# NGSolve
# --------------------------------------------------------------------------------------------


def run_ngsolve(resolution, structured: bool, threads: int, dim: int, order: int) -> dict:
    import ngsolve as ngs

    # One thread: no TaskManager (NGSolve's default); more: a TaskManager of that size, opened
    # outside the timed region and closed after each run so that its threads do not spin
    # while the other tools run.
    ngs.SetNumThreads(threads)
    pool = ngs.TaskManager() if threads > 1 else contextlib.nullcontext()
    with pool:
        return ngsolve_timed(resolution, structured, dim, order)


def ngsolve_timed(resolution, structured: bool, dim: int, order: int) -> dict:
    import ngsolve as ngs

    t0 = time.perf_counter()
    if structured:
        from ngsolve.meshes import MakeStructured2DMesh, MakeStructured3DMesh

        if dim == 2:
            mesh = MakeStructured2DMesh(quads=False, nx=resolution, ny=resolution)
        else:
            n = resolution
            mesh = MakeStructured3DMesh(hexes=False, nx=n, ny=n, nz=n)
    else:
        if dim == 2:
            from netgen.geom2d import unit_square as unit
        else:
            from netgen.csg import unit_cube as unit
        mesh = ngs.Mesh(unit.GenerateMesh(maxh=resolution))
    t1 = time.perf_counter()
    x, y, z = ngs.x, ngs.y, ngs.z
    if dim == 2:
        exact = ngs.sin(4 * math.pi * x) * ngs.sin(8 * math.pi * y)
    else:
        exact = ngs.sin(math.pi * x) * ngs.sin(math.pi * y) * ngs.sin(math.pi * z)
    fes = ngs.H1(mesh, order=order, dirichlet=".*")
    u, v = fes.TnT()
    a = ngs.BilinearForm(ngs.grad(u) * ngs.grad(v) * ngs.dx)
    # P1: NGSolve's AMG. P2: Jacobi ("local"), measured fastest at 79 507 dofs (CG to 1e-8 in
    # 1.8 s, against 4.4 s with "multigrid", 16 s for sparsecholesky and 42 s with "bddc").
    preconditioner = "h1amg" if order == 1 else "local"
    if dim == 3:
        pre = ngs.Preconditioner(a, preconditioner)
    a.Assemble()
    f = ngs.LinearForm(SOURCE[dim] * exact * v * ngs.dx).Assemble()
    gfu = ngs.GridFunction(fes)
    gfu.Set(exact, ngs.BND)
    if dim == 2:
        r = f.vec.CreateVector()
        r.data = f.vec - a.mat * gfu.vec
        inverse = a.mat.Inverse(fes.FreeDofs(), inverse="sparsecholesky")
        gfu.vec.data += inverse * r
        solver = "sparsecholesky"
    else:
        ngs.solvers.BVP(
            bf=a, lf=f, gf=gfu, pre=pre, tol=ITERATIVE_TOLERANCE, maxsteps=1000, print=False
        )
        solver = f"{preconditioner} CG"
    t2 = time.perf_counter()

    l2 = math.sqrt(ngs.Integrate((gfu - exact) ** 2, mesh, order=6)) / NORM_U[dim]
    return {
        "tool": "NGSolve",
        "variant": f"P{order} " + ("structured mesh" if structured else "netgen mesh")
        + f", {solver}",
        "resolution": resolution,
        "dofs": int(fes.ndof),
        "free_dofs": int(sum(fes.FreeDofs())),
        "mesh_s": t1 - t0,
        "solve_s": t2 - t1,
        "total_s": t2 - t0,
        "l2": l2,
    }


# --------------------------------------------------------------------------------------------
# meshless
# --------------------------------------------------------------------------------------------

# name: case-file settings. `factor` is the smoothing factor of the support radius, `builder`
# the integration mesh, `delta` the stabilisation δ, `penalty` c in γ = c/h.
P1_2D = dict(dim=2, order=1, factor=4.0, builder="structured", penalty=10.0)
VC_2D = dict(dim=2, order=2, formulation="efg-vc", factor=5.5, builder="structured",
             penalty=200.0, delta=1.0, ratio=1.0)
P1_3D = dict(dim=3, order=1, formulation="efg-gauss", factor=3.55, builder="structured",
             penalty=10.0, delta=10.0, ratio=1.0)
VC_3D = dict(dim=3, order=2, formulation="efg-vc", factor=3.2, builder="tetrahedra",
             penalty=200.0, delta=1.0, ratio=1.0)
MESHLESS_CONFIGS = {
    "sfem-d2-r1-direct": dict(P1_2D, formulation="nodal-sfem", delta=2.0, ratio=1.0,
                              solver="direct", tolerance=1e-10),
    "sfem-d2-r2.5-direct": dict(P1_2D, formulation="nodal-sfem", delta=2.0, ratio=2.5,
                                solver="direct", tolerance=1e-10),
    "efg-d10-r1-direct": dict(P1_2D, formulation="efg-gauss", delta=10.0, ratio=1.0,
                              solver="direct", tolerance=1e-10),
    "efg-d10-r1.5-direct": dict(P1_2D, formulation="efg-gauss", delta=10.0, ratio=1.5,
                                solver="direct", tolerance=1e-10),
    "efg-d10-r2.5-direct": dict(P1_2D, formulation="efg-gauss", delta=10.0, ratio=2.5,
                                solver="direct", tolerance=1e-10),
    "efg-d10-r1-cg": dict(P1_2D, formulation="efg-gauss", delta=10.0, ratio=1.0,
                          solver="cg", tolerance=1e-10),
    # A residual of 1e-7 is far below the discretisation error (≥ 1e-4) we are after.
    "efg-d10-r1-cg7": dict(P1_2D, formulation="efg-gauss", delta=10.0, ratio=1.0,
                           solver="cg", tolerance=1e-7),
    # Smoothed-aggregation AMG-CG (issue 11), at the thesis's support (factor 4, ~16 nodes a
    # support) and narrower ones (3.75, 3.5: ~14 and ~12), which the positive stabilisation
    # weights of pde::nitsche::nodal_weights admit.
    "efg-d10-r1-amg": dict(P1_2D, formulation="efg-gauss", delta=10.0, ratio=1.0,
                           solver="amg", tolerance=1e-7),
    "efg-f3.75-d10-r1-amg": dict(P1_2D, formulation="efg-gauss", factor=3.75, delta=10.0,
                                 ratio=1.0, solver="amg", tolerance=1e-7),
    "efg-f3.5-d10-r1-amg": dict(P1_2D, formulation="efg-gauss", factor=3.5, delta=10.0,
                                ratio=1.0, solver="amg", tolerance=1e-7),
    "efg-f3.5-d10-r1-direct": dict(P1_2D, formulation="efg-gauss", factor=3.5, delta=10.0,
                                   ratio=1.0, solver="direct", tolerance=1e-10),
    # Third order (issue 18): quadratic MLS with variationally consistent cell gradients.
    "vc-d1-direct": dict(VC_2D, solver="direct", tolerance=1e-10),
    "vc-d1-amg": dict(VC_2D, solver="amg", tolerance=ITERATIVE_TOLERANCE),
    # 3-D: one hexahedron (P1) or six Kuhn tetrahedra (efg-vc) per node.
    "3d-efg-d10-cg": dict(P1_3D, solver="cg", tolerance=ITERATIVE_TOLERANCE),
    "3d-efg-d10-amg": dict(P1_3D, solver="amg", tolerance=ITERATIVE_TOLERANCE),
    "3d-vc-d1-cg": dict(VC_3D, solver="cg", tolerance=ITERATIVE_TOLERANCE),
    "3d-vc-d1-amg": dict(VC_3D, solver="amg", tolerance=ITERATIVE_TOLERANCE),
}
DEFAULT_CONFIGS = {
    (2, 1): "efg-f3.5-d10-r1-amg",
    (2, 2): "vc-d1-direct",
    (3, 1): "3d-efg-d10-cg",
    (3, 2): "3d-vc-d1-cg",
}
# First cloud size n of the meshless ladder, just short of the coarser target.
DEFAULT_START = {(2, 1): 32000, (2, 2): 30000, (3, 1): 45000, (3, 2): 20000}


def meshless_case(n: int, c: dict) -> str:
    box = "[0.0, 0.0, 1.0, 1.0]" if c["dim"] == 2 else "[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]"
    order = "order = 2\n" if c["formulation"] == "efg-vc" else ""
    return f"""[domain]
box = {box}

[cloud]
kind = "halton"
n = {n}

[smoothing]
factor = {c["factor"]}

[mesh]
builder = "{c["builder"]}"
cells_per_node = {c["ratio"]}

[discretisation]
formulation = "{c["formulation"]}"
{order}penalty = {c["penalty"]}
stabilisation = {c["delta"]}

[problem]
exact = "{EXACT[c["dim"]]}"

[solver]
kind = "{c["solver"]}"
tolerance = {c["tolerance"]}

[output]
files = false
"""


def run_meshless(binary: Path, config: str, n: int, workdir: Path) -> dict:
    path = workdir / f"{config}-{n}.toml"
    path.write_text(meshless_case(n, MESHLESS_CONFIGS[config]))
    t0 = time.perf_counter()
    out = subprocess.run(
        [str(binary), "solve", str(path), "--json", "--quiet"],
        check=True,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    report = json.loads(out.stdout)
    t = report["timings"]
    generation = t["cloud_s"] + t["mesh_s"]
    method = t["shape_functions_s"] + t["assembly_s"] + t["solve_s"]
    return {
        "tool": "meshless",
        "variant": config,
        "resolution": n,
        "dofs": report["n_nodes"],
        "free_dofs": report["n_nodes"],
        "mesh_s": generation,
        "solve_s": method,
        "total_s": generation + method,
        "wall_s": wall,
        "l2": report["errors"]["l2_mesh"],
        "l2_cloud": report["errors"]["l2_cloud"],
        "report": report,
    }


# --------------------------------------------------------------------------------------------
# Ladders and the table
# --------------------------------------------------------------------------------------------


def best_of(repeat: int, fn, *args) -> dict:
    runs = [fn(*args) for _ in range(repeat)]
    return min(runs, key=lambda r: r["total_s"])


def climb(label: str, ladder, fn, repeat: int, log, max_seconds: float, targets, runs, save):
    """Runs `fn(step)` up the ladder until the finest target is reached (or a run takes longer
    than `max_seconds`), appending each rung to `runs` and calling `save()` after it."""
    for step in ladder:
        run = best_of(repeat, fn, step)
        runs.append(run)
        save()
        if len(runs) == 1 and run["l2"] <= max(targets):
            log(f"  warning: {label} starts below {max(targets):.0e}; start the ladder lower")
        log(
            f"  {label:<28} res={step!s:<10} dofs={run['dofs']:>8} l2={run['l2']:.3e} "
            f"gen={run['mesh_s']:.4f}s solve={run['solve_s']:.4f}s total={run['total_s']:.4f}s"
        )
        if run["l2"] <= min(targets):
            break
        if run["total_s"] > max_seconds:
            log(f"  {label}: stopped, a run took more than {max_seconds} s")
            break


def geometric(start: float, factor: float, count: int, integer: bool = True):
    values = [start * factor**k for k in range(count)]
    if integer:
        out = []
        for v in values:
            i = int(round(v))
            if not out or i > out[-1]:
                out.append(i)
        return out
    return values


def first_reaching(runs: list[dict], target: float) -> dict | None:
    for run in runs:
        if run["l2"] <= target:
            return run
    return None


def table(groups: dict[str, list[dict]], targets) -> str:
    lines = [
        "| tool | target | smallest run reaching it (dofs) | time without mesh gen (s) "
        "| time with mesh gen (s) |",
        "| --- | --- | --- | ---: | ---: |",
    ]
    for target in targets:
        for label, runs in groups.items():
            run = first_reaching(runs, target)
            if run is None:
                lines.append(f"| {label} | {target:.0e} | not reached | — | — |")
                continue
            lines.append(
                f"| {label} | {target:.0e} | {run['dofs']} (res {run['resolution']}, "
                f"L² {run['l2']:.2e}) | {run['solve_s']:.3f} | {run['total_s']:.3f} |"
            )
    return "\n".join(lines)


def retime(solvers, groups, rounds: int, log, targets, save) -> None:
    """Re-runs each tool's smallest run reaching each target, round-robin over the tools for
    `rounds` rounds, so that every tool sees the same machine load; keeps the fastest round.
    Calls `save(retimed so far)` after every round."""
    chosen = {}
    for label, runs in groups.items():
        for target in targets:
            run = first_reaching(runs, target)
            if run is not None:
                chosen.setdefault((label, run["resolution"]), []).append(target)
    best: dict[tuple, dict] = {}
    totals: dict[tuple, list] = {key: [] for key in chosen}
    for round_ in range(rounds):
        log(f"round {round_ + 1}/{rounds}")
        for key in chosen:
            label, resolution = key
            run = solvers[label](resolution)
            totals[key].append(run["total_s"])
            if key not in best or run["total_s"] < best[key]["total_s"]:
                best[key] = run
        out: dict[str, dict[str, dict]] = {}
        for key, targets in chosen.items():
            run = dict(
                best[key], median_total_s=float(np.median(totals[key])), rounds=totals[key]
            )
            for target in targets:
                out.setdefault(key[0], {})[f"{target:.0e}"] = run
        save(out)


def final_table(groups, retimed, targets) -> str:
    lines = [
        "| tool | target | smallest run reaching it: dofs (resolution, L² error) "
        "| time without mesh gen (s) | time with mesh gen (s) | median with (s) |",
        "| --- | --- | --- | ---: | ---: | ---: |",
    ]
    for target in targets:
        for label in groups:
            run = retimed.get(label, {}).get(f"{target:.0e}")
            if run is None:
                lines.append(f"| {label} | {target:.0e} | not reached | — | — | — |")
                continue
            lines.append(
                f"| {label} | {target:.0e} | {run['dofs']} ({run['resolution']}, "
                f"{run['l2']:.2e}) | {run['solve_s']:.2f} | {run['total_s']:.2f} "
                f"| {run['median_total_s']:.2f} |"
            )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--meshless", type=Path, required=True, help="the meshless binary")
    parser.add_argument("--json", type=Path, default=Path("poisson_peers.json"))
    parser.add_argument("--dim", type=int, choices=(2, 3), default=2)
    parser.add_argument("--order", type=int, choices=(1, 2), default=1, help="the peers' P1/P2")
    parser.add_argument("--targets", help="comma-separated relative L² targets")
    parser.add_argument("--repeat", type=int, default=2, help="repetitions per ladder rung")
    parser.add_argument("--rounds", type=int, default=5, help="round-robin re-timings")
    parser.add_argument(
        "--configs",
        help="comma-separated meshless configurations of this dimension, or 'all' "
        f"({', '.join(MESHLESS_CONFIGS)}); default: the fastest measured",
    )
    parser.add_argument("--ngsolve-threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--skip-peers", action="store_true")
    parser.add_argument(
        "--skip-netgen",
        action="store_true",
        help="leave out NGSolve on netgen's mesh (its mesh generation dominates its time: 171 s "
        "a run at 1e-3 in 3-D)",
    )
    parser.add_argument("--skip-meshless", action="store_true", help="re-run only the peers")
    parser.add_argument(
        "--ladders-from", type=Path, help="reuse the ladders of an earlier JSON; only re-time"
    )
    # Every ladder steps by 2^(1/4) in dofs (19%); they start just short of the coarser target
    # so that a run stays within minutes. A ladder that starts below the target says so.
    parser.add_argument("--meshless-start", type=int, help="first cloud size n")
    parser.add_argument("--grid-start", type=int, help="first cells per side")
    parser.add_argument("--maxh-start", type=float, help="first netgen maxh")
    parser.add_argument("--max-seconds", type=float, default=120.0, help="stop a ladder after")
    args = parser.parse_args()
    dim, order = args.dim, args.order
    key = (dim, order)
    targets = (
        tuple(float(t) for t in args.targets.split(",")) if args.targets else DEFAULT_TARGETS[key]
    )
    if args.configs == "all":
        configs = [c for c, v in MESHLESS_CONFIGS.items() if v["dim"] == dim]
    else:
        configs = (args.configs or DEFAULT_CONFIGS[key]).split(",")
    for config in configs:
        if config not in MESHLESS_CONFIGS or MESHLESS_CONFIGS[config]["dim"] != dim:
            parser.error(f"--configs: no {dim}-D meshless configuration {config!r}")
    meshless_start = args.meshless_start or DEFAULT_START[key]
    # Cells per side and netgen maxh just short of the coarser target, measured.
    grid_start = args.grid_start or {(2, 1): 256, (2, 2): 48, (3, 1): 24, (3, 2): 6}[key]
    maxh_start = args.maxh_start or {(2, 1): 0.0055, (2, 2): 0.03, (3, 1): 0.05, (3, 2): 0.2}[key]
    threads = args.ngsolve_threads

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    versions = {"python": platform.python_version()}
    for module in ("numpy", "scipy", "skfem", "ngsolve", "pyamg"):
        try:
            versions[module] = __import__(module).__version__
        except Exception:  # noqa: BLE001 - report what is there
            pass
    versions["ngsolve_threads"] = threads
    versions["rayon_threads"] = os.environ.get("RAYON_NUM_THREADS", f"all ({os.cpu_count()})")
    problem = {"dim": dim, "order": order, "exact": EXACT[dim], "targets": targets}
    groups: dict[str, list[dict]] = {}
    retimed: dict[str, dict[str, dict]] = {}

    def save(retimed_so_far=None):
        """Writes what is measured so far (after every rung and every round, so that a killed
        run keeps its ladders for `--ladders-from`); a rename, so the file is never cut."""
        if retimed_so_far is not None:
            retimed.update(retimed_so_far)
        partial = args.json.with_name(args.json.name + ".partial")
        partial.write_text(
            json.dumps(
                {"versions": versions, "problem": problem, "runs": groups, "retimed": retimed},
                indent=1,
            )
        )
        partial.replace(args.json)

    with tempfile.TemporaryDirectory(prefix="meshless-peers-") as tmp:
        # label -> (ladder, run function of one rung)
        solvers = {}
        # Cells per side step by 2^(1/8) in 2-D and 2^(1/12) in 3-D: dofs grow by 2^(1/4).
        grid_step = 2 ** (0.125 if dim == 2 else 1 / 12)
        for config in [] if args.skip_meshless else configs:
            solvers[f"meshless {config}"] = (
                geometric(meshless_start, 2**0.25, 40),
                lambda n, c=config: run_meshless(args.meshless, c, n, Path(tmp)),
            )
        if not args.skip_peers:
            solvers[f"scikit-fem P{order} (tensor)"] = (
                geometric(grid_start, grid_step, 80),
                lambda n: run_skfem(n, dim, order),
            )
            if not args.skip_netgen:
                maxh = [
                    round(v, 6) for v in geometric(maxh_start, 1 / grid_step, 80, integer=False)
                ]
                solvers[f"NGSolve P{order} (netgen)"] = (
                    maxh,
                    lambda h: run_ngsolve(h, False, threads, dim, order),
                )
            solvers[f"NGSolve P{order} (structured)"] = (
                geometric(grid_start, grid_step, 80),
                lambda n: run_ngsolve(n, True, threads, dim, order),
            )
        # Warm-ups: imports, page cache, first-call set-up.
        if not args.skip_meshless:
            run_meshless(args.meshless, configs[0], 1000, Path(tmp))
        if not args.skip_peers:
            run_skfem(4, dim, order)
            run_ngsolve(0.3, False, threads, dim, order)

        if args.ladders_from:
            loaded = json.loads(args.ladders_from.read_text())["runs"]
            groups.update({label: runs for label, runs in loaded.items() if label in solvers})
        else:
            for label, (ladder, fn) in solvers.items():
                log(label)
                groups[label] = []
                climb(
                    label,
                    ladder,
                    fn,
                    args.repeat,
                    log,
                    args.max_seconds,
                    targets,
                    groups[label],
                    save,
                )
        save()
        retime({k: fn for k, (_, fn) in solvers.items()}, groups, args.rounds, log, targets, save)
    print(f"versions: {versions}")
    print(f"problem: {problem}")
    print("Ladders (fastest of --repeat per rung):")
    print(table(groups, targets))
    print(f"Round-robin re-timing ({args.rounds} rounds, fastest kept):")
    print(final_table(groups, retimed, targets))
    return 0


if __name__ == "__main__":
    sys.exit(main())
