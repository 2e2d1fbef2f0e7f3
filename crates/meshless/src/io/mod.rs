//! Reading and writing clouds, meshes and fields: CSV point clouds, VTK `.vtu` files.

pub mod csv;
pub mod vtk;
