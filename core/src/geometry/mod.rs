//! Shape generators and shape measures (PHYSICS.md section 8).
//!
//! * [`icosphere`](mod@icosphere): unit icospheres with antipodal vertex pairs;
//! * [`sh`]: spherical-harmonic surfaces (evaluation, least-squares fit, descriptors, files);
//! * [`radial`]: fast ray casting from a centre and the least-squares SH fit of a closed
//!   surface (scan surfaces), with fit error and star-shape (fold) detection;
//! * [`synthetic`]: seeded synthetic sand grains from a target SH spectrum ([`rng`]:
//!   a built-in SplitMix64 generator, so no random-number crate is needed);
//! * [`generators`]: sphere, ellipsoid and SH grain surfaces in metres;
//! * [`measures`]: volume, mass centre, inertia, principal axes and dimensions;
//! * [`curvature`]: per-vertex one-ring principal curvatures and curvedness;
//! * [`report`]: diameters, loading directions and the serialisable [`report::ShapeReport`].
//!
//! The tet mesher for star-shaped grains is [`crate::mesh::mesher`].

// Index loops over 3-vectors and coefficient blocks read best as written.
#![allow(clippy::needless_range_loop)]

pub mod curvature;
pub mod generators;
pub mod icosphere;
pub mod measures;
pub mod radial;
pub mod report;
pub mod rng;
pub mod sh;
pub mod synthetic;

pub use curvature::{vertex_curvatures, VertexCurvatures};
pub use generators::{ellipsoid_surface, sh_file_surface, sphere_surface, synthetic_surface};
pub use icosphere::{antipodes, antipodes_about, icosphere};
pub use measures::{
    principal_frame, surface_mass_properties, surface_volume, tet_mass_properties, MassProperties,
    PrincipalFrame,
};
pub use radial::{fit_surface_sh, RadialIndex, SurfaceShFit};
pub use report::{shape_report, ShapeReport};
pub use sh::{fit_sh, FitReport, ShSurface};
pub use synthetic::{synthetic_grain, SyntheticSpectrum};
