//! The distributed assembly of `efg-gauss` Poisson cases (issue 17, items 2–3): each rank
//! samples the MLS shape functions and assembles the terms of `K` and `b` only for its own
//! cells, boundary faces and node rows ([`meshless::pde::piece`]), and PETSc sums them.
//!
//! 1. **Partition** ([`NodePartition::morton`]): the nodes in Morton order of their
//!    coordinates, cut into contiguous ranges of equal count; a cell belongs to the rank whose
//!    range of keys holds its centroid's key, a boundary face to its owning cell's rank (the
//!    cell whose gradient its flux uses), a node's stabilisation row to the node's rank. Every
//!    rank computes it alone, from the replicated cloud and mesh.
//! 2. **Sampling and assembly by piece**: the shape functions at the rank's cell centroids,
//!    the faces of its cells, its boundary faces and its nodes; the two cell sums of the nodal
//!    weights are summed over the ranks (`MPI_Allreduce`, 2 n doubles), then the rank's terms
//!    of `K` and `b` are assembled in the library's numbering.
//! 3. **Insertion**: PETSc's `MATAIJ` in the Morton numbering, preallocated *exactly*: the
//!    rank's rows (its own and other ranks') are first inserted into a `MATPREALLOCATOR`,
//!    whose stash sends the off-rank rows' patterns to their owners, and
//!    `MatPreallocatorPreallocate` sizes the matrix; then the values are added
//!    (`ADD_VALUES`), the stash moving the off-rank rows again. `b` is added the same way.
//! 4. **Solve and report**: the solvers of [`crate::solver`]; the solution gathered on every
//!    rank (n doubles); the error norms as per-rank partial sums reduced across the ranks
//!    (the nodal gradient `A u` first: D n doubles). `nnz` is PETSc's global count.
//!
//! What stays replicated on every rank: the cloud (D doubles per node), the integration mesh
//! (the structured meshes of the examples: about 0.6 kB per cell in 3-D, 0.3 kB in 2-D, with
//! its topology and geometry), the partition (3 words per node) and the O(n) vectors above.
//! The sampling and the matrix are divided.
//!
//! Pure Neumann problems (whose zero-mean solve pins a row of the whole matrix) and every
//! other formulation keep the replicated path ([`crate::run`] says which in
//! `petsc.assembly`).

use crate::partition::NodePartition;
use crate::petsc::{check, index, Matrix, NullSpace, Session, Vector};
use crate::solver::{gather_to_all, solve_system, Method, SolveRecord};
use crate::{ffi, Error};
use meshless::pde::piece::{
    assembles_by_piece, weights_from_sums, Piece, PieceErrorSums, PieceSampling,
};
use meshless::pde::run::{cloud_and_mesh, Builders, MeshBuilders, ProblemKind, Timings};
use meshless::pde::{
    ErrorNorms, ExactSolution, PdeError, ProblemSetup, RunReport, Setup, Solution,
};
use meshless::progress::{Progress, ProgressSink};
use meshless::solve::SolveInfo;
use meshless::sparse::CsrMatrix;
use std::time::Instant;

/// Whether `setup` is assembled by pieces: a Poisson case of `efg-gauss` with the owner-cell
/// flux.
pub fn distributes(setup: &Setup) -> bool {
    matches!(setup.problem, ProblemSetup::Poisson(_))
        && !setup.discretisation.is_weak()
        && !setup.discretisation.is_trace()
        && setup.discretisation.formulation.formulation().is_some()
        && assembles_by_piece(&setup.discretisation.nitsche())
}

