"""The Python package: every API function, shapes and dtypes, the identities of the operators,
a Poisson run against the CLI, and the exceptions of bad input. Small sizes (seconds)."""

import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import scipy.sparse

import meshless

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "examples" / "poisson-square.toml"


def small_case(n=400):
    """The quick-start case as a dict (the case-file schema), small."""
    return {
        "cloud": {"kind": "halton", "n": n},
        "mesh": {"builder": "structured", "cells_per_node": 2.5},
        "discretisation": {"formulation": "efg-gauss", "stabilisation": 10.0},
        "problem": {"exact": "sin(2*PI*x) * sin(2*PI*y)", "neumann": "y >= 0.5"},
    }


def test_version_is_the_crate_version():
    cargo = (ROOT / "Cargo.toml").read_text()
    assert f'version = "{meshless.__version__}"' in cargo


def test_cloud_shapes_dtypes_and_kinds():
    for kind in ["halton", "random", "hammersley", "cartesian", "jittered"]:
        p = meshless.cloud(kind=kind, n=400, seed=3)
        assert p.dtype == np.float64 and p.ndim == 2 and p.shape[1] == 2
        assert abs(p.shape[0] - 400) <= 40
        assert p.min() >= 0.0 and p.max() <= 1.0
    p3 = meshless.cloud(domain="ball", n=300)
    assert p3.shape == (300, 3)
    assert np.all(np.linalg.norm(p3 - 0.5, axis=1) < 0.4)
    box = meshless.cloud(domain={"box": [0, 0, 2, 1]}, n=200)
    assert box[:, 0].max() > 1.0
    # Seeded and deterministic.
    assert np.array_equal(meshless.cloud(kind="random", n=50, seed=7),
                          meshless.cloud(kind="random", n=50, seed=7))


def test_cloud_quality_of_a_lattice():
    p = meshless.cloud(kind="cartesian", n=400)
    q = meshless.cloud_quality(p)
    # A 20 × 20 lattice of spacing 1/20: d_s = 1/40 and d_f = the half-diagonal √2/40, which
    # the library's sampling (a lattice of half the spacing) may miss by a quarter spacing.
    assert q["separation"] == pytest.approx(1 / 40, rel=1e-12)
    assert math.sqrt(2) / 80 - 1e-12 <= q["fill"] <= math.sqrt(2) / 40 + 1e-12
    assert q["quasi_uniformity"] == pytest.approx(q["fill"] / q["separation"])


def linear_field(points):
    coefficients = np.array([3.0, -2.0, 0.5])[: points.shape[1]]
    return 1.5 + points @ coefficients, coefficients


@pytest.mark.parametrize("gradient,order", [("dmls", 1), ("dmls", 2), ("fmls", 1), ("rsph1", 1)])
def test_gradient_of_a_linear_field_is_exact(gradient, order):
    points = meshless.cloud(n=600)
    ops = meshless.operators(points, gradient=gradient, order=order, boundary="row")
    assert isinstance(ops.gradient, list) and len(ops.gradient) == 2
    x = ops.points
    f, c = linear_field(x)
    for k, a in enumerate(ops.gradient):
        assert isinstance(a, scipy.sparse.csr_array)
        assert a.shape == (x.shape[0], x.shape[0]) and a.dtype == np.float64
        derivative = a @ f / ops.volumes
        assert np.max(np.abs(derivative - c[k])) <= 1e-12 * np.max(np.abs(f)) * 100
    # Same numbers as the library's own consistency residual.
    assert ops.consistency()["order1"] < 1e-12


def test_gradient_in_3d_and_shared_pattern():
    points = meshless.cloud(domain="unit-cube", n=1000)
    ops = meshless.operators(points)
    assert len(ops.gradient) == 3 and ops.dim == 3
    f, c = linear_field(ops.points)
    for k in range(3):
        assert np.allclose(ops.gradient[k] @ f / ops.volumes, c[k], atol=1e-11)
    # One pattern for the D components: the index arrays are shared, not copied.
    a = ops.gradient
    assert np.shares_memory(a[0].indices, a[1].indices)
    assert np.shares_memory(a[0].indices, a[2].indices)
    assert np.shares_memory(a[0].indptr, a[2].indptr)
    assert not ops.gradient[0].indices.flags.writeable


