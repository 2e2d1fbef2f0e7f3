//! # meshless
//!
//! Compatible meshless discretisation of PDEs on point clouds, following the framework of nodal
//! operators (volume `V_i`, boundary `Γ_ij`, gradient `A_ij`, reconstruction `φ_i`) and their
//! compatibility, the discrete Stokes formula `Σ_i A_ij = Σ_i Γ_ij`.
//!
//! Conventions (exactly the thesis's): `V_i ∇_i f = Σ_j A_ij f_j`; dual gradient
//! `A*_ij = −A_ji + Γ_ji`; the smoothing length `h` is the support radius of the kernel.
//!
//! ## A Poisson problem in a dozen lines
//!
//! A typed [`pde::Setup`] (the schema of a TOML case file) describes the run; [`pde::run()`]
//! builds the cloud, the support radius, the integration mesh and the MLS shape functions,
//! assembles the Nitsche system, solves it and measures the errors:
//!
//! ```
//! use meshless::pde::setup::{DomainSetup, MeshSetup, PoissonSetup};
//! use meshless::pde::{run, Setup};
//! use meshless::progress::Silent;
//!
//! // −Δu = s on the unit square with u = sin(2πx) sin(2πy), Neumann data on y ≥ 1/2:
//! // 900 Halton nodes and a boundary row, EFG with Gauss-MLS cell gradients, 2 cells per node.
//! let problem = PoissonSetup::exact("sin(2*PI*x) * sin(2*PI*y)").with_neumann("y >= 0.5");
//! let mut setup = Setup::new(MeshSetup::cells_per_node(2.0), problem);
//! setup.cloud.n = Some(900);
//! setup.discretisation.stabilisation = 2.0;
//! let square = run::<2>(&setup, &Silent)?;
//! assert!(square.report.errors.unwrap().l2_cloud.unwrap() < 0.05);
//!
//! // The same in the unit cube.
//! setup.domain = DomainSetup::new_box(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
//! setup.problem = PoissonSetup::exact("x * y * z").into();
//! setup.mesh = Some(MeshSetup::cells_per_node(1.0));
//! let cube = run::<3>(&setup, &Silent)?;
//! assert!(cube.report.errors.unwrap().l2_cloud.unwrap() < 0.05);
//! # Ok::<(), meshless::pde::PdeError>(())
//! ```
//!
//! [`study::convergence`] sweeps a set-up over cloud sizes and stabilisations and fits the
//! rates.
//!
//! ## The operators
//!
//! The pipeline: [`geometry::Domain`] → [`cloud::PointCloud`] →
//! [`neighbors::neighbor_graph`] → volumes and boundary ([`ops::volumes`], [`ops::boundary`]) →
//! a gradient construction ([`ops::sph`], [`ops::mls`]) → [`ops::Operators`] →
//! [`ops::diagnostics`].
//!
//! ```
//! use meshless::cloud::{CloudKind, PointCloud};
//! use meshless::geometry::Domain;
//! use meshless::kernel::Weight;
//! use meshless::neighbors::{neighbor_graph, NeighborSearch};
//! use meshless::ops::{boundary, diagnostics, mls, volumes, Operators};
//! use std::sync::Arc;
//!
//! // 900 Halton nodes in the unit square and a row of 120 boundary nodes.
//! let domain = Domain::<2>::unit_box();
//! let cloud = PointCloud::generate(&domain, CloudKind::Halton { skip: 0 }, 900)?
//!     .with_boundary_row(&domain, 120)?;
//! let n = cloud.n_nodes();
//! let h = 4.0 / (std::f64::consts::PI * n as f64).sqrt(); // about 16 neighbours
//! let graph = Arc::new(neighbor_graph(&cloud.points, h, NeighborSearch::CellList)?);
//! let v = volumes::uniform(n, domain.measure());
//! let a = mls::dmls(&cloud.points, &graph, &v, h, 1, Weight::default())?;
//! let ops = Operators::new(v, a, boundary::boundary_row(&cloud));
//!
//! let report = diagnostics::diagnose(&ops, &cloud.points, h);
//! assert!(report.consistency.order1 < 1e-12); // linearly consistent...
//! assert!(report.stokes_error > 1.0); // ...but not compatible
//! # Ok::<(), meshless::Error>(())
//! ```
//!
//! The volume method ([`volume`], thesis Ch. 3) replaces the middle of that pipeline: a
//! [`volume::VolumeFunction`] (SPH, determinant, Voronoi, RKHS volumes) yields the whole triple
//! by differentiation ([`volume::volume_operators`]), Sibson shape functions by node insertion,
//! and blue-noise clouds of small Stokes error ([`volume::placement`]).

pub mod cloud;
pub mod error;
pub mod fracture;
pub mod geometry;
pub mod hydro;
pub mod io;
pub mod kernel;
pub mod memory;
pub mod mesh;
pub mod neighbors;
pub mod ops;
pub mod pde;
pub mod progress;
pub mod smoothing;
pub mod solve;
pub mod sparse;
pub mod study;
pub mod sum;
pub mod volume;

pub use error::{Error, Result};

/// A point of `R^D`.
pub type Point<const D: usize> = nalgebra::SVector<f64, D>;
