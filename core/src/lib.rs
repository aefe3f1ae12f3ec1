//! # fdem-core
//!
//! The core of fdem, a combined finite-discrete element (FDEM) framework for brittle
//! grain breakage. This crate knows no particular experiment and no particular law:
//!
//! * [`laws`]: the five traits a researcher swaps (solid, cohesive, initiation, contact,
//!   breakage) plus the mixed-mode rule, and the [`laws::Registry`] that selects them by name;
//! * [`mesh`]: tetrahedral and surface meshes, topology, FDEM node duplication and CIEs;
//! * [`scene`]: the experiment as the user describes it (TOML), validated with errors
//!   that name the file, the line, the field and the value;
//! * [`model`]: flat arrays built from a scene, the only thing the solver reads;
//! * [`solver`]: stable time step, force terms, central-difference integrator, energy ledger;
//! * [`fragments`]: the connected pieces once CIEs fail, their properties and the pattern;
//! * [`io`]: mesh formats (meshio-compatible) and VTU/PVD output;
//! * [`isa`]: the instruction set of the hot loops (AVX-512 or AVX where the CPU has it, or
//!   the baseline);
//! * [`geometry`]: shape generators and shape measures;
//! * [`analysis`]: pure functions over results (fragments, statistics, breakage measures);
//! * [`output`]: the run directory (resolved config, history CSV, summary JSON, snapshots);
//! * [`study`]: parameter sweeps and rotational loading as resumable parallel studies, and their report.
//!
//! Units are SI throughout (m, kg, s, Pa, N, J) unless a doc says otherwise.

pub mod analysis;
pub mod ct;
pub mod error;
pub mod fragments;
pub mod geometry;
pub mod io;
pub mod isa;
pub mod laws;
pub mod mesh;
pub mod model;
pub mod output;
pub mod scene;
pub mod solver;
pub mod study;

pub use error::{Error, Result};