def test_operator_arrays_and_report_agree_with_the_cli_keys():
    points = meshless.cloud(n=900)
    ops = meshless.operators(points, boundary="row")
    n = ops.points.shape[0]
    assert ops.volumes.shape == (n,) and ops.volumes.dtype == np.float64
    assert ops.volumes.sum() == pytest.approx(1.0, rel=1e-12)  # uniform volumes |Ω|/n
    report = ops.report
    for key in ["n_nodes", "n_boundary", "dim", "h", "nnz", "consistency", "stokes_error",
                "column_sum_defect", "prop_2_3", "timings"]:
        assert key in report
    assert report["n_nodes"] == n and report["nnz"] == ops.gradient[0].nnz
    assert ops.stokes_error() == pytest.approx(report["stokes_error"], rel=1e-12)
    # The README's sweep: 900 Halton nodes, DMLS order 1 → Stokes error 31.9.
    assert ops.stokes_error() == pytest.approx(31.9, rel=0.01)


def test_stokes_error_is_the_dual_defect_norm():
    ops = meshless.operators(meshless.cloud(n=500), boundary="row")
    gamma, a, v = ops.boundary, ops.gradient, ops.volumes
    defect = np.stack([(g - ak).sum(axis=0) for g, ak in zip(gamma, a)], axis=1)
    assert ops.stokes_error() == pytest.approx(
        math.sqrt(np.sum(np.sum(defect**2, axis=1) / v)), rel=1e-12)


def test_dual_gradient_satisfies_the_discrete_stokes_formula():
    # ∫ f ∇·u + u·∇*f = ∮ f u for random fields (eq. 2.30 and Def. 2.7).
    ops = meshless.operators(meshless.cloud(n=500), boundary="row")
    rng = np.random.default_rng(1)
    n = ops.points.shape[0]
    f, u = rng.standard_normal(n), rng.standard_normal((n, 2))
    a, dual, gamma = ops.gradient, ops.dual(), ops.boundary
    divergence_term = f @ sum(a[k] @ u[:, k] for k in range(2))
    dual_term = sum(u[:, k] @ (dual[k] @ f) for k in range(2))
    boundary_term = f @ sum(gamma[k] @ u[:, k] for k in range(2))
    assert divergence_term + dual_term == pytest.approx(boundary_term, abs=1e-12 * n)


def test_correction_makes_the_triple_compatible():
    ops = meshless.operators(meshless.cloud(n=400), boundary="row")
    fixed = ops.correct()
    assert fixed is not ops and ops.stokes_error() > 1.0
    assert fixed.stokes_error() < 1e-8 * ops.stokes_error()
    assert fixed.report["correction"]["stokes_before"] == pytest.approx(ops.stokes_error())
    f, c = linear_field(fixed.points)
    assert np.allclose(fixed.gradient[0] @ f / fixed.volumes, c[0], atol=1e-9)
    partial = ops.correct(target=0.5 * ops.stokes_error())
    assert partial.stokes_error() <= 0.5 * ops.stokes_error() * (1 + 1e-12)


def test_given_boundary_nodes_become_the_diagonal_gamma():
    p = meshless.cloud(kind="cartesian", n=400)
    on_left = np.flatnonzero(p[:, 0] < 0.03)
    normals = np.tile([-1.0, 0.0], (on_left.size, 1))
    weights = np.full(on_left.size, 1.0 / on_left.size)
    ops = meshless.operators(p, boundary=(on_left, normals, weights))
    gx = ops.boundary[0].toarray()
    assert np.allclose(np.diag(gx)[on_left], -weights)
    assert np.count_nonzero(gx) == on_left.size
    assert ops.boundary[1].nnz == on_left.size and np.all(ops.boundary[1].data == 0)


