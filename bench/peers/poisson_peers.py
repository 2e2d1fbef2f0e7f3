#!/usr/bin/env python3
"""Poisson side by side: meshless vs scikit-fem (P1) and NGSolve (P1).

The problem is the thesis's test with Dirichlet data on the whole boundary:

    -Δu = s on (0,1)², u = sin(4πx) sin(8πy), s = 80π² u, u = exact on ∂Ω.

For each tool a ladder of resolutions is run (steps of 2^(1/4) = 1.19x in dofs) until the
relative L² error is below the finest target. Then the smallest run of each tool that reaches
each target is re-timed round-robin (every round runs every tool once, so that all tools see
the same machine load; the fastest round is kept and the median shown). The table gives its
time with and without mesh (or cloud) generation. Every run goes to a JSON file.

Timings:
  * scikit-fem: `time.perf_counter` around mesh generation (`MeshTri.init_tensor`) and around
    basis + assembly + Dirichlet condensation + sparse direct solve (`scipy.sparse.linalg.spsolve`,
    SuperLU; single-threaded).
  * NGSolve: `time.perf_counter` around `unit_square.GenerateMesh(maxh)` (netgen) or
    `MakeStructured2DMesh` and around space + assembly + `Inverse(freedofs, "sparsecholesky")`;
    --ngsolve-threads 1 runs without a TaskManager (NGSolve's default, single-threaded), more
    inside a TaskManager of that many threads.
  * meshless: its own JSON timings (cloud, mesh, shape functions, assembly, solve; the error
    evaluation is left out as for the peers) and the wall time of the whole process. Rayon uses
    every core (RAYON_NUM_THREADS is passed through).
The error evaluation is never timed, for any tool.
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

TARGETS = (1e-3, 5e-4)
EXACT = "sin(4*PI*x) * sin(8*PI*y)"


def exact_np(x, y):
    return np.sin(4 * np.pi * x) * np.sin(8 * np.pi * y)


NORM_U = 0.5  # ||u||_L2 on the unit square: sqrt(1/2 · 1/2)


# --------------------------------------------------------------------------------------------
# scikit-fem
# --------------------------------------------------------------------------------------------


def run_skfem(cells: int) -> dict:
    import skfem
    from skfem.helpers import dot, grad
    from scipy.sparse.linalg import spsolve

    @skfem.BilinearForm
    def laplace(u, v, _):
        return dot(grad(u), grad(v))

    @skfem.LinearForm
    def load(v, w):
        x, y = w.x
        return 80 * np.pi**2 * exact_np(x, y) * v

    t0 = time.perf_counter()
    grid = np.linspace(0.0, 1.0, cells + 1)
    mesh = skfem.MeshTri.init_tensor(grid, grid)
    t1 = time.perf_counter()
    basis = skfem.Basis(mesh, skfem.ElementTriP1())
    a = laplace.assemble(basis)
    b = load.assemble(basis)
    boundary = basis.get_dofs()
    x = np.zeros(basis.N)
    x[boundary] = exact_np(*mesh.p[:, boundary.flatten()])
    a_i, b_i, x_i, interior = skfem.condense(a, b, x=x, D=boundary)
    # SuperLU with a symmetric ordering: 1.5x faster than the default COLAMD here.
    x[interior] = spsolve(a_i, b_i, permc_spec="MMD_AT_PLUS_A")
    t2 = time.perf_counter()

    # Error with a 6th-order rule (not timed).
    fine = skfem.Basis(mesh, skfem.ElementTriP1(), intorder=6)
    uh = fine.interpolate(x)

    @skfem.Functional
    def err2(w):
        return (w.uh - exact_np(*w.x)) ** 2

    l2 = math.sqrt(err2.assemble(fine, uh=uh)) / NORM_U
    return {
        "tool": "scikit-fem",
        "variant": "P1 tensor mesh, SuperLU",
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


def run_ngsolve(resolution, structured: bool, threads: int) -> dict:
    import ngsolve as ngs

    # One thread: no TaskManager (NGSolve's default); more: a TaskManager of that size, opened
    # outside the timed region and closed after each run so that its threads do not spin
    # while the other tools run.
    ngs.SetNumThreads(threads)
    pool = ngs.TaskManager() if threads > 1 else contextlib.nullcontext()
    with pool:
        return ngsolve_timed(resolution, structured)


def ngsolve_timed(resolution, structured: bool) -> dict:
    import ngsolve as ngs
    from netgen.geom2d import unit_square

    t0 = time.perf_counter()
    if structured:
        from ngsolve.meshes import MakeStructured2DMesh

        mesh = MakeStructured2DMesh(quads=False, nx=resolution, ny=resolution)
    else:
        mesh = ngs.Mesh(unit_square.GenerateMesh(maxh=resolution))
    t1 = time.perf_counter()
    x, y = ngs.x, ngs.y
    exact = ngs.sin(4 * math.pi * x) * ngs.sin(8 * math.pi * y)
    fes = ngs.H1(mesh, order=1, dirichlet=".*")
    u, v = fes.TnT()
    a = ngs.BilinearForm(ngs.grad(u) * ngs.grad(v) * ngs.dx).Assemble()
    f = ngs.LinearForm(80 * math.pi**2 * exact * v * ngs.dx).Assemble()
    gfu = ngs.GridFunction(fes)
    gfu.Set(exact, ngs.BND)
    r = f.vec.CreateVector()
    r.data = f.vec - a.mat * gfu.vec
    inverse = a.mat.Inverse(fes.FreeDofs(), inverse="sparsecholesky")
    gfu.vec.data += inverse * r
    t2 = time.perf_counter()

    l2 = math.sqrt(ngs.Integrate((gfu - exact) ** 2, mesh, order=6)) / NORM_U
    return {
        "tool": "NGSolve",
        "variant": ("P1 structured mesh" if structured else "P1 netgen mesh")
        + ", sparsecholesky",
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

MESHLESS_CONFIGS = {
    # name: (formulation, stabilisation δ, cells_per_node, solver, solver tolerance)
    "sfem-d2-r1-direct": ("nodal-sfem", 2.0, 1.0, "direct", 1e-10),
    "sfem-d2-r2.5-direct": ("nodal-sfem", 2.0, 2.5, "direct", 1e-10),
    "efg-d10-r1-direct": ("efg-gauss", 10.0, 1.0, "direct", 1e-10),
    "efg-d10-r1.5-direct": ("efg-gauss", 10.0, 1.5, "direct", 1e-10),
    "efg-d10-r2.5-direct": ("efg-gauss", 10.0, 2.5, "direct", 1e-10),
    "efg-d10-r1-cg": ("efg-gauss", 10.0, 1.0, "cg", 1e-10),
    # A residual of 1e-7 is far below the discretisation error (≥ 1e-4) we are after.
    "efg-d10-r1-cg7": ("efg-gauss", 10.0, 1.0, "cg", 1e-7),
}


def meshless_case(
    n: int, formulation: str, delta: float, ratio: float, solver: str, tolerance: float
) -> str:
    return f"""[domain]
