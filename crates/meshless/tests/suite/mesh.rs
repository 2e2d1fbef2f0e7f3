//! Integration tests of the mesh module (thesis Chapter 1). Tolerances are relative and sit a
//! few orders of magnitude above double round-off (1e-16 × the number of terms summed) unless
//! a comment says otherwise.

pub mod common;
mod derivatives;
mod errors;
mod geometry;
mod gmsh;
mod quadrature;
mod structured;
mod topology;
mod vtk;
