//! Reading and writing clouds, meshes and fields: CSV point clouds, VTK `.vtu` files. Every
//! writer is atomic ([`atomic`]): a failed write leaves the previous file intact.

pub mod atomic;
pub mod csv;
pub mod vtk;