def test_solve_case_dict_returns_the_report_and_fields():
    report, fields = meshless.solve_case(small_case())
    assert report["problem"] == "poisson" and report["dimension"] == 2
    for key in ["n_nodes", "h", "n_cells", "nnz", "errors", "solver", "timings"]:
        assert key in report
    n = report["n_nodes"]
    assert fields["points"].shape == (n, 2) and fields["solution"].shape == (n,)
    error = np.linalg.norm(fields["solution"] - fields["exact"]) / np.linalg.norm(fields["exact"])
    assert error == pytest.approx(report["errors"]["l2_cloud"], rel=0.05)
    assert report["errors"]["l2_cloud"] < 0.05


def cli():
    binary = ROOT / "target" / "release" / "meshless"
    if not binary.exists():
        pytest.skip("target/release/meshless is not built (test.sh builds it)")
    return binary


def test_a_poisson_run_gives_the_cli_numbers():
    out = subprocess.run([str(cli()), "solve", str(EXAMPLE), "--n", "900", "--json", "--quiet"],
                         check=True, capture_output=True, text=True).stdout
    expected = json.loads(out)
    report, _ = meshless.solve_case(EXAMPLE, n=900)
    assert report.keys() == expected.keys()
    assert report["n_nodes"] == expected["n_nodes"] and report["nnz"] == expected["nnz"]
    for key in ["l2_cloud", "l2_mesh", "h1_cloud"]:
        assert report["errors"][key] == pytest.approx(expected["errors"][key], rel=1e-10)


def test_study_returns_the_rates():
    case = small_case()
    report = meshless.study(case, sizes=[400, 900, 1600])
    assert len(report["runs"]) == 3 and "series" in report
    # EFG Gauss-MLS converges at about h² (thesis Fig. 4.5); loose at these sizes.
    assert report["rates"]["l2_cloud"] > 1.5


def test_elasticity_fields_are_vectors():
    case = {
        "cloud": {"n": 300},
        "mesh": {"builder": "structured", "cells_per_node": 2.0},
        "problem": {"kind": "elasticity", "young": 1.0, "poisson": 0.3,
                    "exact": ["0.1 + x + 0.5*y", "0.2*x - y"], "neumann": "y >= 0.5"},
    }
    report, fields = meshless.solve_case(case)
    assert report["problem"] == "elasticity"
    assert fields["solution"].shape == (report["n_nodes"], 2)
    assert report["errors"]["l2_cloud"] < 1e-9  # the affine patch test


GMSH = ROOT / "crates" / "meshless" / "tests" / "fuzz_corpus" / "gmsh"


def test_read_msh_gives_vertices_and_cells():
    vertices, cells = meshless.read_msh(GMSH / "square.msh")
    assert vertices.dtype == np.float64 and vertices.shape[1] == 2
    assert set(cells) <= {"triangle", "quad"} and cells
    for block in cells.values():
        assert block.max() < vertices.shape[0]
    # The cells tile the square: their areas add up to the bounding box's.
    triangles = vertices[cells["triangle"]]
    e1, e2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()
    assert area == pytest.approx(np.prod(vertices.max(0) - vertices.min(0)), rel=1e-12)
    volume_mesh, volume_cells = meshless.read_msh(GMSH / "cube_and_tet.msh")
    assert volume_mesh.shape[1] == 3
    assert {"tetra", "hexahedron"} & set(volume_cells)


def test_meshio_round_trip():
    meshio = pytest.importorskip("meshio")
    vertices, cells = meshless.read_msh(GMSH / "square.msh")
    mesh = meshless.to_meshio(vertices, cells)
    assert isinstance(mesh, meshio.Mesh)
    back, back_cells = meshless.from_meshio(mesh)
    assert np.array_equal(back, vertices)
    assert all(np.array_equal(back_cells[k], cells[k]) for k in cells)


def test_bad_msh_raises():
    with pytest.raises(ValueError):
        meshless.read_msh(GMSH / "crash-header-data-size-overflow.msh")
    with pytest.raises(OSError):
        meshless.read_msh(GMSH / "missing.msh")


