//! A case of `meshless solve` on all ranks of a PETSc [`Session`]: the distributed assembly
//! of [`crate::assembly`] for the cases it takes, else the pipeline of
//! [`meshless::pde::run::run_with`] on every rank with [`PetscSolver`]; each rank's piece of
//! the nodes as `solution-<rank>.vtu` with a `solution.pvtu` index, and the report of rank 0
//! with per-rank sizes, timings and peak memory.

use crate::assembly::{distributes, solve_by_pieces};
use crate::petsc::Session;
use crate::solver::{PetscSolver, SolveRecord};
use crate::Error;
use meshless::io::vtk::write_pvtu;
use meshless::pde::run::{run_with, Builders, MeshBuilders};
use meshless::pde::{RunReport, Setup, Solution};
use meshless::progress::ProgressSink;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The report of a distributed run: the serial report's keys, plus `petsc`.
#[derive(Debug, Clone, Serialize)]
pub struct DistributedRun {
    /// The report of the run (the same keys as `meshless solve --json`).
    #[serde(flatten)]
    pub report: RunReport,
    /// What PETSc did and what each rank held.
    pub petsc: PetscReport,
}

/// The `petsc` section of a distributed report.
#[derive(Debug, Clone, Serialize)]
pub struct PetscReport {
    /// The number of MPI ranks.
    pub ranks: usize,
    /// `"distributed"`: each rank sampled and assembled its own cells, faces and node rows
    /// ([`crate::assembly`]); `"replicated"`: every rank assembled the whole system and
    /// inserted its own rows.
    pub assembly: &'static str,
    /// One record per linear solve of the run.
    pub solves: Vec<SolveRecord>,
    /// Wall seconds of the whole run on each rank.
    pub seconds_per_rank: Vec<f64>,
    /// Peak resident memory of each rank's process (`VmHWM`), in bytes; 0 where unknown.
    pub peak_memory_per_rank: Vec<u64>,
    /// The files written (rank 0's list: the index and every piece).
    pub files: Vec<PathBuf>,
}

/// Runs `setup` on every rank of `session` and writes the pieces into `out` when given.
/// Every rank returns the same report.
///
/// # Errors
/// The pipeline's ([`Error::Pde`], the same on every rank, since every rank runs it), PETSc's
/// ([`Error::Petsc`], [`Error::Diverged`], [`Error::EmptyRank`]) and the output's.
pub fn solve_case(
    session: &Session,
    setup: &Setup,
    progress: &dyn ProgressSink,
    out: Option<&Path>,
) -> Result<DistributedRun, Error> {
    match setup.dimension() {
        2 => solve_in::<2>(session, setup, progress, out),
        _ => solve_in::<3>(session, setup, progress, out),
    }
}

fn solve_in<const D: usize>(
    session: &Session,
    setup: &Setup,
    progress: &dyn ProgressSink,
    out: Option<&Path>,
) -> Result<DistributedRun, Error>
where
    Builders: MeshBuilders<D>,
{
    let start = Instant::now();
    let solver = PetscSolver::new(session);
    let by_pieces = if distributes(setup) {
        solve_by_pieces::<D>(session, setup, progress)?
    } else {
        None
    };
    let (solution, assembly) = match by_pieces {
        Some((solution, record)) => {
            solver.push_record(record);
            (solution, "distributed")
        }
        None => (run_with::<D>(setup, progress, &solver)?, "replicated"),
    };
    let files = match out {
        Some(dir) => write_pieces(session, &solution, dir)?,
        None => Vec::new(),
    };
    let mut petsc = PetscReport::gather(session, &solver, start, files)?;
    petsc.assembly = assembly;
    Ok(DistributedRun {
        report: solution.report,
        petsc,
    })
}

impl PetscReport {
    /// The report of the solves of `solver` since `start`, with every rank's wall time and peak
    /// memory (a collective call: every rank must make it).
    ///
    /// # Errors
    /// [`Error::Petsc`] if the gather fails.
    pub fn gather(
        session: &Session,
        solver: &PetscSolver<'_>,
        start: Instant,
        files: Vec<PathBuf>,
    ) -> Result<Self, Error> {
        let seconds_per_rank = session.all_gather(&[start.elapsed().as_secs_f64()])?;
        let peak = session.all_gather(&[peak_memory() as f64])?;
        Ok(PetscReport {
            ranks: session.size(),
            assembly: "replicated",
            solves: solver.records(),
            seconds_per_rank,
            peak_memory_per_rank: peak.into_iter().map(|b| b as u64).collect(),
            files,
        })
    }
}

/// Rank `r` of `R` writes nodes `[r n/R, (r+1) n/R)` to `solution-<r>.vtu`; rank 0 writes
/// `solution.pvtu`, which ParaView opens as the whole cloud.
fn write_pieces<const D: usize>(
    session: &Session,
    solution: &Solution<D>,
    dir: &Path,
) -> Result<Vec<PathBuf>, Error> {
    let (rank, ranks) = (session.rank(), session.size());
    let n = solution.points.len();
    let nodes = rank * n / ranks..(rank + 1) * n / ranks;
    let piece = |r: usize| format!("solution-{r}.vtu");
    let fields = solution.write_vtu_piece(&dir.join(piece(rank)), nodes)?;
    let mut files: Vec<PathBuf> = (0..ranks).map(|r| dir.join(piece(r))).collect();
    let index = dir.join("solution.pvtu");
    if rank == 0 {
        let pieces: Vec<String> = (0..ranks).map(piece).collect();
        write_pvtu(&index, &pieces, &fields)?;
    }
    files.insert(0, index);
    Ok(files)
}

/// The peak resident set of this process (`VmHWM` of `/proc/self/status`), 0 where unknown.
fn peak_memory() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|status| {
            let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
            let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kb * 1024)
        })
        .unwrap_or(0)
}