/// The run of `setup` ([`distributes`]) with the distributed assembly, on every rank: the
/// solution (whole on every rank) and the solve's record; `None` for a pure Neumann problem,
/// which the caller runs replicated.
///
/// # Errors
/// The pipeline's, the same on every rank ([`Session::agree`]), and PETSc's.
pub fn solve_by_pieces<const D: usize>(
    session: &Session,
    setup: &Setup,
    progress: &dyn ProgressSink,
) -> Result<Option<(Solution<D>, SolveRecord)>, Error>
where
    Builders: MeshBuilders<D>,
{
    let start = Instant::now();
    setup.validate()?;
    let (points, h, mesh, [cloud_s, mesh_s]) = cloud_and_mesh::<D>(setup, progress)?;
    let ProblemSetup::Poisson(poisson) = &setup.problem else {
        unreachable!("distributes() holds")
    };
    let (exact, problem) = poisson.parse::<D>()?;
    let params = setup.discretisation.nitsche();
    let geometry = mesh.geometry();
    let boundary = mesh.outward_boundary_faces();
    if boundary
        .iter()
        .all(|&(f, _)| (problem.is_neumann)(&geometry.centroid(D - 1, f)))
    {
        return Ok(None);
    }
    drop(boundary);
    let n = points.len();
    let (rank, ranks) = (session.rank(), session.size());
    let partition = NodePartition::morton(&points, ranks);
    if let Some(empty) = partition.ranges.iter().position(|r| r.is_empty()) {
        return Err(Error::EmptyRank {
            rank: empty,
            ranks,
            rows: n,
        });
    }
    let own = partition.ranges[rank].clone();
    let mut nodes: Vec<usize> = own.clone().map(|new| partition.order[new]).collect();
    nodes.sort_unstable();
    let cells: Vec<usize> = (0..mesh.n_cells())
        .filter(|&c| partition.owner(geometry.centroid(D, c).as_slice()) == rank)
        .collect();
    let n_cells = mesh.n_cells();

    progress.report(Progress::Phase("shape functions"));
    let phase = Instant::now();
    let disc = &setup.discretisation;
    let sampling = session.agree(
        PieceSampling::new(
            &mesh,
            &points,
            h,
            disc.order,
            disc.weight(),
            Piece { cells, nodes },
        )
        .map_err(|e| Error::Pde(PdeError::Data(e))),
    )?;
    drop(mesh);
    let shape_functions_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("assembly"));
    let phase = Instant::now();
    let (mut volumes, mut masses) = sampling.cell_sums();
    session.all_reduce_sum(&mut volumes)?;
    session.all_reduce_sum(&mut masses)?;
    let weights = weights_from_sums(volumes, &masses, &points)?;
    drop(masses);
    let part =
        session.agree(sampling.assemble(h, &problem, &params, &weights).map_err(Error::Pde))?;
    let comm = unsafe { ffi::PETSC_COMM_WORLD };
    let local = index(own.len())?;
    let global = index(n)?;
    let matrix = insert(&part.matrix, &partition, local, global)?;
    let rhs = new_vector(local, global)?;
    let (rows, values): (Vec<ffi::PetscInt>, Vec<f64>) = part
        .rhs
        .iter()
        .enumerate()
        .filter(|(_, b)| **b != 0.0)
        .map(|(i, &b)| Ok((index(partition.position[i])?, b)))
        .collect::<Result<Vec<_>, Error>>()?
        .into_iter()
        .unzip();
    // SAFETY (all blocks of this function): PETSc handles of this thread; every pointer
    // points into a live buffer of the stated length.
    unsafe {
        check(ffi::VecSetValues(
            rhs.0,
            index(rows.len())?,
            rows.as_ptr(),
            values.as_ptr(),
            ffi::InsertMode_ADD_VALUES,
        ))?;
        check(ffi::VecAssemblyBegin(rhs.0))?;
        check(ffi::VecAssemblyEnd(rhs.0))?;
    }
    drop((part, rows, values));
    let assembly_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("solve"));
    let phase = Instant::now();
    let solution = new_vector(local, global)?;
    // The near null space of the Laplacian, the (normalised) constants.
    let ones = new_vector(local, global)?;
    let mut space = NullSpace(std::ptr::null_mut());
    unsafe {
        check(ffi::VecSet(ones.0, 1.0 / (n as f64).sqrt()))?;
        check(ffi::MatNullSpaceCreate(
            comm,
            ffi::PetscBool_PETSC_FALSE,
            1,
            &ones.0,
            &mut space.0,
        ))?;
        check(ffi::MatSetNearNullSpace(matrix.0, space.0))?;
    }
    let solver = setup.solver.params(D);
    let outcome = solve_system(
        &matrix,
        &rhs,
        &solution,
        &solver,
        Method::of(solver.kind, true),
    )?;
    let residual = residual(&matrix, &rhs, &solution)?;
    if residual.is_nan() || residual > solver.tolerance.max(1e-8) {
        return Err(Error::Petsc(format!(
            "KSP {} with PC {} returned a solution of relative residual {residual:.3e} \
             (tolerance {:.1e})",
            outcome.ksp_type, outcome.pc_type, solver.tolerance
        )));
    }
    let mut u = vec![0.0; n];
    for (new, value) in gather_to_all(&solution, n)?.into_iter().enumerate() {
        u[partition.order[new]] = value;
    }
    let (nnz, entries, off_rank) = counts(&matrix)?;
    let gathered = |count: usize| -> Result<Vec<usize>, Error> {
        Ok(session
            .all_gather(&[count as f64])?
            .into_iter()
            .map(|c| c as usize)
            .collect())
    };
    let record = SolveRecord {
        ksp_type: outcome.ksp_type.clone(),
        pc_type: outcome.pc_type.clone(),
        converged_reason: outcome.reason_name.clone(),
        rows: n,
        rows_per_rank: partition.ranges.iter().map(|r| r.len()).collect(),
        entries_per_rank: gathered(entries)?,
        off_rank_entries_per_rank: gathered(off_rank)?,
    };
    drop((matrix, rhs, solution, space, ones));
    let solve_s = phase.elapsed().as_secs_f64();

    progress.report(Progress::Phase("errors"));
    let phase = Instant::now();
    let (errors, exact_values) = match exact.as_deref() {
        Some(exact) => {
            let mut gradient = sampling.nodal_gradient_part(&u);
            session.all_reduce_sum(&mut gradient)?;
            let sums = sampling.error_sums(&points, &weights, &gradient, &u, exact);
            let mut flat = flatten(&sums);
            session.all_reduce_sum(&mut flat)?;
            let sums = unflatten(&flat);
            let values = points
                .iter()
                .map(|x| {
                    let value = exact.value(x);
                    if value.is_finite() {
                        Ok(value)
                    } else {
                        Err(PdeError::NonFiniteDatum {
                            datum: "exact solution",
                            position: x.as_slice().to_vec(),
                            value,
                        })
                    }
                })
                .collect::<Result<Vec<f64>, _>>()?;
            (
                Some(ErrorNorms::from_sums(
                    sums.l2_cloud,
                    Some(sums.l2_mesh),
                    sums.h1_cloud,
                )),
                Some(values),
            )
        }
        None => (None, None),
    };
    let errors_s = phase.elapsed().as_secs_f64();
    let report = RunReport {
        problem: ProblemKind::Poisson,
        formulation: disc.formulation,
        dimension: D,
        n_nodes: n,
        h,
        n_cells,
        nnz,
        stabilisation: params.stabilisation,
        stokes_error: None,
        stokes_error_linear: None,
        n_interior: None,
        n_boundary_nodes: None,
        errors,
        mean_constraint: None,
        mechanics: None,
        solver: SolveInfo {
            kind: "petsc",
            iterations: outcome.iterations,
            residual,
            seconds: solve_s,
            levels: None,
            operator_complexity: None,
            factor: None,
        },
        timings: Timings {
            cloud_s,
            mesh_s,
            shape_functions_s,
            assembly_s,
            solve_s,
            errors_s,
            total_s: start.elapsed().as_secs_f64(),
        },
    };
    Ok(Some((
        Solution {
            report,
            points,
            components: 1,
            values: u,
            exact: exact_values,
            mesh: None,
            reconstruction: Vec::new(),
            exact_cells: None,
            stress: None,
        },
        record,
    )))
}