# Bad input.

def test_wrong_shaped_arrays_raise_value_error():
    with pytest.raises(ValueError, match=r"points must be an \(n, 2\) or \(n, 3\) array"):
        meshless.operators(np.zeros(10))
    with pytest.raises(ValueError, match=r"shape \[10, 4\]"):
        meshless.operators(np.zeros((10, 4)))
    with pytest.raises(ValueError, match="points"):
        meshless.operators([["a", "b"]])
    p = meshless.cloud(n=100)
    with pytest.raises(ValueError, match="boundary weights"):
        meshless.operators(p, boundary=([0, 1], np.ones((2, 2)), np.ones(3)))


def test_nan_coordinate_names_the_node():
    p = meshless.cloud(n=100)
    p[17, 1] = np.nan
    with pytest.raises(ValueError, match="node 17 has a non-finite coordinate"):
        meshless.operators(p)
    with pytest.raises(ValueError, match="node 17"):
        meshless.cloud_quality(p)


def test_unknown_names_raise_value_error():
    p = meshless.cloud(n=100)
    with pytest.raises(ValueError, match="unknown gradient \"magic\""):
        meshless.operators(p, gradient="magic")
    with pytest.raises(ValueError, match="kernel"):
        meshless.operators(p, kernel="gauss")
    with pytest.raises(ValueError, match="unknown volumes"):
        meshless.operators(p, volumes="cubes")
    with pytest.raises(ValueError, match="unknown boundary"):
        meshless.operators(p, boundary="wall")
    with pytest.raises(ValueError, match="kind"):
        meshless.cloud(kind="sobol")
    with pytest.raises(ValueError, match="unknown domain"):
        meshless.cloud(domain="torus")


def test_bad_values_raise_value_error_naming_them():
    p = meshless.cloud(n=100)
    with pytest.raises(ValueError, match="order must be 1 or 2"):
        meshless.operators(p, order=3)
    with pytest.raises(ValueError, match="h: the support radius h must be a positive"):
        meshless.operators(p, h=-1.0)
    with pytest.raises(ValueError, match="outside the domain"):
        meshless.operators(p + 2.0)
    with pytest.raises(ValueError, match="are at the same position"):
        meshless.operators(np.vstack([p, p[:1]]))
    with pytest.raises(ValueError, match="cannot support a basis"):
        meshless.operators(p, order=2, h=0.05)
    with pytest.raises(ValueError, match="boundary index 500"):
        meshless.operators(p, boundary=([500], np.ones((1, 2)), np.ones(1)))
    with pytest.raises(ValueError, match="target must be a positive"):
        meshless.operators(p, boundary="row").correct(target=-1.0)


def test_bad_cases_raise_the_cli_messages(tmp_path):
    case = small_case()
    case["mesh"]["size"] = 0.1  # a second size key
    with pytest.raises(ValueError, match="mesh"):
        meshless.solve_case(case)
    with pytest.raises(ValueError, match="unknown field `colour`"):
        meshless.solve_case({**small_case(), "colour": 1})
    bad = tmp_path / "bad.toml"
    bad.write_text('[cloud]\nn = "many"\n[problem]\nexact = "x"\n')
    with pytest.raises(ValueError, match="bad.toml"):
        meshless.solve_case(bad)
    with pytest.raises(OSError, match="reading"):
        meshless.solve_case(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="problem.exact"):
        meshless.study({**small_case(), "problem": {"source": "1", "dirichlet_data": "0"}},
                       sizes=[100, 200])


def test_non_convergence_raises_solver_error():
    case = small_case()
    case["solver"] = {"kind": "cg", "max_iterations": 2}
    with pytest.raises(meshless.SolverError, match="did not converge"):
        meshless.solve_case(case)
    assert issubclass(meshless.SolverError, RuntimeError)


