//! `meshless._meshless`: the native half of the Python package `meshless`, a thin PyO3 layer
//! over the library. It converts arrays and names, releases the GIL around the library's
//! calls and turns the library's errors into Python exceptions; every computation is the
//! library's. The Python half (`python/meshless/__init__.py`) wraps the coefficient arrays
//! into `scipy.sparse.csr_array`s and holds the conveniences that need Python packages (scipy,
//! meshio).
//!
//! Conventions are the library's (thesis Ch. 2): `V_i ∇_i f = Σ_j A_ij f_j`,
//! `∮ f u = Σ_ij f_i Γ_ij · u_j`, `A*_ij = −A_ji + Γ_ji`, Stokes error
//! `(Σ_i V_i |∇*_i 1|²)^{1/2}`, `h` the kernel's support radius.

mod arrays;
mod cloud;
mod errors;
mod mesh;
mod operators;
mod problems;

use pyo3::prelude::*;

/// The native module; `meshless/__init__.py` re-exports its public names.
#[pymodule]
fn _meshless(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SolverError", m.py().get_type::<errors::SolverError>())?;
    m.add_function(wrap_pyfunction!(cloud::cloud, m)?)?;
    m.add_function(wrap_pyfunction!(cloud::cloud_quality, m)?)?;
    m.add_function(wrap_pyfunction!(operators::operators, m)?)?;
    m.add_class::<operators::Operators>()?;
    m.add_function(wrap_pyfunction!(mesh::read_msh, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::build_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(problems::solve_case, m)?)?;
    m.add_function(wrap_pyfunction!(problems::study, m)?)?;
    Ok(())
}
