//! Safe handles over the PETSc C API: the process's [`Session`] (PetscInitialize /
//! PetscFinalize), and matrices, vectors, Krylov solvers and null spaces that destroy their
//! PETSc object on drop. Every call's error code becomes [`Error::Petsc`] with the message
//! PETSc gave (a custom error handler records it instead of printing a traceback).

use crate::ffi;
use crate::Error;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::sync::Mutex;

/// The first message of the error PETSc is unwinding, recorded by [`record_error`].
static LAST_ERROR: Mutex<Option<String>> = Mutex::new(None);

/// PETSc's error handler: keeps the first (initial) message of an error and returns the code,
/// so the error surfaces as a Rust value instead of a traceback on stderr.
unsafe extern "C" fn record_error(
    _comm: ffi::MPI_Comm,
    _line: c_int,
    function: *const c_char,
    _file: *const c_char,
    code: ffi::PetscErrorCode,
    kind: ffi::PetscErrorType,
    message: *const c_char,
    _context: *mut c_void,
) -> ffi::PetscErrorCode {
    if kind == ffi::PetscErrorType_PETSC_ERROR_INITIAL {
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                // SAFETY: PETSc passes NUL-terminated strings that live for the call.
                unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
            }
        };
        let mut generic: *const c_char = std::ptr::null();
        // SAFETY: PetscErrorMessage writes a pointer to a static string.
        unsafe { ffi::PetscErrorMessage(code, &mut generic, std::ptr::null_mut()) };
        let detail = text(message);
        let summary = text(generic);
        let whole = match (summary.is_empty(), detail.trim().is_empty()) {
            (false, false) => format!("{summary}: {} (in {})", detail.trim(), text(function)),
            (false, true) => format!("{summary} (in {})", text(function)),
            _ => format!("{} (in {})", detail.trim(), text(function)),
        };
        *LAST_ERROR.lock().unwrap_or_else(|e| e.into_inner()) = Some(whole);
    }
    code
}

/// `Ok` for a zero PETSc error code, else the recorded message.
pub(crate) fn check(code: ffi::PetscErrorCode) -> Result<(), Error> {
    if code == 0 {
        return Ok(());
    }
    let message = LAST_ERROR
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .take()
        .unwrap_or_else(|| format!("PETSc error code {code}"));
    Err(Error::Petsc(message))
}

/// A PETSc index from a Rust one (checked: a 32-bit-index PETSc cannot hold more than 2³¹ rows).
pub(crate) fn index(i: usize) -> Result<ffi::PetscInt, Error> {
    ffi::PetscInt::try_from(i).map_err(|_| {
        Error::Petsc(format!(
            "index {i} does not fit PETSc's {}-bit PetscInt: use a 64-bit-index PETSc \
             (MESHLESS_PETSC_PKG=petsc64)",
            8 * std::mem::size_of::<ffi::PetscInt>()
        ))
    })
}

/// PETSc and MPI, initialised for the life of the value (PetscFinalize on drop, which also
/// finalises MPI when PETSc started it). One per process.
#[derive(Debug)]
pub struct Session {
    rank: usize,
    size: usize,
}