@pytest.mark.parametrize("script", ["poisson_quickstart.py", "stokes_sweep.py", "heat_equation.py"])
def test_examples_run(script, tmp_path):
    path = ROOT / "examples" / "python" / script
    out = subprocess.run([sys.executable, str(path), str(tmp_path / "plot.png")],
                         check=True, capture_output=True, text=True, cwd=tmp_path).stdout
    assert out.strip()


def test_blue_noise_cloud_is_more_uniform_than_its_halton_start():
    halton = meshless.cloud(kind="halton", n=200, seed=5)
    blue = meshless.cloud(kind="blue-noise", n=200, seed=5, stokes_target=0.5)
    assert blue.shape == (200, 2) and blue.dtype == np.float64
    assert blue.min() >= 0.0 and blue.max() <= 1.0
    # Volume maximisation spreads the nodes (thesis Fig. 3.4): a larger separation distance
    # and a lower quasi-uniformity ratio than the Halton nodes it starts from.
    q_halton, q_blue = meshless.cloud_quality(halton), meshless.cloud_quality(blue)
    assert q_blue["separation"] > 1.3 * q_halton["separation"]
    assert q_blue["quasi_uniformity"] < q_halton["quasi_uniformity"]
    assert np.array_equal(blue, meshless.cloud(kind="blue-noise", n=200, seed=5,
                                               stokes_target=0.5))


def test_blue_noise_stopped_above_its_target_raises_solver_error():
    with pytest.raises(meshless.SolverError, match="stopped at Stokes error .* after 3 steps"):
        meshless.cloud(kind="blue-noise", n=100, stokes_target=1e-9, max_iterations=3)
    with pytest.raises(ValueError, match="stokes_target must be a positive"):
        meshless.cloud(kind="blue-noise", n=100, stokes_target=0.0)


def _triangle_area(vertices, triangles):
    t = vertices[triangles]
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    return 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()


def test_build_mesh_builders_tile_the_box():
    vertices, cells = meshless.build_mesh({"cells": [4, 3]}, domain={"box": [0, 0, 2, 1]})
    assert vertices.shape == (20, 2) and set(cells) == {"triangle"}
    assert cells["triangle"].shape == (24, 3)
    assert _triangle_area(vertices, cells["triangle"]) == pytest.approx(2.0, rel=1e-12)
    vertices, cells = meshless.build_mesh({"builder": "delaunay", "size": 0.1})
    assert _triangle_area(vertices, cells["triangle"]) == pytest.approx(1.0, rel=1e-12)
    assert 150 < cells["triangle"].shape[0] < 400
    vertices, cells = meshless.build_mesh({"builder": "tetrahedra", "cells": [2, 2, 2]})
    assert vertices.shape == (27, 3) and cells["tetra"].shape == (48, 4)
    vertices, cells = meshless.build_mesh({"builder": "tetrahedra", "size": 0.5})
    assert vertices.shape[1] == 3 and cells["tetra"].shape == (48, 4)
    _, hexahedra = meshless.build_mesh({"cells_per_node": 1.0}, domain="unit-cube", n_nodes=64)
    assert hexahedra["hexahedron"].shape[0] == 64


def test_build_mesh_bad_tables_raise_value_error_naming_the_key():
    with pytest.raises(ValueError, match="exactly one of `size`, `cells_per_node` and `cells`"):
        meshless.build_mesh({"size": 0.1, "cells": [2, 2]})
    with pytest.raises(ValueError, match="n_nodes"):
        meshless.build_mesh({"cells_per_node": 2.0})
    with pytest.raises(ValueError, match="mesh.size: must be a positive number"):
        meshless.build_mesh({"size": -0.1})
    with pytest.raises(ValueError, match="mesh.builder"):
        meshless.build_mesh({"builder": "delaunay", "size": 0.1}, domain="unit-cube")
    with pytest.raises(ValueError, match="domain: a mesh is built on a `box` domain"):
        meshless.build_mesh({"size": 0.1}, domain="disk")
    with pytest.raises(ValueError, match="unknown field `colour`"):
        meshless.build_mesh({"size": 0.1, "colour": 1})
