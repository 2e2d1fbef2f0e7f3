//! The library's errors as Python exceptions, with the messages the CLI prints: bad input
//! (data, set-up, expressions, meshes) is a `ValueError`, a file that cannot be read an
//! `OSError`, and a linear solve that fails or does not converge a `meshless.SolverError`.

use meshless::ops::correction::CorrectionError;
use meshless::pde::PdeError;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::PyErr;

pyo3::create_exception!(
    meshless,
    SolverError,
    PyRuntimeError,
    "A linear solve of the library failed or did not converge (the message says which solver, \
     after how many iterations and at what residual)."
);

/// A data error of the library.
pub fn data(error: meshless::Error) -> PyErr {
    match error {
        meshless::Error::Io { .. } => PyOSError::new_err(error.to_string()),
        _ => PyValueError::new_err(error.to_string()),
    }
}

/// A failed correction: its solve is a `SolverError`, its data a `ValueError`.
pub fn correction(error: CorrectionError) -> PyErr {
    match error {
        CorrectionError::Solve(_) => SolverError::new_err(error.to_string()),
        CorrectionError::Data(e) => data(e),
        _ => PyValueError::new_err(error.to_string()),
    }
}

/// A failed set-up or run, with `context` in front of the message as the CLI prints it
/// (`"in case.toml: mesh.size: …"`).
pub fn pde(error: PdeError, context: Option<&str>) -> PyErr {
    let message = match context {
        Some(context) => format!("{context}: {error}"),
        None => error.to_string(),
    };
    let mut cause = &error;
    while let PdeError::StudyRun { error, .. } = cause {
        cause = error;
    }
    match cause {
        PdeError::Solve(_) => SolverError::new_err(message),
        PdeError::Data(meshless::Error::Io { .. }) => PyOSError::new_err(message),
        _ => PyValueError::new_err(message),
    }
}

/// A bad argument of a binding call, naming it.
pub fn argument(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}
