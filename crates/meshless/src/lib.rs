//! # meshless
//!
//! Compatible meshless discretisation of PDEs on point clouds, following the framework of nodal
//! operators (volume `V_i`, boundary `Γ_ij`, gradient `A_ij`, reconstruction `φ_i`) and their
//! compatibility, the discrete Stokes formula `Σ_i A_ij = Σ_i Γ_ij`.
//!
//! Conventions (exactly the thesis's): `V_i ∇_i f = Σ_j A_ij f_j`; dual gradient
//! `A*_ij = −A_ji + Γ_ji`; the smoothing length `h` is the support radius of the kernel.
//!
//! The pipeline: [`geometry::Domain`] → [`cloud::PointCloud`] →
//! [`neighbors::neighbor_graph`] → volumes and boundary ([`ops::volumes`], [`ops::boundary`]) →
//! a gradient construction ([`ops::sph`], [`ops::mls`]) → [`ops::Operators`] →
//! [`ops::diagnostics`].
//!
//! The volume method ([`volume`], thesis Ch. 3) replaces the middle of that pipeline: a
//! [`volume::VolumeFunction`] (SPH, determinant, Voronoi, RKHS volumes) yields the whole triple
//! by differentiation ([`volume::volume_operators`]), Sibson shape functions by node insertion,
//! and blue-noise clouds of small Stokes error ([`volume::placement`]).

pub mod cloud;
pub mod error;
pub mod geometry;
pub mod io;
pub mod kernel;
pub mod neighbors;
pub mod ops;
pub mod sparse;
pub mod study;
pub mod volume;

pub use error::{Error, Result};

/// A point of `R^D`.
pub type Point<const D: usize> = nalgebra::SVector<f64, D>;
