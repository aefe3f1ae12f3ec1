//! Mesh file formats (meshio-compatible) and result output.
//!
//! Every writer goes through [`atomic_write`]: a run that dies mid-write never leaves a
//! half-written file under the final name.

mod atomic;

pub use atomic::{atomic_write, atomic_write_with};