impl Session {
    /// Initialises PETSc (and MPI, through it) with `options`, PETSc command-line options
    /// such as `-ksp_type gmres -pc_type hypre`, given to the options database.
    ///
    /// # Errors
    /// [`Error::Petsc`] if PETSc cannot start or rejects the option string.
    pub fn initialize(options: &[String]) -> Result<Session, Error> {
        let mut initialized = ffi::PetscBool_PETSC_FALSE;
        // SAFETY: PetscInitialized only reads PETSc's global flag.
        check(unsafe { ffi::PetscInitialized(&mut initialized) })?;
        if initialized == ffi::PetscBool_PETSC_TRUE {
            return Err(Error::Petsc(
                "PETSc is already initialised in this process".into(),
            ));
        }
        // SAFETY: null argc/argv/file/help are allowed; PETSc keeps no pointer to them.
        let code = unsafe {
            ffi::PetscInitialize(
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        if code != 0 {
            return Err(Error::Petsc(format!(
                "PetscInitialize failed with code {code}"
            )));
        }
        // From here on, an early return finalises PETSc through the session's drop.
        let mut session = Session { rank: 0, size: 1 };
        // SAFETY: the handler is a plain function with PETSc's signature; no context pointer.
        check(unsafe { ffi::PetscPushErrorHandler(Some(record_error), std::ptr::null_mut()) })?;
        if !options.is_empty() {
            let joined = CString::new(options.join(" "))
                .map_err(|_| Error::Petsc("a PETSc option holds a NUL byte".into()))?;
            // SAFETY: a NUL-terminated string; PETSc copies it.
            check(unsafe { ffi::PetscOptionsInsertString(std::ptr::null_mut(), joined.as_ptr()) })?;
        }
        let (mut rank, mut size) = (0, 0);
        // SAFETY: PETSC_COMM_WORLD is set by PetscInitialize.
        unsafe {
            check(ffi::MPI_Comm_rank(ffi::PETSC_COMM_WORLD, &mut rank))?;
            check(ffi::MPI_Comm_size(ffi::PETSC_COMM_WORLD, &mut size))?;
        }
        session.rank = rank as usize;
        session.size = size as usize;
        Ok(session)
    }

    /// This process's rank in `PETSC_COMM_WORLD`.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// The number of ranks.
    pub fn size(&self) -> usize {
        self.size
    }

    /// `values` of every rank, in rank order (each rank gives the same count).
    ///
    /// # Errors
    /// [`Error::Petsc`] if MPI fails.
    pub fn all_gather(&self, values: &[f64]) -> Result<Vec<f64>, Error> {
        let mut out = vec![0.0; values.len() * self.size];
        let count =
            c_int::try_from(values.len()).map_err(|_| Error::Petsc("too many values".into()))?;
        // SAFETY: `out` holds size × count doubles; the communicator is PETSc's world.
        let code = unsafe {
            ffi::meshless_allgather_doubles(
                ffi::PETSC_COMM_WORLD,
                values.as_ptr(),
                count,
                out.as_mut_ptr(),
            )
        };
        if code != 0 {
            return Err(Error::Petsc(format!(
                "MPI_Allgather failed with code {code}"
            )));
        }
        Ok(out)
    }

    /// `values` summed over the ranks, in place on every rank (each rank gives the same
    /// count; sent in chunks below 2³¹ values).
    ///
    /// # Errors
    /// [`Error::Petsc`] if MPI fails.
    pub fn all_reduce_sum(&self, values: &mut [f64]) -> Result<(), Error> {
        for chunk in values.chunks_mut(1 << 30) {
            // SAFETY: `chunk` holds `len` doubles, summed in place; PETSc's world communicator.
            let code = unsafe {
                ffi::meshless_allreduce_sum_doubles(
                    ffi::PETSC_COMM_WORLD,
                    chunk.as_mut_ptr(),
                    chunk.len() as c_int,
                )
            };
            if code != 0 {
                return Err(Error::Petsc(format!(
                    "MPI_Allreduce failed with code {code}"
                )));
            }
        }
        Ok(())
    }

    /// `result` where every rank succeeded; otherwise every rank returns an error (a
    /// collective call): a failed rank its own, the others [`Error::OnRank`] with the message
    /// of the lowest failed rank, so that rank 0 can say what went wrong and no rank waits
    /// for the others in a later collective call.
    ///
    /// # Errors
    /// As described, and [`Error::Petsc`] if MPI fails.
    pub fn agree<T>(&self, result: Result<T, Error>) -> Result<T, Error> {
        let flags = self.all_gather(&[f64::from(u8::from(result.is_err()))])?;
        let Some(failed) = flags.iter().position(|&f| f != 0.0) else {
            return result;
        };
        let mut message = match &result {
            Err(e) if self.rank == failed => e.to_string().into_bytes(),
            _ => Vec::new(),
        };
        message.truncate(4096);
        let mut length = [message.len() as f64];
        let lengths = self.all_gather(&length)?;
        length[0] = lengths[failed];
        message.resize(length[0] as usize, 0);
        // SAFETY: every rank passes a buffer of the root's length.
        let code = unsafe {
            ffi::meshless_broadcast_bytes(
                ffi::PETSC_COMM_WORLD,
                message.as_mut_ptr().cast(),
                message.len() as c_int,
                failed as c_int,
            )
        };
        if code != 0 {
            return Err(Error::Petsc(format!("MPI_Bcast failed with code {code}")));
        }
        match result {
            Err(e) => Err(e),
            Ok(_) => Err(Error::OnRank {
                rank: failed,
                message: String::from_utf8_lossy(&message).into_owned(),
            }),
        }
    }

    /// The options given to PETSc that nothing read, as `-name value`.
    ///
    /// # Errors
    /// [`Error::Petsc`] if PETSc fails.
    pub fn unused_options(&self) -> Result<Vec<String>, Error> {
        let mut count: ffi::PetscInt = 0;
        let mut names: *mut *mut c_char = std::ptr::null_mut();
        let mut values: *mut *mut c_char = std::ptr::null_mut();
        // SAFETY: PETSc allocates the arrays, released by PetscOptionsLeftRestore below.
        check(unsafe {
            ffi::PetscOptionsLeftGet(std::ptr::null_mut(), &mut count, &mut names, &mut values)
        })?;
        let read = |array: *mut *mut c_char, k: usize| {
            // SAFETY: `array` holds `count` entries, each null or a NUL-terminated string.
            let p = unsafe { *array.add(k) };
            (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
        };
        let left = (0..count as usize)
            .map(|k| match read(values, k) {
                Some(v) => format!("-{} {v}", read(names, k).unwrap_or_default()),
                None => format!("-{}", read(names, k).unwrap_or_default()),
            })
            .collect();
        // SAFETY: the arrays PetscOptionsLeftGet gave.
        check(unsafe {
            ffi::PetscOptionsLeftRestore(std::ptr::null_mut(), &mut count, &mut names, &mut values)
        })?;
        Ok(left)
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        // SAFETY: every PETSc object is owned by a handle borrowed from the session, so
        // all were destroyed before it.
        unsafe { ffi::PetscFinalize() };
    }
}

/// A distributed sparse matrix (`MATAIJ`), destroyed on drop.
pub(crate) struct Matrix(pub(crate) ffi::Mat);

impl Drop for Matrix {
    fn drop(&mut self) {
        // SAFETY: the handle was created by PETSc and is destroyed once.
        unsafe { ffi::MatDestroy(&mut self.0) };
    }
}

/// A distributed vector, destroyed on drop.
pub(crate) struct Vector(pub(crate) ffi::Vec);

impl Drop for Vector {
    fn drop(&mut self) {
        // SAFETY: as for `Matrix`.
        unsafe { ffi::VecDestroy(&mut self.0) };
    }
}

/// A Krylov solver context with its preconditioner, destroyed on drop.
pub(crate) struct Ksp(pub(crate) ffi::KSP);

impl Drop for Ksp {
    fn drop(&mut self) {
        // SAFETY: as for `Matrix`.
        unsafe { ffi::KSPDestroy(&mut self.0) };
    }
}

/// A (near) null space, destroyed on drop (the matrix keeps its own reference).
pub(crate) struct NullSpace(pub(crate) ffi::MatNullSpace);

impl Drop for NullSpace {
    fn drop(&mut self) {
        // SAFETY: as for `Matrix`.
        unsafe { ffi::MatNullSpaceDestroy(&mut self.0) };
    }
}

/// A vector scatter, destroyed on drop.
pub(crate) struct Scatter(pub(crate) ffi::VecScatter);

impl Drop for Scatter {
    fn drop(&mut self) {
        // SAFETY: as for `Matrix`.
        unsafe { ffi::VecScatterDestroy(&mut self.0) };
    }
}

/// A C string of a PETSc type name.
pub(crate) fn name(s: &str) -> CString {
    CString::new(s).expect("type names have no NUL byte")
}

/// A PETSc type name as a Rust string.
pub(crate) fn type_name(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: PETSc type names are static NUL-terminated strings.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}
