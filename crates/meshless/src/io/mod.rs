//! Reading and writing clouds and fields.

pub mod csv;
