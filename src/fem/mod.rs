//! The finite-element core: element kernels and the assembly of parts and constraints
//! into sparse matrices.

pub mod assembly;
pub mod element;
pub mod system;
