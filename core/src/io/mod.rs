//! Mesh file formats (meshio-compatible) and result output.
//!
//! Every writer goes through [`atomic_write`]: a run that dies mid-write never leaves a
//! half-written file under the final name.

mod atomic;

pub use atomic::{atomic_write, atomic_write_with};

/// Placeholder until the format readers land (replaced by the io branch).
pub fn read_mesh(
    path: &std::path::Path,
    _scale: f64,
) -> crate::Result<(crate::mesh::TetMesh, Vec<String>)> {
    Err(crate::Error::mesh(
        path,
        None,
        "no mesh reader in this build",
    ))
}