/// A distributed vector of `local` of `global` values, zero.
fn new_vector(local: ffi::PetscInt, global: ffi::PetscInt) -> Result<Vector, Error> {
    let mut v = Vector(std::ptr::null_mut());
    // SAFETY: PETSc writes the handle.
    unsafe {
        check(ffi::VecCreateMPI(
            ffi::PETSC_COMM_WORLD,
            local,
            global,
            &mut v.0,
        ))?;
        check(ffi::VecSet(v.0, 0.0))?;
    }
    Ok(v)
}

/// The `MATAIJ` sum over the ranks of their pieces `part` (library numbering, `n × n`),
/// in the Morton numbering, preallocated exactly through a `MATPREALLOCATOR` (module doc).
fn insert(
    part: &CsrMatrix,
    partition: &NodePartition,
    local: ffi::PetscInt,
    global: ffi::PetscInt,
) -> Result<Matrix, Error> {
    let comm = unsafe { ffi::PETSC_COMM_WORLD };
    let add_rows = |m: &Matrix| -> Result<(), Error> {
        let mut columns: Vec<ffi::PetscInt> = Vec::new();
        for i in 0..part.n_rows() {
            let (cols, vals) = part.row(i);
            if cols.is_empty() {
                continue;
            }
            columns.clear();
            for &j in cols {
                columns.push(index(partition.position[j as usize])?);
            }
            let row = index(partition.position[i])?;
            // SAFETY: `columns` and `vals` hold one entry per column of the row.
            check(unsafe {
                ffi::MatSetValues(
                    m.0,
                    1,
                    &row,
                    index(cols.len())?,
                    columns.as_ptr(),
                    vals.as_ptr(),
                    ffi::InsertMode_ADD_VALUES,
                )
            })?;
        }
        // SAFETY: a matrix of this thread.
        unsafe {
            check(ffi::MatAssemblyBegin(
                m.0,
                ffi::MatAssemblyType_MAT_FINAL_ASSEMBLY,
            ))?;
            check(ffi::MatAssemblyEnd(
                m.0,
                ffi::MatAssemblyType_MAT_FINAL_ASSEMBLY,
            ))?;
        }
        Ok(())
    };
    let create = |kind: &str| -> Result<Matrix, Error> {
        let mut m = Matrix(std::ptr::null_mut());
        let kind = crate::petsc::name(kind);
        // SAFETY: PETSc writes the handle; the type name is NUL-terminated.
        unsafe {
            check(ffi::MatCreate(comm, &mut m.0))?;
            check(ffi::MatSetSizes(m.0, local, local, global, global))?;
            check(ffi::MatSetType(m.0, kind.as_ptr()))?;
        }
        Ok(m)
    };
    let matrix = create("aij")?;
    {
        let preallocator = create("preallocator")?;
        // SAFETY: handles of this thread.
        unsafe { check(ffi::MatSetUp(preallocator.0))? };
        add_rows(&preallocator)?;
        // SAFETY: both handles live; PETSc sizes `matrix` from the pattern (and fills it
        // with zeros, so that the assembly below keeps the pattern).
        unsafe {
            check(ffi::MatPreallocatorPreallocate(
                preallocator.0,
                ffi::PetscBool_PETSC_TRUE,
                matrix.0,
            ))?;
        }
    }
    // SAFETY: a matrix of this thread.
    unsafe {
        check(ffi::MatSetOption(
            matrix.0,
            ffi::MatOption_MAT_NEW_NONZERO_ALLOCATION_ERR,
            ffi::PetscBool_PETSC_TRUE,
        ))?;
    }
    add_rows(&matrix)?;
    // SAFETY: as above. The EFG Nitsche form is symmetric.
    unsafe {
        check(ffi::MatSetOption(
            matrix.0,
            ffi::MatOption_MAT_SYMMETRIC,
            ffi::PetscBool_PETSC_TRUE,
        ))?;
    }
    Ok(matrix)
}

