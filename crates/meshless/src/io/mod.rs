//! File output and input: VTK `.vtu` for meshes and point clouds.

pub mod vtk;