box = [0.0, 0.0, 1.0, 1.0]

[cloud]
kind = "halton"
n = {n}

[smoothing]
factor = 4.0

[mesh]
builder = "structured"
cells_per_node = {ratio}

[discretisation]
formulation = "{formulation}"
penalty = 10.0
stabilisation = {delta}

[problem]
exact = "{EXACT}"

[solver]
kind = "{solver}"
tolerance = {tolerance}

[output]
files = false
"""


def run_meshless(binary: Path, config: str, n: int, workdir: Path) -> dict:
    path = workdir / f"{config}-{n}.toml"
    path.write_text(meshless_case(n, *MESHLESS_CONFIGS[config]))
    t0 = time.perf_counter()
    out = subprocess.run(
        [str(binary), "solve", str(path), "--json"], check=True, capture_output=True, text=True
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


def climb(label: str, ladder, fn, repeat: int, log, max_seconds: float) -> list[dict]:
    """Runs `fn(step)` up the ladder until the finest target is reached (or a run takes longer
    than `max_seconds`)."""
    runs = []
    for step in ladder:
        run = best_of(repeat, fn, step)
        runs.append(run)
        if len(runs) == 1 and run["l2"] <= max(TARGETS):
            log(f"  warning: {label} starts below {max(TARGETS):.0e}; start the ladder lower")
        log(
            f"  {label:<28} res={step!s:<10} dofs={run['dofs']:>8} l2={run['l2']:.3e} "
            f"gen={run['mesh_s']:.4f}s solve={run['solve_s']:.4f}s total={run['total_s']:.4f}s"
        )
        if run["l2"] <= min(TARGETS):
            break
        if run["total_s"] > max_seconds:
            log(f"  {label}: stopped, a run took more than {max_seconds} s")
            break
    return runs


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


def table(groups: dict[str, list[dict]]) -> str:
    lines = [
        "| tool | target | smallest run reaching it (dofs) | time without mesh gen (s) "
        "| time with mesh gen (s) |",
        "| --- | --- | --- | ---: | ---: |",
    ]
    for target in TARGETS:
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


def retime(solvers, groups, rounds: int, log) -> dict[str, dict[str, dict]]:
    """Re-runs each tool's smallest run reaching each target, round-robin over the tools for
    `rounds` rounds, so that every tool sees the same machine load; keeps the fastest round."""
    chosen = {}
    for label, runs in groups.items():
        for target in TARGETS:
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
        run = dict(best[key], median_total_s=float(np.median(totals[key])), rounds=totals[key])
        for target in targets:
            out.setdefault(key[0], {})[f"{target:.0e}"] = run
    return out


def final_table(groups, retimed) -> str:
    lines = [
        "| tool | target | smallest run reaching it: dofs (resolution, L² error) "
        "| time without mesh gen (s) | time with mesh gen (s) | median with (s) |",
        "| --- | --- | --- | ---: | ---: | ---: |",
    ]
    for target in TARGETS:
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
    parser.add_argument("--repeat", type=int, default=2, help="repetitions per ladder rung")
    parser.add_argument("--rounds", type=int, default=5, help="round-robin re-timings")
    parser.add_argument(
        "--configs",
        default="efg-d10-r1-direct",
        help="comma-separated meshless configurations, or 'all' "
        f"({', '.join(MESHLESS_CONFIGS)})",
    )
    parser.add_argument("--ngsolve-threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--skip-peers", action="store_true")
    parser.add_argument(
        "--ladders-from", type=Path, help="reuse the ladders of an earlier JSON; only re-time"
    )
    # Every ladder steps by 2^(1/4) in dofs (19%); they start just short of 1e-3 so that a run
    # stays within minutes. A ladder that starts below the target says so.
    parser.add_argument("--meshless-start", type=int, default=32000, help="first cloud size n")
    parser.add_argument("--grid-start", type=int, default=256, help="first cells per side")
    parser.add_argument("--maxh-start", type=float, default=0.0055, help="first netgen maxh")
    parser.add_argument("--max-seconds", type=float, default=120.0, help="stop a ladder after")
    args = parser.parse_args()
    configs = list(MESHLESS_CONFIGS) if args.configs == "all" else args.configs.split(",")
    threads = args.ngsolve_threads

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    with tempfile.TemporaryDirectory(prefix="meshless-peers-") as tmp:
        # label -> (ladder, run function of one rung)
        solvers = {}
        for config in configs:
            solvers[f"meshless {config}"] = (
                geometric(args.meshless_start, 2**0.25, 40),
                lambda n, c=config: run_meshless(args.meshless, c, n, Path(tmp)),
            )
        if not args.skip_peers:
            solvers["scikit-fem P1 (tensor)"] = (geometric(args.grid_start, 2**0.125, 60), run_skfem)
            maxh = [round(v, 6) for v in geometric(args.maxh_start, 2**-0.125, 60, integer=False)]
            solvers["NGSolve P1 (netgen)"] = (
                maxh,
                lambda h: run_ngsolve(h, False, threads),
            )
            solvers["NGSolve P1 (structured)"] = (
                geometric(args.grid_start, 2**0.125, 60),
                lambda n: run_ngsolve(n, True, threads),
            )
        # Warm-ups: imports, page cache, first-call set-up.
        run_meshless(args.meshless, configs[0], 1000, Path(tmp))
        if not args.skip_peers:
            run_skfem(8)
            run_ngsolve(0.2, False, threads)

        if args.ladders_from:
            groups = json.loads(args.ladders_from.read_text())["runs"]
            groups = {label: runs for label, runs in groups.items() if label in solvers}
        else:
            groups = {}
            for label, (ladder, fn) in solvers.items():
                log(label)
                groups[label] = climb(label, ladder, fn, args.repeat, log, args.max_seconds)
        retimed = retime({k: fn for k, (_, fn) in solvers.items()}, groups, args.rounds, log)

    versions = {"python": platform.python_version()}
    for module in ("numpy", "scipy", "skfem", "ngsolve"):
        try:
            versions[module] = __import__(module).__version__
        except Exception:  # noqa: BLE001 - report what is there
            pass
    versions["ngsolve_threads"] = threads
    versions["rayon_threads"] = os.environ.get("RAYON_NUM_THREADS", f"all ({os.cpu_count()})")
    args.json.write_text(
        json.dumps({"versions": versions, "runs": groups, "retimed": retimed}, indent=1)
    )
    print(f"versions: {versions}")
    print("Ladders (fastest of --repeat per rung):")
    print(table(groups))
    print(f"Round-robin re-timing ({args.rounds} rounds, fastest kept):")
    print(final_table(groups, retimed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