/// `‖b − K x‖ / ‖b‖`.
fn residual(matrix: &Matrix, rhs: &Vector, x: &Vector) -> Result<f64, Error> {
    let mut r = Vector(std::ptr::null_mut());
    let (mut defect, mut norm) = (0.0, 0.0);
    // SAFETY: handles of this thread.
    unsafe {
        check(ffi::VecDuplicate(rhs.0, &mut r.0))?;
        check(ffi::MatMult(matrix.0, x.0, r.0))?;
        check(ffi::VecAYPX(r.0, -1.0, rhs.0))?;
        check(ffi::VecNorm(r.0, ffi::NormType_NORM_2, &mut defect))?;
        check(ffi::VecNorm(rhs.0, ffi::NormType_NORM_2, &mut norm))?;
    }
    Ok(if norm > 0.0 { defect / norm } else { defect })
}

/// The matrix's stored entries: in all (every rank's sum), in this rank's rows, and in this
/// rank's rows outside its own columns.
fn counts(matrix: &Matrix) -> Result<(usize, usize, usize), Error> {
    let (mut first, mut end) = (0, 0);
    let (mut entries, mut off) = (0usize, 0usize);
    let mut info = std::mem::MaybeUninit::<ffi::MatInfo>::zeroed();
    // SAFETY: handles of this thread; MatGetRow's arrays live until MatRestoreRow.
    unsafe {
        check(ffi::MatGetInfo(
            matrix.0,
            ffi::MatInfoType_MAT_GLOBAL_SUM,
            info.as_mut_ptr(),
        ))?;
        check(ffi::MatGetOwnershipRange(matrix.0, &mut first, &mut end))?;
        for row in first..end {
            let mut count: ffi::PetscInt = 0;
            let mut cols: *const ffi::PetscInt = std::ptr::null();
            check(ffi::MatGetRow(
                matrix.0,
                row,
                &mut count,
                &mut cols,
                std::ptr::null_mut(),
            ))?;
            let columns = std::slice::from_raw_parts(cols, count as usize);
            entries += columns.len();
            off += columns.iter().filter(|&&j| j < first || j >= end).count();
            check(ffi::MatRestoreRow(
                matrix.0,
                row,
                &mut count,
                &mut cols,
                std::ptr::null_mut(),
            ))?;
        }
        Ok((info.assume_init().nz_used as usize, entries, off))
    }
}

fn flatten(s: &PieceErrorSums) -> Vec<f64> {
    [s.l2_cloud, s.l2_mesh, s.h1_cloud]
        .iter()
        .flat_map(|q| [q.error, q.norm, q.weight])
        .collect()
}

fn unflatten(v: &[f64]) -> PieceErrorSums {
    let q =
        |k: usize| meshless::pde::norms::SquaredSums::from((v[3 * k], v[3 * k + 1], v[3 * k + 2]));
    PieceErrorSums {
        l2_cloud: q(0),
        l2_mesh: q(1),
        h1_cloud: q(2),
    }
}
